"""``cpvt evaluate``: a controller against passive on the same seeds, for every
(speed, track class), with the figures that expose a controller gaming the metric.

Per row: mean, sigma, max, min and loss of the 20 Hz filtered contact force
over the controlled section (the ``cpvt simulate`` metrics), the sigma reduction
against passive in %, the sigma of the *unfiltered* force (a controller that
trades low-frequency variation for chatter shows here), the shift of the mean,
the actuator force rms, its rms above 20 Hz, the share of physics steps with the
actuator force at its limit (``saturation_pct``) and the share of control steps
whose command is at the limit (``command_saturation_pct``; the lag keeps the force
itself from reaching it). Controllers with a ``fit`` step (feedforward) are fitted on seeds
``1000 + ...``, never on the evaluation seeds.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
from matplotlib.figure import Figure
from scipy.signal import butter, sosfiltfilt

import cpvt_env  # noqa: F401  (registers the ids)
from cpvt_env.io import csv_text, savefig, write_json, write_text  # through a temporary file and a rename

FIT_SEED = 1000


def _hf_rms(f: np.ndarray, dt: float, cutoff: float = 20.0) -> float:
    if len(f) < 20 or cutoff >= 0.5 / dt:
        return 0.0
    sos = butter(4, cutoff, btype="high", fs=1.0 / dt, output="sos")
    return float(np.sqrt(np.mean(sosfiltfilt(sos, f) ** 2)))


def overlap_figures(ep: dict, env) -> dict:
    """Where on a generated line an episode's σ is: the 20 Hz force (the env's analysis filter,
    as its metrics) over the controlled stretch, split into the overlaps (each from its first to
    its last mast, the line database's ``overlap_place``) and the open line. ``std_overlap_N`` and
    ``std_open_N`` (N) are both taken about the stretch mean, so that ``std_N² = w std_overlap_N²
    + (1 - w) std_open_N²`` with ``w`` = ``overlap_pct`` / 100, the overlaps' share of the
    stretch's samples; ``overlap_var_pct``: the overlaps' share of ``std_N²`` (%). Where the
    stretch has no overlap (or no open line) that σ is None. Empty off the line env."""
    from cpvt_env.analysis import lowpass
    from cpvt_env.envs import is_line_env

    u = env.unwrapped
    if not is_line_env(u):
        return {}
    fc = u.sim_cfg["filter"]
    filt = lowpass(np.asarray(ep["raw_force_N"], float), ep["dt"], fc["cutoff_Hz"], fc["order"], fc["zero_phase"])
    x = np.asarray(ep["x_m"])
    xa, xb = ep["section"]
    sel = (x >= xa) & (x <= xb)
    xs, d = x[sel], filt[sel] - filt[sel].mean()
    ov = u.line.overlap_place(xs)[0]
    rms = lambda v: float(np.sqrt(np.mean(v**2))) if len(v) else None  # noqa: E731
    total = float(np.sum(d**2))
    return {"overlap_pct": float(100.0 * ov.mean()), "std_overlap_N": rms(d[ov]), "std_open_N": rms(d[~ov]),
            "overlap_var_pct": float(100.0 * np.sum(d[ov] ** 2) / total) if total > 0 else 0.0}


def _episode_figures(ep: dict, env=None) -> dict:
    """The figures of one episode (``env``: the env it ran on; a line env adds
    :func:`overlap_figures`)."""
    m = ep["metrics"]
    xa, xb = ep["section"]
    sel = (ep["x_m"] >= xa) & (ep["x_m"] <= xb)
    f = ep["actuator_force_N"]
    return {
        "mean_N": m["mean_N"], "std_N": m["std_N"], "max_N": m["max_N"], "min_N": m["min_N"],
        "loss_pct": m["loss_pct"], "raw_std_N": float(np.std(ep["raw_force_N"][sel])),
        "actuator_rms_N": float(np.sqrt(np.mean(f**2))) if len(f) else 0.0,
        "actuator_hf_rms_N": _hf_rms(f, ep["dt"]),
        "saturation_pct": float(100.0 * np.mean(np.abs(f) >= 0.999 * ep["max_force_N"])) if len(f) else 0.0,
        "command_saturation_pct": float(100.0 * np.mean(np.abs(ep["command_N"]) >= 0.999 * ep["max_force_N"]))
        if len(ep["command_N"]) else 0.0,
        **(overlap_figures(ep, env) if env is not None else {}),
    }


def _spread(values) -> dict:
    """mean, σ of the episodes (ddof 1) and the 95 % interval of the mean (Student t); None for one episode."""
    from scipy import stats

    v = np.asarray(values, float)
    n = len(v)
    if n < 2:
        return {"sd": None, "ci95": None}
    sd = float(np.std(v, ddof=1))
    h = float(stats.t.ppf(0.975, n - 1) * sd / np.sqrt(n))
    return {"sd": sd, "ci95": [float(v.mean() - h), float(v.mean() + h)]}


def evaluate_row(controller_name: str, env_id: str, speed: float, cls, episodes: int, seed: int,
                 env_kwargs: dict, trust_pickle: bool, keep_trace: bool, cache_dir: str | None = None):
    """One (speed, track class) row: the controller and passive on seeds ``seed .. seed+episodes-1``.
    Returns (row, per-episode rows, trace of the first episode or None). A task of the sweep:
    its result depends on its arguments alone (``cache_dir``: the controller's fit is read from
    ``cache_dir/fits`` when done before, bit for bit the fit; :mod:`cpvt_agents.fit_cache`)."""
    from cpvt_agents import PassiveController, make_controller
    from cpvt_agents.evaluate_episode import run_episode
    from cpvt_agents.fit_cache import fit_cache_in

    kw = dict(env_kwargs, speed_kmh=float(speed))
    if cls is not None:
        kw["track_class"] = int(cls)
    trace = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # speed warnings are known for 325 km/h
        env = gym.make(env_id, **kw)
        with fit_cache_in(cache_dir):
            ctrl = make_controller(controller_name, trust_pickle, env_id).fit(env, seed=FIT_SEED)
        pas, con = [], []
        for e in range(episodes):
            ep_p = run_episode(env, PassiveController(), seed + e)
            ep_c = run_episode(env, ctrl, seed + e)
            pas.append(_episode_figures(ep_p))
            con.append(_episode_figures(ep_c))
            if e == 0 and keep_trace:
                trace = (ep_p, ep_c)
        env.close()
    avg = {k: float(np.mean([c[k] for c in con])) for k in con[0]}
    pstd = float(np.mean([p["std_N"] for p in pas]))
    red = [100.0 * (p["std_N"] - c["std_N"]) / p["std_N"] for p, c in zip(pas, con)]
    row = {
        "speed_kmh": speed, "track_class": cls, "episodes": episodes,
        "passive_std_N": pstd, "std_N": avg["std_N"], "std_reduction_pct": 100.0 * (pstd - avg["std_N"]) / pstd,
        "passive_mean_N": float(np.mean([p["mean_N"] for p in pas])), "mean_N": avg["mean_N"],
        "max_N": avg["max_N"], "min_N": avg["min_N"], "loss_pct": avg["loss_pct"],
        "raw_std_N": avg["raw_std_N"], "passive_raw_std_N": float(np.mean([p["raw_std_N"] for p in pas])),
        "actuator_rms_N": avg["actuator_rms_N"], "actuator_hf_rms_N": avg["actuator_hf_rms_N"],
        "saturation_pct": avg["saturation_pct"], "command_saturation_pct": avg["command_saturation_pct"],
    }
    sp, sr = _spread([c["std_N"] for c in con]), _spread(red)
    row.update({"std_N_sd": sp["sd"], "std_N_ci95": sp["ci95"],
                "std_reduction_pct_sd": sr["sd"], "std_reduction_pct_ci95": sr["ci95"]})
    eps = [{"speed_kmh": speed, "track_class": cls, "seed": seed + e, "passive_std_N": p["std_N"],
            "std_reduction_pct": r, **c} for e, (p, c, r) in enumerate(zip(pas, con, red))]
    return row, eps, trace


def _model_fingerprint(controller_name: str) -> str | None:
    """Hash of the files behind a controller given as a path (the model, its statistics,
    schedule and config beside it), so that rows kept by ``--resume`` are those of the
    same model, not of another one trained since into the same place; None for a name."""
    import hashlib

    p = Path(controller_name)
    if not p.exists():
        return None
    folder = p if p.is_dir() else p.parent
    folders = [folder]
    manifest = p if p.name == "scheduled.json" else folder / "scheduled.json"
    if manifest.is_file():  # a scheduled controller: its experts' files too
        from cpvt_agents.scheduled import read_manifest

        folders += sorted({e["model"].parent for e in read_manifest(manifest)})
    h = hashlib.sha256()
    for d in folders:
        for f in sorted(f for f in d.iterdir() if f.is_file()):
            if f.name.startswith(".cpvt") or f.suffix == ".lock":
                continue
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _row_key(speed, cls) -> str:
    return f"{speed!r}/{cls!r}"


PARTIAL = "evaluation.partial.json"


def evaluate(controller_name: str, env_id: str = "cpvt_env/ActivePantograph-v0", speeds=(200, 250, 300, 325),
             track_classes=(1, 3, 6), episodes: int = 1, seed: int = 0, env_kwargs: dict | None = None,
             trust_pickle: bool = False, jobs: int = 1, backend: str = "local", ray_address: str | None = None,
             resume_dir=None, resume: bool = True, cache_dir: str | None = None) -> dict:
    """Every (speed, track class) row (see :func:`evaluate_row`), as tasks for
    :func:`cpvt_env.parallel.run_tasks`. With ``resume_dir``, rows completed by an earlier
    call with the same settings (``resume_dir/evaluation.partial.json``) are kept and
    skipped; each finished row is added to that file at once. ``cache_dir``: the fits' cache
    (:func:`evaluate_row`)."""
    import json

    from cpvt_agents import make_controller
    from cpvt_env.parallel import run_tasks

    cpvt = "CPVT" in env_id
    classes = list(track_classes) if cpvt else [None]
    ctrl = make_controller(controller_name, trust_pickle, env_id, env_kwargs or {})  # a scheduled one: its expert
    kw = dict(ctrl.env_options(), **(env_kwargs or {}))
    if kw.get("line") is not None:
        from cpvt_env.errors import InputError

        given = (env_kwargs or {}).get("line") is not None
        raise InputError(("line: cpvt evaluate runs the catenary envs" if given else
                          f"{controller_name}: trained on generated lines (its env options carry line=); cpvt "
                          "evaluate runs the catenary envs") + "; score a controller on generated lines with "
                         "cpvt benchmark --suite realistic (test lines, one row per line; --suite ideal for the EN 50318 "
                         "catenary)")
    settings = {"env": env_id, "controller": controller_name, "model": _model_fingerprint(controller_name),
                "version": cpvt_env.__version__, "seed": seed, "episodes": episodes, "env_kwargs": kw}
    grid = [(float(s), c) for s in speeds for c in classes]
    done: dict = {}
    partial = Path(resume_dir) / PARTIAL if resume_dir is not None else None
    if partial is not None and partial.is_file() and resume:
        old = json.loads(partial.read_text())
        if json.loads(json.dumps(old.get("settings"))) == json.loads(json.dumps(settings)):
            done = {k: tuple(v) for k, v in old["rows"].items()}
    todo = [(i, g) for i, g in enumerate(grid) if _row_key(*g) not in done]
    tasks = [(controller_name, env_id, sp, c, episodes, seed, kw, trust_pickle, i == 0, cache_dir)
             for i, (sp, c) in todo]

    def save(j, result):
        row, eps, _ = result
        done[_row_key(*todo[j][1])] = (row, eps)
        if partial is not None:
            write_json(partial, {"settings": settings, "rows": {k: list(v) for k, v in done.items()}})

    results = run_tasks(evaluate_row, tasks, jobs, backend, ray_address, on_result=save)
    traces = {}
    for (i, g), (_, _, trace) in zip(todo, results):
        if trace is not None:
            traces[g] = trace
    rows = [done[_row_key(*g)][0] for g in grid]
    eps = [e for g in grid for e in done[_row_key(*g)][1]]
    return {"env": env_id, "controller": controller_name, "seed": seed, "env_kwargs": kw, "rows": rows,
            "episodes": eps}, traces


def format_table(res: dict) -> str:
    cols = [("speed_kmh", "speed"), ("track_class", "class"), ("passive_std_N", "σ pas"), ("std_N", "σ ctl"),
            ("std_reduction_pct", "Δσ %"), ("passive_mean_N", "Fm pas"), ("mean_N", "Fm ctl"), ("min_N", "min"),
            ("loss_pct", "loss %"), ("passive_raw_std_N", "σraw pas"), ("raw_std_N", "σraw ctl"),
            ("actuator_rms_N", "act rms"), ("actuator_hf_rms_N", "act>20Hz"), ("saturation_pct", "sat %"),
            ("command_saturation_pct", "cmd sat %")]
    lines = [f"{res['controller']} on {res['env']}", " ".join(f"{h:>9}" for _, h in cols)]
    for r in res["rows"]:
        lines.append(" ".join(f"{r[k]:>9.2f}" if isinstance(r[k], float) else f"{str(r[k]):>9}" for k, _ in cols))
    return "\n".join(lines)


def write(res: dict, traces: dict, out_dir) -> list[Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    p_json, p_csv = out / "evaluation.json", out / "evaluation.csv"
    write_json(p_json, res)
    keys = [k for k in res["rows"][0] if not k.endswith("_ci95")]
    write_text(p_csv, csv_text(keys, [[r[k] for k in keys] for r in res["rows"]]))
    paths = [p_json, p_csv]
    if not traces:  # a resumed run whose first row was done before: no trace to plot
        return paths + _reduction_plot(res, out)
    (speed, cls), (ep_p, ep_c) = next(iter(traces.items()))
    fig = Figure(figsize=(9, 3.5))
    ax = fig.subplots()
    xa, xb = ep_p["section"]
    for ep, lab in ((ep_p, "passive"), (ep_c, res["controller"])):
        sel = (ep["x_m"] >= xa) & (ep["x_m"] <= xb)
        ax.plot(ep["x_m"][sel], ep["raw_force_N"][sel], lw=0.8, label=lab)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("contact force (N)")
    ax.set_title(f"{speed} km/h" + (f", class {cls}" if cls is not None else ""))
    ax.legend(fontsize=8)
    fig.tight_layout()
    p1 = out / "contact_force.png"
    savefig(fig, p1, dpi=100)
    return paths + [p1] + _reduction_plot(res, out)


def reduction_plot(groups: dict, path: Path, size=(5, 3.5), fontsize: int = 8) -> Path:
    """PNG of the σ reduction against speed, one line per ``label: rows`` of ``groups``
    (rows with ``speed_kmh`` and ``std_reduction_pct``)."""
    fig = Figure(figsize=size)
    ax = fig.subplots()
    for label, rr in groups.items():
        ax.plot([r["speed_kmh"] for r in rr], [r["std_reduction_pct"] for r in rr], "o-", label=label)
    ax.set_xlabel("speed (km/h)")
    ax.set_ylabel("σ reduction vs passive (%)")
    ax.legend(fontsize=fontsize)
    fig.tight_layout()
    savefig(fig, path, dpi=100)
    return path


def _reduction_plot(res: dict, out: Path) -> list[Path]:
    groups = {f"class {c}" if c is not None else "CP": [r for r in res["rows"] if r["track_class"] == c]
              for c in sorted({r["track_class"] for r in res["rows"]}, key=str)}
    return [reduction_plot(groups, out / "reduction_vs_speed.png")]
