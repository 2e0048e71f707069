"""One passive (or externally forced) run of the catenary–pantograph model.

``simulate(catenary="en50318", pantograph="en50318", speed_kmh=300)`` is the
Python mirror of ``cpvt simulate``: it resolves the configs, builds (or reuses)
the shared :class:`~cpvt_env.system.System`, integrates from the start
position to the end of the catenary and returns a :class:`Result`.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .analysis import contact_metrics
from .config import load_config, override
from .errors import InputError, SimulationError
from .kernel import (
    F_T, I_ITERS, I_LOSS, I_MAXIT, I_STATUS, I_STEP, STATUS_NOCONV, STATUS_NONFINITE, STATUS_OFF_END, advance,
)
from .system import CoupledSystem, System

EN50119_SPEED_RATIO = 0.7  # EN 50119 §5.2.4: operating speed below 70 % of the wave speed (domain notes §3)
_SYSTEM_CACHE: dict[str, System] = {}
_CACHE_SIZE = 8


class SpeedWarning(UserWarning):
    """Speed above 70 % of the contact-wire wave speed (EN 50119 limit)."""


def get_system(catenary_cfg: dict, pantograph_cfg: dict, sim_cfg: dict) -> System:
    """Build a :class:`System` or return the cached one for identical configs."""
    key = json.dumps([catenary_cfg, pantograph_cfg, sim_cfg], sort_keys=True, default=str)
    sysm = _SYSTEM_CACHE.get(key)
    if sysm is None:
        sysm = System(catenary_cfg, pantograph_cfg, sim_cfg)
        if len(_SYSTEM_CACHE) >= _CACHE_SIZE:
            _SYSTEM_CACHE.pop(next(iter(_SYSTEM_CACHE)))
        _SYSTEM_CACHE[key] = sysm
    return sysm


def check_speed(catenary_cfg: dict, speed_kmh: float, warn: bool = True) -> None:
    """Refuse a speed at or above the contact-wire wave speed; warn above 70 % of it."""
    if not (isinstance(speed_kmh, (int, float)) and math.isfinite(speed_kmh)) or speed_kmh <= 0:
        raise InputError(f"speed must be a positive number of km/h, got {speed_kmh!r}")
    cw = catenary_cfg["contact_wire"]
    c_kmh = math.sqrt(cw["tension_N"] / cw["mass_per_length_kg_per_m"]) * 3.6
    src = catenary_cfg.get("_source", "catenary config")
    if speed_kmh >= c_kmh:
        raise InputError(
            f"speed {speed_kmh:g} km/h is at or above the contact-wire wave speed {c_kmh:.1f} km/h "
            f"({src}: contact_wire.tension_N / mass_per_length_kg_per_m)"
        )
    if warn and speed_kmh > EN50119_SPEED_RATIO * c_kmh:
        warnings.warn(
            f"speed {speed_kmh:g} km/h is {100 * speed_kmh / c_kmh:.0f} % of the contact-wire wave speed "
            f"{c_kmh:.1f} km/h ({src}), above the EN 50119 limit of 70 %",
            SpeedWarning,
            stacklevel=3,
        )


def default_section(system: System) -> tuple[float, float]:
    """Analysis section (m): spans ``first_span..last_span`` of the simulation config;
    an unset first span defaults to the first of the two central spans, an unset
    last span to the one after the first."""
    n_span = system.catenary_cfg["spans"]["number"]
    a = system.sim_cfg["analysis"]
    first = a["first_span"] if a["first_span"] is not None else n_span // 2
    last = a["last_span"] if a["last_span"] is not None else first + 1
    if not 1 <= first <= last <= n_span:
        src = system.sim_cfg.get("_source", "simulation config")
        raise InputError(f"{src}: analysis spans {first}..{last} outside 1..{n_span} (or last before first)")
    return system.cat.span_bounds(first, last)


@dataclass
class Result:
    """Outcome of one run.

    ``histories`` holds arrays over the ``m`` recorded steps: ``t_s``, ``x_m``,
    ``contact_force_N`` (raw), ``contact_force_filtered_N``,
    ``panto_disp_m`` (m, n_stage; stage 1 = head), ``wire_height_at_contact_m``,
    ``support_uplift_m`` (m, n_support), ``slack_droppers``, ``iterations``.
    """

    metrics: dict
    indicators: dict
    histories: dict
    simulated_s: float
    wall_s: float
    config: dict
    info: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "metrics": self.metrics,
            "indicators": self.indicators,
            "simulated_s": self.simulated_s,
            "wall_s": self.wall_s,
            "info": self.info,
            "config": self.config,
        }

    def save(self, out_dir: str | Path, stem: str = "simulation") -> list[Path]:
        """Write ``stem.json``, ``stem.npz`` (all histories) and ``stem.csv`` (main channels)."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = [out / f"{stem}.json", out / f"{stem}.npz", out / f"{stem}.csv"]
        paths[0].write_text(json.dumps(self.to_dict(), indent=2, default=_json_default))
        np.savez_compressed(paths[1], **self.histories)
        h = self.histories
        cols = np.column_stack([h["t_s"], h["x_m"], h["contact_force_N"], h["contact_force_filtered_N"],
                                h["panto_disp_m"][:, 0], h["wire_height_at_contact_m"]])
        np.savetxt(paths[2], cols, delimiter=",", fmt="%.9g",
                   header="t_s,x_m,contact_force_N,contact_force_filtered_N,head_disp_m,wire_height_at_contact_m",
                   comments="")
        return paths


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


