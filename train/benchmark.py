"""``cpvt benchmark``: a controller scored on a suite of held-out cases, with a scorecard.

A suite (``configs/benchmark/NAME.yaml``) is a named set of cases; a case is an env id
with its options (line, actuator preset, pantographs), speeds, track classes (CPVT)
and a number of episodes. Every episode runs on a **test seed**: seeds from
``TEST_SEEDS`` (at and above 1 000 000), a range no training run may use
(``cpvt train`` refuses a seed there, and the feedforward fit uses seeds from
1000). ``--seeds`` replaces the suite's test seeds with any seeds; those inside
the training range are scored but flagged.

On the line env (``cpvt_env/ActivePantographLine-v0``) the seeds are **line seeds**: each
episode runs on the line of that seed (``reset(options={"line_seed": s})``, the start
drawn from ``seed=s``), one scorecard row per (case, speed, line), so that the worst
line shows; ``summary["by_speed"]`` gives the mean and worst σ reduction per speed.
Training lines are drawn from 0..999_999 (the env's ``line_seeds`` refuses more).

The summary's mean and minimum, and ``by_speed``, are over rows: a line case counts once
per line, so in a suite that mixes kinds the line cases weigh by their number of lines.

Per (case, speed, class) row and in the summary, against passive on the same
seeds: the σ reduction of the 20 Hz filtered contact force, the mean shift, the
raw (unfiltered) σ of controller and passive, the minimum force, contact loss,
the actuator force rms and its rms above 20 Hz, the share of control steps with
the command at its limit. A line row also splits its σ between the overlaps and the open
line (``REGION_KEYS``; :func:`cpvt_train.evaluate.overlap_figures`): the σ of each about the
stretch mean, controlled and passive, the σ reduction in each and the overlaps' share of σ²,
so that the report shows where the σ a controller leaves is.

The passive episodes are cached by content (in ``DIR/passive``; ``--cache DIR``, default
``$XDG_CACHE_HOME/cpvt_env``): the key is a hash of the env id, the options
that change the passive physics (not the observation, reward or actuator options:
a zero command gives a zero actuator force whatever the lag), the fully resolved
catenary, pantograph, simulation (and, on the CPVT model, vehicle and track)
configs, the speed, class and seed, the package version, the numerical libraries'
versions (:func:`cpvt_env.fingerprint.runtime`) and a hash of the physics package's
sources; so a suite's passive runs are computed once, not once per controller, and
never outlive a change of the simulator. The feedforward fits (the ``feedforward``
baselines, a line schedule's refit on a catenary env, a residual's base fitted on the
line) are cached in ``DIR/fits`` by :mod:`cpvt_agents.fit_cache`: a suite's fits are
done once, and shared by controllers whose rows build the same env and fit the same
table (``feedforward`` and ``feedforward-adaptive``).

``cases`` (``--cases``) runs a selection of the suite's cases (:func:`select_cases`); the card's
``cases_selected`` names them (None for the whole suite) and its summary is over them only.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import cpvt_env
from cpvt_env import LINE_ENV_ID
from cpvt_env.config import config_root, read_yaml_file
from cpvt_env.errors import ConfigError, InputError, first_line
from cpvt_env.fingerprint import content_hash, runtime
from cpvt_env.io import csv_text, savefig, write_json, write_text

TEST_SEEDS = range(1_000_000, 2_000_000)  # episode seeds reserved for scoring; training refuses them
CASE_KEYS = {"name", "env", "speeds_kmh", "actuator", "env_kwargs", "episodes", "track_classes", "pantograph"}
ENV_IDS = ("cpvt_env/ActivePantograph-v0", "cpvt_env/ActivePantographCPVT-v0", LINE_ENV_ID)
# env options that do not change a passive episode's physics (observation, reward, actuator, bookkeeping)
NOT_PHYSICS = {"actuator", "max_force_N", "lag_s", "delay_s", "sensor_noise_N", "actuator_stage", "control_hz",
               "target_force_N", "reward_weights", "reward_filter_hz", "preview_m", "section_progress",
               "position_error_m", "final_metrics", "render_mode",
               "odometry_error_pct", "balise_spacing_m", "span_length", "wave_speed_ratio", "displacement_reference",
               "preview_scale", "overlap_position"}
# a line row's split of σ between the overlaps and the open line (None elsewhere)
REGION_KEYS = ("overlap_pct", "std_overlap_N", "passive_std_overlap_N", "std_open_N", "passive_std_open_N",
               "overlap_var_pct", "passive_overlap_var_pct", "std_reduction_overlap_pct", "std_reduction_open_pct")
REGION_SUMMARY_KEYS = ("std_reduction_overlap_pct", "std_reduction_open_pct", "overlap_var_pct",
                       "passive_overlap_var_pct")
SCORE_KEYS = ("std_reduction_pct", "mean_shift_N", "raw_std_N", "passive_raw_std_N", "min_N", "loss_pct",
              "actuator_rms_N", "actuator_hf_rms_N", "command_limit_pct")


def check_training_seed(seed: int, what: str = "--seed") -> None:
    """Refuse a training seed inside the test range (one-line InputError)."""
    if seed in TEST_SEEDS:
        raise InputError(f"{what} {seed} is a test seed ({TEST_SEEDS.start}..{TEST_SEEDS.stop - 1} are reserved for "
                         f"cpvt benchmark); train on seeds below {TEST_SEEDS.start}")


def load_suite(name_or_path: str) -> dict:
    """A suite config, checked: one-line ConfigError naming the file and key."""
    text = str(name_or_path)
    looks_like_path = "/" in text or text.endswith((".yaml", ".yml"))
    path = Path(text) if looks_like_path else config_root() / "benchmark" / f"{text}.yaml"
    if not path.is_file():
        avail = sorted(p.stem for p in (config_root() / "benchmark").glob("*.yaml"))
        raise ConfigError(f"unknown benchmark suite {text!r} (available: {', '.join(avail)})" if not looks_like_path
                          else f"benchmark suite file not found: {text}")
    cfg = read_yaml_file(path)
    src = str(path)
    if not isinstance(cfg, dict) or set(cfg) - {"name", "description", "cases"} or "cases" not in cfg \
            or not isinstance(cfg.get("name"), str) or not isinstance(cfg.get("description", ""), str):
        raise ConfigError(f"{src}: a suite has a name (text), a description (text) and cases")
    cases = cfg["cases"]
    if not isinstance(cases, list) or not cases:
        raise ConfigError(f"{src}: cases must be a non-empty list")
    for i, c in enumerate(cases):
        where = f"{src}: cases[{i}]"
        if not isinstance(c, dict):
            raise ConfigError(f"{where} must be a mapping")
        unknown = set(c) - CASE_KEYS
        if unknown:
            raise ConfigError(f"{where}: unknown key(s) {', '.join(sorted(unknown))} (allowed: {', '.join(sorted(CASE_KEYS))})")
        for k in ("name", "env", "speeds_kmh", "episodes"):
            if k not in c:
                raise ConfigError(f"{where}: missing {k}")
        if not isinstance(c["name"], str) or not c["name"]:
            raise ConfigError(f"{where}.name must be a non-empty text, got {c['name']!r}")
        if c["env"] not in ENV_IDS:
            raise ConfigError(f"{where}.env must be one of {', '.join(ENV_IDS)}, got {c['env']!r}")
        if c["env"] != LINE_ENV_ID and isinstance(c.get("env_kwargs"), dict) and c["env_kwargs"].get("line") is not None:
            raise ConfigError(f"{where}.env_kwargs.line: line cases name env {LINE_ENV_ID} (the scorecard runs test "
                              "lines there)")
        kw_c = c.get("env_kwargs") if isinstance(c.get("env_kwargs"), dict) else {}
        if isinstance(kw_c.get("line"), (list, tuple)) and len(kw_c["line"]) > 1:
            raise ConfigError(f"{where}.env_kwargs.line: one line config per case (a scorecard row is one line), "
                              f"not a line mix")
        if "line_weights" in kw_c:
            raise ConfigError(f"{where}.env_kwargs.line_weights: not a case option (a case runs one line config; "
                              f"a line mix and its weights are for training)")
        sp = c["speeds_kmh"]
        if not isinstance(sp, list) or not sp or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                         and 0 < v < 1000 for v in sp):
            raise ConfigError(f"{where}.speeds_kmh must be a non-empty list of km/h in (0, 1000), got {sp!r}")
        if not isinstance(c["episodes"], int) or isinstance(c["episodes"], bool) or not 1 <= c["episodes"] <= 1000:
            raise ConfigError(f"{where}.episodes must be a whole number in 1..1000, got {c['episodes']!r}")
        tc = c.get("track_classes")
        if tc is not None and ("CPVT" not in c["env"] or not isinstance(tc, list)
                               or not all(isinstance(x, int) and 1 <= x <= 6 for x in tc)):
            raise ConfigError(f"{where}.track_classes: a list of FRA classes 1..6, and only on the CPVT env")
        if not isinstance(c.get("env_kwargs", {}), dict):
            raise ConfigError(f"{where}.env_kwargs must be a mapping")
        controlled = (c.get("env_kwargs") or {}).get("controlled_pantograph", "leading")
        if c.get("pantograph", controlled) != controlled:
            raise ConfigError(f"{where}.pantograph is {c['pantograph']!r} but env_kwargs.controlled_pantograph is "
                              f"{controlled!r}: the scorecard reports the controlled pantograph")
    return cfg


def parse_names(text: str, option: str) -> list[str]:
    """The comma-separated names of ``option`` (``--cases``, ``--controllers``, ...), stripped; a
    one-line :class:`InputError` for an empty or a repeated name, echoing ``text``."""
    names = [n.strip() for n in str(text).split(",")]
    if not all(names):
        raise InputError(f"{option}: an empty name in {text!r} (give NAME or NAME,NAME,..)")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"{option}: {', '.join(map(repr, twice))} given twice in {text!r}")
    return names


def select_cases(suite: dict, names) -> dict:
    """The suite with only the cases ``names`` (a list of texts; kept in the suite's order), for
    ``--cases``: a one-line :class:`InputError` for anything else, or for a name the suite has
    not, listing the suite's cases."""
    have = [c["name"] for c in suite["cases"]]
    if isinstance(names, str) or not isinstance(names, (list, tuple)) or not names \
            or not all(isinstance(n, str) and n for n in names) or len(set(names)) != len(names):
        raise InputError(f"cases must be a list of distinct case names of suite {suite['name']} "
                         f"({', '.join(have)}), got {names!r}")
    unknown = [n for n in names if n not in have]
    if unknown:
        raise InputError(f"--cases: suite {suite['name']} has no case {', '.join(map(repr, unknown))} "
                         f"(its cases: {', '.join(have)})")
    return dict(suite, cases=[c for c in suite["cases"] if c["name"] in names])


def runnable_cases(controller: str, suite: dict, trust_pickle: bool = False) -> tuple[list[str], dict]:
    """(the names of the suite's cases ``controller`` builds for, {skipped case: the one-line
    reason}), both in the suite's order: a controller for the line env only is refused on
    catenary-env cases."""
    from cpvt_agents import make_controller

    ok, skipped = [], {}
    for case in suite["cases"]:
        try:
            make_controller(controller, trust_pickle, case["env"], _case_options(case))
        except (FileNotFoundError, ValueError) as exc:
            skipped[case["name"]] = first_line(exc)
            continue
        ok.append(case["name"])
    return ok, skipped


def builds_on_some_env(controller: str, trust_pickle: bool = False) -> bool:
    """Whether ``controller`` builds for at least one of the benchmark's env ids (with their default
    options): False for an unknown name or a missing model, True for one that only some envs take."""
    from cpvt_agents import make_controller

    for env_id in ENV_IDS:
        try:
            make_controller(controller, trust_pickle, env_id, {})
        except (FileNotFoundError, ValueError):
            continue
        return True
    return False


def _rows(suite: dict):
    """(case, speed, class) for every row of the suite."""
    for c in suite["cases"]:
        classes = c.get("track_classes") or [None]  # CPVT without classes: the env draws one per episode
        for v in c["speeds_kmh"]:
            for cls in classes:
                yield c, float(v), cls


# options of the line env alone: a line-trained model brings them, a catenary-env case does not take them
LINE_ONLY = {"line", "line_weights", "line_length_m", "episode_m", "episode_km", "run_in_m", "line_seed", "line_seeds",
             "odometry_error_pct", "balise_spacing_m", "actuator_ranges"}


def controller_options(ctrl, env_id: str) -> dict:
    """The env options ``ctrl`` needs (its observation layout) for a case on ``env_id``: a model
    trained on lines keeps its observation options (preview, span length, progress) on the
    catenary envs, without the line env's own options."""
    kw = dict(ctrl.env_options())
    if env_id == LINE_ENV_ID:
        if isinstance(kw.get("line"), (list, tuple)):  # a model trained on a line mix: the case's line applies
            kw.pop("line")
        kw.pop("line_weights", None)
        return kw
    if getattr(ctrl, "env_id", None) == LINE_ENV_ID:
        # the line env's target (quasi-static, or the fixed 120 N of earlier runs): on the catenary envs a
        # line model meets their default passive_mean, the stretch mean of the quasi-static force
        kw.pop("target_force_N", None)
    return {k: v for k, v in kw.items() if k not in LINE_ONLY}


def _case_options(case: dict) -> dict:
    kw = dict(case.get("env_kwargs") or {})
    if case.get("actuator"):
        kw["actuator"] = case["actuator"]
    return kw


def _code_fingerprint() -> str:
    """Hash of the physics package's sources, so that a cached passive run never outlives a
    change of the simulator (the version number alone is not bumped by every fix), and of the
    code that turns an episode into the cached figures."""
    from cpvt_agents import evaluate_episode
    from cpvt_env.fingerprint import package_files, source_digest
    from cpvt_train import evaluate

    return source_digest(package_files(cpvt_env) + [Path(evaluate_episode.__file__), Path(evaluate.__file__)])


def _passive_env(env_id: str, kw: dict, speed: float, cls):
    """(env with only the options that shape the passive physics, those options)."""
    import gymnasium as gym

    phys = {k: v for k, v in kw.items() if k not in NOT_PHYSICS}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(env_id, **dict(phys, speed_kmh=speed, **({"track_class": cls} if cls is not None else {})))
    return env, phys


def _key_of(env, env_id: str, phys: dict, speed: float, cls, seed: int) -> str:
    u = env.unwrapped
    common = {"env": env_id, "pantograph": u.pan_cfg, "simulation": u.sim_cfg, "speed": speed, "seed": seed,
              "version": cpvt_env.__version__, "code": _code_fingerprint(), "runtime": runtime()}
    if env_id == LINE_ENV_ID:  # the line by its content (tolerances, streams), not its name or where it was read
        model = {"options": {k: v for k, v in phys.items() if k != "line"}, "line_seed": seed,
                 "line": {k: v for k, v in u.line_cfg.items() if k != "_source"}}
    else:
        vt = {}
        if u.vehicle is not None:  # the coupled model: the vehicle and track configs' contents too
            from cpvt_env.config import load_config

            vt = {"vehicle": u.vehicle if isinstance(u.vehicle, dict) else load_config("vehicle", u.vehicle),
                  "track": u.track if isinstance(u.track, dict) else load_config("track", u.track)}
        model = {"options": phys, "catenary": u.cat_cfg, **vt, "class": cls}
    return content_hash(dict(common, **model))


def passive_key(env_id: str, kw: dict, speed: float, cls, seed: int) -> str:
    """Content hash of a passive episode (see the module doc)."""
    env, phys = _passive_env(env_id, kw, speed, cls)
    key = _key_of(env, env_id, phys, speed, cls, seed)
    env.close()
    return key


def _passive_episode(env_id, kw, speed, cls, seed, cache: Path | None) -> dict:
    """The passive episode's figures, from the cache when there (computed on the env the key
    was taken from, and stored, otherwise)."""
    from cpvt_agents import PassiveController
    from cpvt_agents.evaluate_episode import run_episode
    from cpvt_train.evaluate import _episode_figures

    env, phys = _passive_env(env_id, kw, speed, cls)
    path = None
    if cache is not None:
        path = cache / "passive" / f"{_key_of(env, env_id, phys, speed, cls, seed)}.json"
        if path.is_file():
            try:
                fig = json.loads(path.read_text())
                env.close()
                return fig
            except (OSError, json.JSONDecodeError):
                pass  # a damaged entry is recomputed
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fig = _episode_figures(run_episode(env, PassiveController(), seed, _reset_options(env_id, seed, speed)), env)
    env.close()
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_json(path, fig)
    return fig


def _reset_options(env_id: str, seed: int, speed: float) -> dict | None:
    """The reset options of a scored episode: on the line env, the line of ``seed`` at ``speed``."""
    return {"line_seed": int(seed), "speed_kmh": float(speed)} if env_id == LINE_ENV_ID else None


def _score(case: dict, speed: float, cls, seeds: list, pas: list, con: list, line_seed=None) -> dict:
    """A scorecard row from the passive and controlled episodes' figures on ``seeds``."""
    mean = lambda xs, k: float(np.mean([x[k] for x in xs]))  # noqa: E731
    pstd, cstd = mean(pas, "std_N"), mean(con, "std_N")
    kw = case.get("env_kwargs") or {}
    line = kw.get("line", "realistic") if case["env"] == LINE_ENV_ID else kw.get("catenary", "en50318")
    return {
        "case": case["name"], "line": line, "line_seed": line_seed,
        "seeds": list(seeds), "speed_kmh": speed, "track_class": cls, "actuator": case.get("actuator", "default"),
        "pantograph": kw.get("controlled_pantograph", "leading"), "episodes": len(seeds),
        "std_reduction_pct": 100.0 * (pstd - cstd) / pstd, "passive_std_N": pstd, "std_N": cstd,
        "mean_shift_N": mean(con, "mean_N") - mean(pas, "mean_N"),
        "raw_std_N": mean(con, "raw_std_N"), "passive_raw_std_N": mean(pas, "raw_std_N"),
        "min_N": mean(con, "min_N"), "passive_min_N": mean(pas, "min_N"), "loss_pct": mean(con, "loss_pct"),
        "actuator_rms_N": mean(con, "actuator_rms_N"), "actuator_hf_rms_N": mean(con, "actuator_hf_rms_N"),
        "command_limit_pct": mean(con, "command_saturation_pct"),
        "per_episode_std_reduction_pct": [100.0 * (p["std_N"] - c["std_N"]) / p["std_N"] for p, c in zip(pas, con)],
        **_region_keys(pas, con),
    }


def _region_keys(pas: list, con: list) -> dict:
    """A line row's σ in the overlaps and on the open line (:func:`~cpvt_train.evaluate.overlap_figures`),
    controlled and passive, and the σ reduction in each. All None on a row of several episodes
    (catenary envs); the overlap σ and its cut None where the stretch has no overlap, the
    open-line ones where it has no open line."""
    out = dict.fromkeys(REGION_KEYS)
    if len(con) != 1 or "overlap_pct" not in con[0] or "overlap_pct" not in pas[0]:
        return out
    p, c = pas[0], con[0]
    cut = lambda a, b: None if a is None or b is None or a <= 0 else 100.0 * (a - b) / a  # noqa: E731
    out.update({"overlap_pct": c["overlap_pct"], "std_overlap_N": c["std_overlap_N"],
                "passive_std_overlap_N": p["std_overlap_N"], "std_open_N": c["std_open_N"],
                "passive_std_open_N": p["std_open_N"], "overlap_var_pct": c["overlap_var_pct"],
                "passive_overlap_var_pct": p["overlap_var_pct"],
                "std_reduction_overlap_pct": cut(p["std_overlap_N"], c["std_overlap_N"]),
                "std_reduction_open_pct": cut(p["std_open_N"], c["std_open_N"])})
    return out


def benchmark_row(controller_name: str, case: dict, speed: float, cls, seeds: list, trust_pickle: bool,
                  cache_dir: str | None) -> tuple:
    """The scorecard rows of one (case, speed, class): the controller and passive on ``seeds``
    (one row over all of them; on the line env one row per line seed). The controller is
    fitted once per call. Returns (rows, trace of the first seed)."""
    import gymnasium as gym

    from cpvt_agents import make_controller
    from cpvt_agents.evaluate_episode import run_episode
    from cpvt_agents.fit_cache import fit_cache_in
    from cpvt_train.evaluate import FIT_SEED, _episode_figures

    cache = Path(cache_dir) if cache_dir else None
    env_id = case["env"]
    ctrl = make_controller(controller_name, trust_pickle, env_id, _case_options(case))  # a scheduled one: its expert
    kw = dict(controller_options(ctrl, env_id), **_case_options(case))
    row_kw = dict(kw, speed_kmh=speed, **({"track_class": cls} if cls is not None else {}))
    pas, con = [], []
    trace = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(env_id, **row_kw)
        with fit_cache_in(cache):
            ctrl = ctrl.fit(env, seed=FIT_SEED)
        for i, s in enumerate(seeds):
            pas.append(_passive_episode(env_id, kw, speed, cls, s, cache))
            ep = run_episode(env, ctrl, s, _reset_options(env_id, s, speed))
            con.append(_episode_figures(ep, env))
            if i == 0:
                trace = {"x_m": ep["x_m"].tolist(), "force_N": ep["raw_force_N"].tolist(), "section": list(ep["section"])}
                if env_id == LINE_ENV_ID:  # the overlaps, shaded in the report's force trace
                    trace["overlaps_m"] = [[a, b] for a, b, _ in env.unwrapped.line.overlaps]
                    trace["line_seed"] = int(s)
        env.close()
    if env_id == LINE_ENV_ID:
        return [_score(case, speed, cls, [s], [p], [c], int(s)) for s, p, c in zip(seeds, pas, con)], trace
    return [_score(case, speed, cls, seeds, pas, con)], trace


def benchmark(controller_name: str, suite_name: str, seeds=None, trust_pickle: bool = False, jobs: int = 1,
              backend: str = "local", ray_address=None, cache_dir: str | None = None,
              cases=None) -> tuple[dict, list]:
    """The scorecard of ``controller_name`` on the suite (see the module doc) and one force trace per case.
    ``cases``: the names of the suite's cases to run (:func:`select_cases`); default all. The card's
    ``cases_selected`` records them (None: the whole suite, all of its cases named included), and its
    summary is over them only."""
    from cpvt_env.parallel import run_tasks

    suite = load_suite(suite_name)
    cases_run = None
    if cases is not None:
        n_all = len(suite["cases"])
        suite = select_cases(suite, cases)
        cases_run = [c["name"] for c in suite["cases"]] if len(suite["cases"]) < n_all else None
    tasks, flagged = [], []
    for case, v, cls in _rows(suite):
        s = list(seeds) if seeds is not None else [TEST_SEEDS.start + i for i in range(case["episodes"])]
        flagged += [x for x in s if x not in TEST_SEEDS]
        tasks.append((controller_name, case, v, cls, s, trust_pickle, cache_dir))
    results = run_tasks(benchmark_row, tasks, jobs, backend, ray_address)
    cases = [row for rows, _ in results for row in rows]
    traces, seen = [], set()
    for (_, case, v, cls, *_), (_, tr) in zip(tasks, results):
        if case["name"] not in seen and tr is not None:
            seen.add(case["name"])
            traces.append({"case": case["name"], "speed_kmh": v, "track_class": cls, **tr})
    summary = {k: _stats([c[k] for c in cases]) for k in SCORE_KEYS}
    with_overlap = [c for c in cases if c.get("std_overlap_N") is not None]
    for k in REGION_SUMMARY_KEYS:  # over the line rows whose stretch has an overlap
        vals = [c[k] for c in with_overlap if c.get(k) is not None]
        if vals:
            summary[k] = dict(_stats(vals), rows=len(vals))
    by_speed = {}
    for c in cases:
        by_speed.setdefault(c["speed_kmh"], []).append(c["std_reduction_pct"])
    summary["by_speed"] = {f"{v:g}": {"mean": float(np.mean(r)), "min": float(np.min(r)), "rows": len(r)}
                           for v, r in sorted(by_speed.items())}
    card = {"suite": suite["name"], "description": suite.get("description", ""), "controller": controller_name,
            "test_seeds": [TEST_SEEDS.start, TEST_SEEDS.stop - 1],
            "seeds_in_training_range": sorted(set(flagged)),
            "cases_selected": cases_run, "cases": cases, "summary": summary}
    return card, traces


def _stats(vals: list) -> dict:
    """Mean, min and max of a summary's figures."""
    return {"mean": float(np.mean(vals)), "min": float(np.min(vals)), "max": float(np.max(vals))}


def format_card(card: dict) -> str:
    head = ["case", "speed", "class", "line seed", "Δσ %", "mean shift N", "σraw ctl", "σraw pas", "min N", "loss %", "act rms",
            "act>20Hz", "cmd lim %"]
    lines = [f"{card['controller']} on suite {card['suite']}", "  ".join(f"{h:>12}" for h in head)]
    for c in card["cases"]:
        vals = [c["case"], c["speed_kmh"], c["track_class"], c["line_seed"], c["std_reduction_pct"], c["mean_shift_N"], c["raw_std_N"],
                c["passive_raw_std_N"], c["min_N"], c["loss_pct"], c["actuator_rms_N"], c["actuator_hf_rms_N"],
                c["command_limit_pct"]]
        lines.append("  ".join(f"{v:>12.2f}" if isinstance(v, float) else f"{str(v):>12}" for v in vals))
    s = card["summary"]["std_reduction_pct"]
    lines.append(f"σ reduction: mean {s['mean']:.1f} %, min {s['min']:.1f} %{_selection_note(card)}")
    if len(card["summary"]["by_speed"]) > 1:
        lines.append("per speed: " + ", ".join(f"{v} km/h {r['mean']:.1f} % (worst {r['min']:.1f} %)"
                                              for v, r in card["summary"]["by_speed"].items()))
    region = _region_sentence(card["summary"])
    if region:
        lines.append(region)
    if card["seeds_in_training_range"]:
        lines.append(f"warning: seeds inside the training range scored: {card['seeds_in_training_range']}")
    return "\n".join(lines)


def _selection_note(card: dict) -> str:
    """' (cases X, Y only)' for a card of a selection of its suite's cases, else ''."""
    sel = card.get("cases_selected")
    return f" (cases {', '.join(sel)} only)" if sel else ""


def _region_sentence(summary: dict) -> str | None:
    """One line on where the σ left is (line rows with overlaps), or None."""
    if "std_reduction_overlap_pct" not in summary:
        return None
    ov, op = summary["std_reduction_overlap_pct"], summary.get("std_reduction_open_pct")
    var, pvar = summary["overlap_var_pct"], summary["passive_overlap_var_pct"]
    open_txt = f", on the open line {op['mean']:.1f} %" if op else ""
    return (f"σ reduction in the overlaps: mean {ov['mean']:.1f} % (worst {ov['min']:.1f} %){open_txt}; the overlaps "
            f"hold {var['mean']:.0f} % of σ² (passive {pvar['mean']:.0f} %); means over the {ov['rows']} "
            f"row{'s' if ov['rows'] != 1 else ''} whose stretch has an overlap")


def write_card(card: dict, traces: list, out_dir) -> list[Path]:
    """scorecard.json, scorecard.csv, report.md with two PNGs (σ reduction against speed, a force trace)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [write_json(out / "scorecard.json", card)]
    keys = ["case", "speed_kmh", "track_class", "line", "line_seed", "actuator", "pantograph", "episodes", *SCORE_KEYS,
            *REGION_KEYS]
    paths.append(write_text(out / "scorecard.csv", csv_text(keys, [[c[k] for k in keys] for c in card["cases"]])))
    from cpvt_train.evaluate import reduction_plot

    groups = {}  # case -> one point per speed: the mean over its rows (a line case has one row per line)
    for c in card["cases"]:
        groups.setdefault(c["case"], {}).setdefault(c["speed_kmh"], []).append(c["std_reduction_pct"])
    groups = {name: [{"speed_kmh": v, "std_reduction_pct": float(np.mean(r))} for v, r in pts.items()]
              for name, pts in groups.items()}
    p1 = reduction_plot(groups, out / "reduction_vs_speed.png", size=(5.5, 3.5), fontsize=7)
    fig = Figure(figsize=(8, 3))
    ax = fig.subplots()
    tr = traces[0]
    x, f = np.asarray(tr["x_m"]), np.asarray(tr["force_N"])
    sel = (x >= tr["section"][0]) & (x <= tr["section"][1])
    ax.plot(x[sel], f[sel], lw=0.7)
    for k, (a, b) in enumerate(tr.get("overlaps_m", [])):
        if b >= tr["section"][0] and a <= tr["section"][1]:
            ax.axvspan(max(a, tr["section"][0]), min(b, tr["section"][1]), color="0.85", zorder=0,
                       label="overlap" if k == 0 else None)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("contact force (N)")
    seed_txt = f"line seed {tr['line_seed']}" if "line_seed" in tr else "first test seed"
    ax.set_title(f"{tr['case']}, {tr['speed_kmh']:g} km/h, {seed_txt} (raw force; overlaps shaded)")
    fig.tight_layout()
    p2 = out / "force_trace.png"
    savefig(fig, p2, dpi=100)
    md = [f"# Benchmark `{card['suite']}`: {card['controller']}", "", card["description"], "",
          "| case | speed (km/h) | class | line seed | Δσ (%) | mean shift (N) | σ raw / passive (N) | min (N) | loss (%) "
          "| actuator rms / >20 Hz (N) | command at limit (%) |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for c in card["cases"]:
        md.append(f"| {c['case']} | {c['speed_kmh']:g} | {c['track_class'] or '-'} | {'-' if c['line_seed'] is None else c['line_seed']} "
                  f"| {c['std_reduction_pct']:.1f} "
                  f"| {c['mean_shift_N']:+.2f} | {c['raw_std_N']:.1f} / {c['passive_raw_std_N']:.1f} | {c['min_N']:.1f} "
                  f"| {c['loss_pct']:.2f} | {c['actuator_rms_N']:.1f} / {c['actuator_hf_rms_N']:.1f} "
                  f"| {c['command_limit_pct']:.1f} |")
    s = card["summary"]["std_reduction_pct"]
    md += ["", f"σ reduction over the suite{_selection_note(card)}: mean {s['mean']:.1f} %, worst {s['min']:.1f} %.", ""]
    region = _region_sentence(card["summary"])
    if region:
        md += [region + " (σ of the 20 Hz force about the stretch mean, overlaps from "
               "their first to their last mast; `std_overlap_N`, `std_open_N` per row in the JSON and CSV).", ""]
    if len(card["summary"]["by_speed"]) > 1:
        md += ["| speed (km/h) | mean Δσ (%) | worst Δσ (%) |", "|---:|---:|---:|"]
        md += [f"| {v} | {r['mean']:.1f} | {r['min']:.1f} |" for v, r in card["summary"]["by_speed"].items()]
        md.append("")
    md += ["![σ reduction against speed](reduction_vs_speed.png)", "", "![force trace](force_trace.png)", ""]
    if card["seeds_in_training_range"]:
        md.insert(2, f"**Warning: seeds inside the training range were scored: {card['seeds_in_training_range']}.**\n")
    paths += [p1, p2, write_text(out / "report.md", "\n".join(md))]
    return paths


def default_cache() -> str:
    """The cache directory of ``cpvt benchmark``, ``evaluate`` and ``train`` unless ``--cache`` names
    one: ``$XDG_CACHE_HOME/cpvt_env`` (``~/.cache/cpvt_env``); passive runs in its ``passive/``,
    feedforward fits in its ``fits/``."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return str(Path(base) / "cpvt_env")