# the kernel's history arrays, in the order of its arguments (h_t, h_x, h_lam, h_y, h_w, h_rec, h_slack, h_iter)
HISTORY_KEYS = ("t_s", "x_m", "contact_forces_N", "body_disp_m", "surface_at_contacts_m", "recorded_disp_m",
                "slack_bars", "iterations")


class Stepper:
    """State of one run on a shared :class:`~cpvt_env.system.CoupledSystem`, with
    preallocated histories. ``total_steps`` bounds the run."""

    def __init__(self, system: CoupledSystem, speed_ms: float, x0: float, total_steps: int):
        self.system = system
        self.speed_ms = float(speed_ms)
        self.x0 = float(x0)
        self.state = system.new_state(self.speed_ms, self.x0)
        self.total_steps = int(total_steps)
        p = system.body.n_dof
        n_c = system.n_contacts
        n_rec = len(system.data.rec_dofs)
        m = max(self.total_steps, 1)
        self._h = {
            "t_s": np.zeros(m), "x_m": np.zeros(m), "contact_forces_N": np.zeros((m, n_c)),
            "body_disp_m": np.zeros((m, p)), "surface_at_contacts_m": np.zeros((m, n_c)),
            "recorded_disp_m": np.zeros((m, n_rec)), "slack_bars": np.zeros(m, np.int64),
            "iterations": np.zeros(m, np.int64),
        }
        self.steps_done = 0
        self.wall_s = 0.0
        self._aa_entry = None  # compiled entry point of advance_actuated, once its types are known
        self._h_args = None  # the history arrays in kernel argument order
        self.advance(0)  # loads / compiles the kernel outside the timed integration

    @property
    def t(self) -> float:
        return float(self.state.fs[F_T])

    def set_body_force(self, force_N: np.ndarray) -> None:
        """External forces (p,) on the body DOFs for the next steps (N)."""
        self.state.fact[:] = force_N

    def advance(self, n_steps: int) -> int:
        """Integrate ``n_steps`` more steps (fewer at the end of the run); returns steps done."""
        n_steps = max(0, min(n_steps, self.total_steps - self.steps_done))
        h = self._h
        t0 = time.perf_counter()
        done = advance(self.system.data, self.state, n_steps, *(h[k] for k in HISTORY_KEYS), self.steps_done)
        self.wall_s += time.perf_counter() - t0
        self.steps_done += done
        status = int(self.state.ist[I_STATUS])
        if status != 0:
            where = f"at t = {self.t:.4f} s (step {self.steps_done}, x = {self.x0 + self.speed_ms * self.t:.2f} m)"
            if status == STATUS_NONFINITE:
                raise SimulationError(f"numerical blow-up {where}: non-finite or > 5 m displacement")
            if status == STATUS_NOCONV:
                raise SimulationError(f"contact/dropper active-set iteration did not converge {where}")
            if status == STATUS_OFF_END:
                raise SimulationError(f"a contact left the structure {where}")
        return done

    def run_all(self, progress: bool = False, desc: str = "") -> None:
        """Integrate to ``total_steps`` (progress bar after 2 s when asked)."""
        chunk = max(1, self.total_steps // 200)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=self.total_steps, unit="step", desc=desc, leave=False, delay=2.0)
        try:
            while self.steps_done < self.total_steps:
                d = self.advance(chunk)
                if bar is not None:
                    bar.update(d)
        finally:
            if bar is not None:
                bar.close()

    def contact_force_history(self, start: int) -> np.ndarray:
        """Force (N) at the first contact for steps ``start .. steps_done - 1`` (a view)."""
        return self._h["contact_forces_N"][max(start, 0): self.steps_done, 0]

    def raw_histories(self) -> dict:
        return {k: v[: self.steps_done] for k, v in self._h.items()}

    def snapshot(self) -> dict:
        """Copy of everything a run changes (state arrays, histories so far), for :meth:`restore`."""
        return {"state": [np.array(a, copy=True) for a in self.state], "steps": self.steps_done,
                "h": {k: v[: self.steps_done].copy() for k, v in self._h.items()}}

    def restore(self, snap: dict) -> None:
        """Return to a :meth:`snapshot` of a run on the same system (in place, no allocation of state)."""
        for dst, src in zip(self.state, snap["state"]):
            np.copyto(dst, src)
        self.steps_done = snap["steps"]
        for k, v in snap["h"].items():
            self._h[k][: self.steps_done] = v
        self.wall_s = 0.0


class Simulation(Stepper):
    """One catenary–pantograph run on a shared :class:`System`.

    Parameters
    ----------
    system: the shared assembled system.
    speed_kmh: train speed (km/h).
    start_m: start position of the pantograph (m); default from the simulation config.
    """

    def __init__(self, system: System, speed_kmh: float, start_m: float | None = None):
        check_speed(system.catenary_cfg, speed_kmh)
        self.speed_kmh = float(speed_kmh)
        x0 = system.sim_cfg["start_offset_m"] if start_m is None else float(start_m)
        speed_ms = self.speed_kmh / 3.6
        total = int(math.floor((system.cat.x[-1] - x0) / (speed_ms * system.dt) * (1 - 1e-12))) - 1
        super().__init__(system, speed_ms, x0, total)

    def set_actuator_force(self, force_N: float, stage: int = 0) -> None:
        """Set the external (actuator) force on pantograph ``stage`` (0 = head) for the next steps."""
        self.state.fact[:] = 0.0
        self.state.fact[stage] = force_N

    def advance_actuated(self, n_steps: int, cmd_N: float, actuator: dict) -> tuple[int, int, np.ndarray]:
        """``n_steps`` steps with the actuator model of ``actuator`` (keys ``delay_buf``,
        ``delay_pos``, ``lag_a``, ``stage``, ``f_act``; updated in place) driven by the
        command ``cmd_N``. Returns (steps done, steps with contact lost, actuator force per step)."""
        from .kernel import advance_actuated

        n_steps = max(0, min(n_steps, self.total_steps - self.steps_done))
        h = self._h
        f_hist = np.zeros(n_steps)
        t0 = time.perf_counter()
        fn = advance_actuated if self._aa_entry is None else self._aa_entry
        if self._h_args is None:  # the history arrays are filled in place, never replaced
            self._h_args = tuple(h[k] for k in HISTORY_KEYS)
        done, lost = fn(
            self.system.data, self.state, n_steps, float(cmd_N), actuator["delay_buf"], actuator["delay_pos"],
            float(actuator["lag_a"]), int(actuator["stage"]), actuator["f_act"], *self._h_args,
            self.steps_done, f_hist)
        self.wall_s += time.perf_counter() - t0
        if self._aa_entry is None and len(advance_actuated.signatures) == 1:
            # skip the dispatcher's argument typing on later calls (the types never change)
            self._aa_entry = advance_actuated.overloads[advance_actuated.signatures[0]].entry_point
        self.steps_done += done
        if int(self.state.ist[I_STATUS]) != 0:
            Stepper.advance(self, 0)  # raises the SimulationError for that status
        return done, lost, f_hist[:done]

    def run(self, progress: bool = False) -> "Result":
        """Integrate to the end of the line and analyse."""
        self.run_all(progress, desc=f"{self.speed_kmh:g} km/h")
        return self.result()

    def histories(self) -> dict:
        """CP histories under their public names (see :class:`Result`)."""
        h = self.raw_histories()
        return {
            "t_s": h["t_s"], "x_m": h["x_m"], "contact_force_N": h["contact_forces_N"][:, 0],
            "panto_disp_m": h["body_disp_m"], "wire_height_at_contact_m": h["surface_at_contacts_m"][:, 0],
            "support_uplift_m": h["recorded_disp_m"], "slack_droppers": h["slack_bars"],
            "iterations": h["iterations"],
        }

    def result(self, section: tuple[float, float] | None = None) -> Result:
        """Analyse what has been integrated so far."""
        sysm = self.system
        h = self.histories()
        section = default_section(sysm) if section is None else section
        sup_x = sysm.cat.x[sysm.cat.support_nodes]
        ana, filt = contact_metrics(h["t_s"], h["x_m"], h["contact_force_N"], h["panto_disp_m"][:, 0],
                                    sup_x, h["support_uplift_m"], section, sysm.sim_cfg["filter"])
        h["contact_force_filtered_N"] = filt
        st = self.state.ist
        info = {
            "n_dof": sysm.n_dof,
            "bandwidth": sysm.bandwidth,
            "inverse_window_half_width_dof": sysm.window_half_width,
            "dt_s": sysm.dt,
            "element_length_m": sysm.sim_cfg["element_length_m"],
            "steps": int(st[I_STEP]),
            "iterations_per_step": float(st[I_ITERS]) / max(int(st[I_STEP]), 1),
            "iterations_max": int(st[I_MAXIT]),
            "contact_loss_steps_total": int(st[I_LOSS]),
            "build_s": sysm.build_s,
            "support_x_m": [float(v) for v in sup_x],
            "catenary": sysm.cat.info,
        }
        config = {"catenary": sysm.catenary_cfg, "pantograph": sysm.pantograph_cfg,
                  "simulation": sysm.sim_cfg, "speed_kmh": self.speed_kmh, "start_m": self.x0}
        return Result(ana["metrics"], ana["indicators"], h, self.t, self.wall_s, config, info)


def resolve_configs(catenary="en50318", pantograph="en50318", simulation="default", dt=None, element_length=None):
    """Load the three configs, applying ``dt`` / ``element_length`` overrides."""
    cat = catenary if isinstance(catenary, dict) else load_config("catenary", catenary)
    pan = pantograph if isinstance(pantograph, dict) else load_config("pantograph", pantograph)
    sim = simulation if isinstance(simulation, dict) else load_config("simulation", simulation)
    sim = override(sim, "--dt", time_step_s=dt) if dt is not None else sim
    sim = override(sim, "--element-length", element_length_m=element_length) if element_length is not None else sim
    return cat, pan, sim


def simulate(catenary="en50318", pantograph="en50318", speed_kmh: float = 300.0, *, simulation="default",
             dt: float | None = None, element_length: float | None = None, start_m: float | None = None,
             progress: bool = False) -> Result:
    """Run one passive catenary–pantograph simulation and analyse it.

    ``catenary``/``pantograph``/``simulation`` are config names (``configs/<kind>/NAME.yaml``),
    paths, or already-loaded config dicts. ``dt`` (s) and ``element_length`` (m) override
    the simulation config.
    """
    cat, pan, sim = resolve_configs(catenary, pantograph, simulation, dt, element_length)
    check_speed(cat, speed_kmh, warn=False)  # refuse before building; Simulation warns
    system = get_system(cat, pan, sim)
    return Simulation(system, speed_kmh, start_m).run(progress=progress)
