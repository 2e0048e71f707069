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
from .kernel import KernelState
from .sanity import check_history_size, check_resolution, check_run_size
from .kernel import (
    C_DONE, C_HOFF, C_NSTEPS, F_SPEED, F_T, F_X0, I_ITERS, I_LOSS, I_MAXIT, I_STATUS, I_STEP, STATUS_NOCONV,
    STATUS_NONFINITE, Actuators, Histories, Links, advance_runs, advance_runs_parallel, append_run, check_run,
    new_run_list, set_run,
)
from .system import CoupledSystem, System

EN50119_SPEED_RATIO = 0.7  # EN 50119 §5.2.4: operating speed below 70 % of the wave speed (domain notes §3)
_SYSTEM_CACHE: dict[str, System] = {}
_CACHE_SIZE = 8


class SpeedWarning(UserWarning):
    """Speed above 70 % of the contact-wire wave speed (EN 50119 limit)."""


def get_system(catenary_cfg: dict, pantograph_cfg: dict, sim_cfg: dict, pantographs: int = 1,
               spacing_m: float = 0.0) -> System:
    """Build a :class:`System` or return the cached one for identical configs."""
    key = json.dumps([catenary_cfg, pantograph_cfg, sim_cfg, pantographs, spacing_m], sort_keys=True, default=str)
    sysm = _SYSTEM_CACHE.get(key)
    if sysm is None:
        check_run_size(catenary_cfg, pantograph_cfg, sim_cfg, pantographs=pantographs, spacing_m=spacing_m)
        sysm = System(catenary_cfg, pantograph_cfg, sim_cfg, pantographs, spacing_m)
        if len(_SYSTEM_CACHE) >= _CACHE_SIZE:
            _SYSTEM_CACHE.pop(next(iter(_SYSTEM_CACHE)))
        _SYSTEM_CACHE[key] = sysm
    return sysm


def contact_wire_wave_speed(catenary_cfg: dict) -> float:
    """The design wave speed sqrt(T / m) of ``catenary_cfg``'s contact wire, m/s."""
    cw = catenary_cfg["contact_wire"]
    return math.sqrt(cw["tension_N"] / cw["mass_per_length_kg_per_m"])


def check_speed(catenary_cfg: dict, speed_kmh: float, warn: bool = True) -> None:
    """Refuse a speed at or above the contact-wire wave speed; warn above 70 % of it."""
    if not (isinstance(speed_kmh, (int, float)) and math.isfinite(speed_kmh)) or speed_kmh <= 0:
        raise InputError(f"speed must be a positive number of km/h, got {speed_kmh!r}")
    c_kmh = contact_wire_wave_speed(catenary_cfg) * 3.6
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


def check_train_fits(system: System, section: tuple[float, float], run_out_m: float = 0.0) -> None:
    """Refuse a line too short for the system's pantographs: the leading one starts
    ``train_length_m`` ahead of the start offset and must not have entered the section yet,
    and the last one must pass the section (plus ``run_out_m``) while the leading one is
    still on the line. The message names the length needed."""
    if system.n_pantographs == 1:
        return
    start = system.sim_cfg["start_offset_m"]
    length = float(system.cat.x[-1])
    tl = system.train_length_m
    need = max(start + tl - section[0], 0.0) + section[1] + tl + run_out_m + 1.0
    if start + tl > section[0] or section[1] + tl + run_out_m + 1.0 > length:
        raise InputError(
            f"{system.n_pantographs} pantographs {system.spacing_m:g} m apart need a line of at least {need:.0f} m "
            f"for the analysis section [{section[0]:g}, {section[1]:g}] m; this line is {length:g} m long "
            f"(more spans, or a smaller spacing)")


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
        extra = {"pantographs": self.info["pantographs"]} if "pantographs" in self.info else {}
        return {
            "metrics": self.metrics,
            **extra,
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
        from .io import write_csv_array, write_npz, write_text  # each through a temporary file and a rename

        write_text(paths[0], json.dumps(self.to_dict(), indent=2, default=_json_default))
        write_npz(paths[1], compressed=True, **self.histories)
        h = self.histories
        cols = np.column_stack([h["t_s"], h["x_m"], h["contact_force_N"], h["contact_force_filtered_N"],
                                h["panto_disp_m"][:, 0], h["wire_height_at_contact_m"]])
        write_csv_array(paths[2], cols, delimiter=",", fmt="%.9g",
                   header="t_s,x_m,contact_force_N,contact_force_filtered_N,head_disp_m,wire_height_at_contact_m",
                   comments="")
        return paths


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


# the kernel's history arrays (kernel.Histories fields) under their names in raw_histories()
HISTORY_KEYS = ("t_s", "x_m", "contact_forces_N", "body_disp_m", "surface_at_contacts_m", "recorded_disp_m",
                "slack_bars", "iterations")


def new_histories(system: CoupledSystem, m: int) -> Histories:
    """History arrays for ``m`` steps of one subsystem (see :class:`~cpvt_env.kernel.Histories`)."""
    p, n_c, n_rec = system.body.n_dof, system.n_contacts, len(system.data.rec_dofs)
    return Histories(t=np.zeros(m), x=np.zeros(m), lam=np.zeros((m, n_c)), y=np.zeros((m, p)),
                     w=np.zeros((m, n_c)), rec=np.zeros((m, n_rec)), slack=np.zeros(m, np.int64),
                     iters=np.zeros(m, np.int64))


@dataclass(frozen=True)
class ActuatorSpec:
    """An actuator of a run: on body DOF ``dof`` of subsystem ``subsystem`` (-1: the last,
    the catenary side), a transport delay of ``delay_steps`` physics steps then a
    first-order lag of time constant ``lag_s`` (0: none)."""

    dof: int
    delay_steps: int = 0
    lag_s: float = 0.0
    subsystem: int = -1


class Stepper:
    """One run: subsystems advanced together on the same time grid (each a shared
    :class:`~cpvt_env.system.CoupledSystem` with a state of its own), the links
    between their bodies and the actuators, with preallocated histories.

    ``systems``: one system, or a list in stepping order (the last is the main one:
    ``state`` and the histories of :meth:`raw_histories` are its). ``links``: a
    :class:`~cpvt_env.kernel.Links` or None. ``actuators``: :class:`ActuatorSpec` list.
    ``total_steps`` bounds the run. Every index is checked before the compiled
    driver sees it (:func:`~cpvt_env.kernel.check_run`).
    """

    def __init__(self, systems, speed_ms: float, x0: float, total_steps: int, links: Links | None = None,
                 actuators=()):
        self.systems = list(systems) if isinstance(systems, (list, tuple)) else [systems]
        self.system = self.systems[-1]
        self.speed_ms = float(speed_ms)
        self.x0 = float(x0)
        self.states = [s.new_state(self.speed_ms, self.x0) for s in self.systems]
        self.state = self.states[-1]
        self.total_steps = int(total_steps)
        m = max(self.total_steps, 1)
        check_history_size(self.systems, m)  # refuses histories that would not fit in memory, with the estimate
        self.hists = [new_histories(s, m) for s in self.systems]
        self._h = dict(zip(HISTORY_KEYS, self.hists[-1]))
        self.data = [s.data for s in self.systems]
        self.links = links if links is not None else _no_links()
        self.actuators = build_actuators(actuators, m, self.systems[-1].dt, len(self.systems))
        self.steps_done = 0
        self.wall_s = 0.0
        self._run = None  # the typed list the compiled driver takes, built on first use
        self._ctl = np.zeros((1, 3), np.int64)
        self.advance(0)  # checks the indices and loads / compiles the kernel outside the timed integration
        self.wall_s = 0.0

    @property
    def t(self) -> float:
        return float(self.state.fs[F_T])

    stack_version = 0  # a run's tuple never changes (a LineSimulation's does, when its stack does)

    @property
    def batch_kind(self) -> tuple:
        """What the runs of one :class:`Batch` must share (subsystem kinds and contacts)."""
        return (type(self).__name__, len(self.systems), tuple(len(d.c_dof) for d in self.data))

    def run_tuple(self) -> tuple:
        """``(Ds, Ss, Hs, A, L)`` as :func:`~cpvt_env.kernel.advance_run` takes them."""
        return (tuple(self.data), tuple(self.states), tuple(self.hists), self.actuators, self.links)

    def _typed_run(self):
        if self._run is None:
            tup = self.run_tuple()
            check_run(*tup, rows=self.total_steps)
            self._run = new_run_list(tup)
        return self._run

    def set_body_force(self, force_N: np.ndarray) -> None:
        """External forces (p,) on the main body's DOFs for the next steps (N)."""
        self.state.fext[:] = force_N

    def set_command(self, cmd_N: float, actuator: int = 0) -> None:
        """Command (N) of actuator ``actuator`` for the next steps."""
        self.actuators.cmd[actuator] = cmd_N

    def switch_off_actuators(self) -> None:
        """Zero every actuator's command, force and delay line (the run goes on passive)."""
        A = self.actuators
        A.cmd[:] = 0.0
        A.f[:] = 0.0
        A.buf[:] = 0.0

    def __getstate__(self):  # the compiled driver's typed list is rebuilt after unpickling
        d = dict(self.__dict__)
        d["_run"] = None
        return d

    @property
    def failed(self) -> bool:
        """Whether a subsystem's step failed (the run cannot go on)."""
        return any(int(st.ist[I_STATUS]) != 0 for st in self.states)

    def advance(self, n_steps: int) -> int:
        """Integrate ``n_steps`` more steps (fewer at the end of the run); returns steps done.
        A failed run raises its SimulationError again instead of stepping on."""
        if self.failed:
            self._after(0)
        n_steps = max(0, min(int(n_steps), self.total_steps - self.steps_done))
        ctl = self._ctl
        run = self._typed_run()
        done = 0
        while True:
            chunk = self._chunk_limit(n_steps - done)
            ctl[0, C_NSTEPS] = chunk
            ctl[0, C_HOFF] = self.steps_done
            t0 = time.perf_counter()
            advance_runs(run, ctl)
            self.wall_s += time.perf_counter() - t0
            d = int(ctl[0, C_DONE])
            self._after_chunk(d)
            self._after(d)
            done += d
            if d < chunk or done >= n_steps:
                return done

    def _chunk_limit(self, n: int) -> int:
        """Steps the compiled driver may take in one call before host-side work is due (the
        CPVT track window's shift); does that work when it is due now."""
        return n

    def _after_chunk(self, done: int) -> None:
        """Bookkeeping of host-side work after ``done`` steps (see :meth:`_chunk_limit`)."""

    def _after(self, done: int) -> None:
        """Book ``done`` steps and raise the SimulationError of a failed subsystem."""
        self.steps_done += done
        for st in self.states:
            status = int(st.ist[I_STATUS])
            if status != 0:
                raise run_failure(status, self.t, self.steps_done, self.x0 + self.speed_ms * self.t)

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

    def contact_force_history(self, start: int, contact: int = 0) -> np.ndarray:
        """Force (N) at a contact of the main subsystem for steps ``start .. steps_done - 1`` (a view)."""
        return self.hists[-1].lam[max(start, 0): self.steps_done, contact]

    def actuator_history(self, start: int, actuator: int = 0) -> np.ndarray:
        """Actuator force (N) for steps ``start .. steps_done - 1`` (a view)."""
        return self.actuators.hist[max(start, 0): self.steps_done, actuator]

    def raw_histories(self, subsystem: int = -1) -> dict:
        h = self.hists[subsystem]
        return {k: v[: self.steps_done] for k, v in zip(HISTORY_KEYS, h)}

    def _arrays(self):
        """Every array a run changes: states, actuator state, histories (for snapshots)."""
        out = [a for st in self.states for a in st]
        A = self.actuators
        out += [A.buf, A.pos, A.cmd, A.f]
        return out

    def snapshot(self) -> dict:
        """Copy of everything a run changes (state arrays, histories so far), for :meth:`restore`."""
        k = self.steps_done
        return {"state": [np.array(a, copy=True) for a in self._arrays()], "steps": k,
                "h": [[a[:k].copy() for a in h] for h in self.hists], "act": self.actuators.hist[:k].copy()}

    def restored_copy(self, snap: dict) -> "Stepper":
        """A new run with arrays of its own, at a :meth:`snapshot` of this one (no static
        solve, no kernel check of new shapes): what a cached run-in is restored into, so
        that histories handed out from earlier episodes stay as they were."""
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.states = [KernelState(*(np.empty_like(a) for a in st)) for st in self.states]
        new.state = new.states[-1]
        new.hists = [Histories(*(np.empty_like(a) for a in h)) for h in self.hists]
        new._h = dict(zip(HISTORY_KEYS, new.hists[-1]))
        new.actuators = self.actuators._replace(buf=np.empty_like(self.actuators.buf),
                                                pos=np.empty_like(self.actuators.pos),
                                                cmd=np.empty_like(self.actuators.cmd),
                                                f=np.empty_like(self.actuators.f),
                                                hist=np.zeros_like(self.actuators.hist))
        new.data = list(self.data)
        new._run = None
        new._ctl = np.zeros((1, 3), np.int64)
        new._copy_extra()
        new.restore(snap)
        return new

    def _copy_extra(self) -> None:
        """Hook for subclasses with more per-run arrays (see restored_copy)."""

    def restore(self, snap: dict) -> None:
        """Return to a :meth:`snapshot` of a run on the same systems (in place, no allocation of state)."""
        for dst, src in zip(self._arrays(), snap["state"]):
            np.copyto(dst, src)
        k = self.steps_done = snap["steps"]
        for h, hs in zip(self.hists, snap["h"]):
            for dst, src in zip(h, hs):
                dst[:k] = src
        self.actuators.hist[:k] = snap["act"]
        self.wall_s = 0.0


def run_failure(status: int, t: float, step: int, x: float) -> SimulationError:
    """The error of a run whose kernel ``status`` is set (see :mod:`cpvt_env.kernel`), at time
    ``t`` (s), history step ``step`` and reference position ``x`` (m)."""
    where = f"at t = {t:.4f} s (step {step}, x = {x:.2f} m)"
    if status == STATUS_NONFINITE:
        return SimulationError(f"numerical blow-up {where}: non-finite or > 5 m displacement")
    if status == STATUS_NOCONV:
        return SimulationError(f"contact/dropper active-set iteration did not converge {where}")
    return SimulationError(f"a contact left the structure {where}")


def displacement_means(y: np.ndarray, static_up: np.ndarray, head: int, frame: int, start: int,
                       steps_done: int) -> tuple[float, float]:
    """Mean displacement (m) of body DOFs ``head`` and ``frame`` from ``static_up`` over the
    history rows ``start .. steps_done - 1`` of ``y`` (the steps run; row ``steps_done`` is
    not written yet), as the simulations' ``measurements`` read them."""
    if isinstance(start, bool) or not isinstance(start, (int, np.integer)) or not 0 <= start < steps_done:
        raise InputError(f"start must be a step in 0..{steps_done - 1} (the steps run), got {start!r}")
    y = y[start:steps_done]
    return float(y[:, head].mean() - static_up[head]), float(y[:, frame].mean() - static_up[frame])


def _no_links() -> Links:
    z = np.zeros(0, np.int64)
    return Links(src=z, dst=z.copy(), src_dof=np.zeros((0, 2), np.int64), src_w=np.zeros((0, 2)),
                 dst_dof=z.copy(), k=np.zeros(0), c=np.zeros(0), feedback=z.copy())


def build_actuators(specs, m: int, dt: float, n_sys: int = 1) -> Actuators:
    """The kernel's :class:`~cpvt_env.kernel.Actuators` of ``specs`` (:class:`ActuatorSpec`) for a
    run of ``n_sys`` subsystems, time step ``dt`` (s), with ``m`` history rows."""
    n_a = len(specs)
    subs = np.array([s.subsystem % n_sys if -n_sys <= s.subsystem < n_sys else s.subsystem for s in specs], np.int64)
    nd = np.array([int(s.delay_steps) for s in specs], np.int64)
    if np.any(nd < 0):
        raise InputError("actuator delay must be a non-negative number of steps")
    lag_a = np.array([1.0 - math.exp(-dt / s.lag_s) if s.lag_s > 0 else 1.0 for s in specs])
    return Actuators(sys=subs, dof=np.array([int(s.dof) for s in specs], np.int64), nd=nd,
                     buf=np.zeros((n_a, max(int(nd.max()) if n_a else 1, 1))), pos=np.zeros(n_a, np.int64),
                     lag_a=lag_a, cmd=np.zeros(n_a), f=np.zeros(n_a), hist=np.zeros((m, n_a)))


class Batch:
    """Runs of one kind (``batch_kind``: a Stepper's type, subsystem and contact counts; any
    LineSimulation) advanced in one compiled call, spread over the cores. Run ``i`` gives
    bit-identical results to the same run advanced alone: each run's arithmetic is
    :func:`~cpvt_env.kernel.advance_run`'s."""

    def __init__(self, runs: list):
        if not runs:
            raise InputError("a batch needs at least one run")
        if len({id(r) for r in runs}) != len(runs):
            raise InputError("a batch holds each run once (the same run twice would be advanced by two threads)")
        kinds = {r.batch_kind for r in runs}
        if len(kinds) > 1:
            raise InputError(f"a batch holds runs of one kind (batch_kind), got {sorted(kinds)}")
        self.runs = list(runs)
        lst = None
        for r in self.runs:
            tup = r.run_tuple()
            check_run(*tup, rows=r.total_steps)
            if lst is None:
                lst = new_run_list(tup)
            else:
                append_run(lst, tup)
        self._list = lst
        self._versions = [r.stack_version for r in self.runs]
        self._ctl = np.zeros((len(runs), 3), np.int64)

    def __len__(self) -> int:
        return len(self.runs)

    def __getstate__(self):  # the typed list is rebuilt from the runs after unpickling
        return {"runs": self.runs}

    def __setstate__(self, state):
        self.__init__(state["runs"])

    def replace(self, i: int, run) -> None:
        """Put a new run (same structure) in slot ``i``."""
        if any(r is run for j, r in enumerate(self.runs) if j != i):
            raise InputError("a batch holds each run once")
        if run.batch_kind != self.runs[i].batch_kind:
            raise InputError(f"a batch holds runs of one kind (batch_kind), got {run.batch_kind} for {self.runs[i].batch_kind}")
        tup = run.run_tuple()
        check_run(*tup, rows=run.total_steps)
        set_run(self._list, i, tup)
        self.runs[i] = run
        self._versions[i] = run.stack_version

    def advance(self, n_steps) -> np.ndarray:
        """Advance run ``i`` by ``n_steps[i]`` (an int: all alike; fewer at a run's end). Returns the
        steps done. A failed run stops; its SimulationError is in ``errors`` as ``(i, exc)``
        once every run has advanced."""
        n = np.broadcast_to(np.asarray(n_steps, np.int64), (len(self.runs),))
        left = np.array([max(0, min(int(n[i]), r.total_steps - r.steps_done)) for i, r in enumerate(self.runs)])
        total = np.zeros(len(self.runs), np.int64)
        ctl = self._ctl
        errors = {}
        for i, r in enumerate(self.runs):  # a failed run does not step on
            if r.failed:
                left[i] = 0
                try:
                    r._after(0)
                except SimulationError as exc:
                    errors[i] = exc
        while np.any(left > 0):
            for i, r in enumerate(self.runs):
                try:  # host-side work due now (a line run's restack) may fail: that run stops there
                    ctl[i, C_NSTEPS] = r._chunk_limit(int(left[i])) if left[i] > 0 else 0
                except SimulationError as exc:
                    errors.setdefault(i, exc)
                    left[i] = 0
                    ctl[i, C_NSTEPS] = 0
                ctl[i, C_HOFF] = r.steps_done
                if r.stack_version != self._versions[i]:  # a line run moved onto a new stack
                    self.replace(i, r)
            asked = ctl[:, C_NSTEPS].copy()
            t0 = time.perf_counter()
            (advance_runs_parallel if len(self.runs) > 1 else advance_runs)(self._list, ctl)
            wall = time.perf_counter() - t0
            for i, r in enumerate(self.runs):
                if asked[i] == 0:
                    continue
                d = int(ctl[i, C_DONE])
                r.wall_s += wall / max(np.count_nonzero(asked), 1)
                r._after_chunk(d)
                total[i] += d
                left[i] -= d
                try:
                    r._after(d)
                except SimulationError as exc:
                    errors.setdefault(i, exc)  # the first failure; the run stops there
                    left[i] = 0
                if d < asked[i]:
                    left[i] = 0
        self.errors = sorted(errors.items())
        return total


@dataclass(frozen=True)
class Measurements:
    """What the sensors of one pantograph read now (SI units): contact force (N), head and
    frame (bottom stage) displacement from the static start (m) and velocity (m/s),
    position of the contact along the line (m)."""

    contact_force_N: float
    head_disp_m: float
    head_vel_m_s: float
    frame_disp_m: float
    frame_vel_m_s: float
    x_m: float


class Simulation(Stepper):
    """One catenary–pantograph run on a shared :class:`System` (one or more pantographs).

    Parameters
    ----------
    system: the shared assembled system.
    speed_kmh: train speed (km/h).
    start_m: start position of the leading pantograph (m); default: the simulation config's
        start offset plus the length of the train of pantographs (the last one starts there).
    actuators: :class:`ActuatorSpec` list (DOFs of the pantograph body: ``system.stage_dof``).
    """

    def __init__(self, system: System, speed_kmh: float, start_m: float | None = None, actuators=(),
                 _upstream=(), _links=None):
        check_speed(system.catenary_cfg, speed_kmh)
        self.speed_kmh = float(speed_kmh)
        x0 = system.sim_cfg["start_offset_m"] + system.train_length_m if start_m is None else float(start_m)
        speed_ms = self.speed_kmh / 3.6
        total = int(math.floor((system.cat.x[-1] - x0) / (speed_ms * system.dt) * (1 - 1e-12))) - 1
        super().__init__(list(_upstream) + [system], speed_ms, x0, total, _links, actuators)
        self._static_up = self.state.up.copy()

    def set_actuator_force(self, force_N: float, stage: int = 0, pantograph: int = 0) -> None:
        """Set the external force (N) on ``stage`` (0 = head) of ``pantograph`` for the next steps."""
        self.state.fext[:] = 0.0
        self.state.fext[self.system.stage_dof(pantograph, stage)] = force_N

    def measurements(self, pantograph: int = 0) -> Measurements:
        """Sensor readings of ``pantograph`` (0 = leading) now."""
        st, sysm = self.state, self.system
        head, frame = sysm.stage_dof(pantograph, 0), sysm.stage_dof(pantograph, -1)
        up, vp, up0 = st.up, st.vp, self._static_up
        return Measurements(float(st.c_lam[pantograph]), float(up[head] - up0[head]), float(vp[head]),
                            float(up[frame] - up0[frame]), float(vp[frame]),
                            float(st.fs[F_X0] + st.fs[F_SPEED] * st.fs[F_T] + sysm.contacts[1][pantograph]))

    def actuator_force(self, actuator: int = 0) -> float:
        """Actuator force now (after delay and lag), N."""
        return float(self.actuators.f[actuator])

    def displacement_means(self, pantograph: int = 0, start: int = 0) -> tuple[float, float]:
        """Mean head and frame displacement (m) of ``pantograph`` from the static start, over the
        history rows ``start .. steps_done - 1`` (:func:`displacement_means`)."""
        sysm = self.system
        return displacement_means(self.hists[-1].y, self._static_up, sysm.stage_dof(pantograph, 0),
                                  sysm.stage_dof(pantograph, -1), start, self.steps_done)

    def run(self, progress: bool = False) -> "Result":
        """Integrate to the end of the line and analyse."""
        self.run_all(progress, desc=f"{self.speed_kmh:g} km/h")
        return self.result()

    def histories(self, pantograph: int = 0) -> dict:
        """CP histories of ``pantograph`` under their public names (see :class:`Result`);
        ``x_m`` is that pantograph's position."""
        h = self.raw_histories()
        sl = self.system.body_slice(pantograph)
        off = self.system.contacts[1][pantograph]
        return {
            "t_s": h["t_s"], "x_m": h["x_m"] + off if off != 0.0 else h["x_m"],
            "contact_force_N": h["contact_forces_N"][:, pantograph], "panto_disp_m": h["body_disp_m"][:, sl],
            "wire_height_at_contact_m": h["surface_at_contacts_m"][:, pantograph],
            "support_uplift_m": h["recorded_disp_m"], "slack_droppers": h["slack_bars"],
            "iterations": h["iterations"],
        }

    def result(self, section: tuple[float, float] | None = None, pantograph: int = 0, others: bool = True) -> Result:
        """Analyse what has been integrated so far: metrics and histories of ``pantograph``
        (default the leading one). With several and ``others``, ``info["pantographs"]`` holds
        each one's metrics over the same stretch of line (``None`` for one that has not
        passed the whole section yet)."""
        sysm = self.system
        section = default_section(sysm) if section is None else section
        sysm.stage_dof(pantograph, 0)  # checks the index
        h, ana = self._analyse(pantograph, section)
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
            "support_x_m": [float(v) for v in sysm.cat.x[sysm.cat.support_nodes]],
            "catenary": sysm.cat.info,
        }
        if sysm.n_pantographs > 1 and others:
            info["pantographs"] = [
                {"position": "leading" if i == 0 else "trailing", "offset_m": -float(sysm.contacts[1][i]),
                 "metrics": ana["metrics"] if i == pantograph % sysm.n_pantographs
                 else (self._analyse(i, section)[1]["metrics"] if self._covers(i, section) else None)}
                for i in range(sysm.n_pantographs)]
        config = {"catenary": sysm.catenary_cfg, "pantograph": sysm.pantograph_cfg,
                  "simulation": sysm.sim_cfg, "speed_kmh": self.speed_kmh, "start_m": self.x0,
                  "pantographs": sysm.n_pantographs, "spacing_m": sysm.spacing_m}
        return Result(ana["metrics"], ana["indicators"], h, self.t, self.wall_s, config, info)

    def _covers(self, i: int, section) -> bool:
        """Whether pantograph ``i`` has passed the whole ``section``."""
        if self.steps_done == 0:
            return False
        x_now = self.hists[-1].x[self.steps_done - 1] + self.system.contacts[1][i]
        return bool(x_now >= section[1])

    def _analyse(self, i: int, section) -> tuple[dict, dict]:
        """Histories and EN 50317 analysis of pantograph ``i`` over ``section``. With several
        pantographs, the uplift at each support counts only while this pantograph is within
        ``min(spacing / 2, span)`` of that support, so another pantograph's passage is not
        attributed to it."""
        sysm = self.system
        h = self.histories(i)
        sup_x = sysm.cat.x[sysm.cat.support_nodes]
        uplift = h["support_uplift_m"]
        if sysm.n_pantographs > 1:
            span = sysm.cat.span_bounds(1, 1)[1] - sysm.cat.span_bounds(1, 1)[0]
            margin = min(0.5 * sysm.spacing_m, span)
            near = np.abs(h["x_m"][:, None] - sup_x[None, :]) <= margin
            uplift = np.where(near, uplift, -np.inf)
        ana, filt = contact_metrics(h["t_s"], h["x_m"], h["contact_force_N"], h["panto_disp_m"][:, 0],
                                    sup_x, uplift, section, sysm.sim_cfg["filter"])
        h["contact_force_filtered_N"] = filt
        return h, ana


def resolve_configs(catenary="en50318", pantograph="en50318", simulation="default", dt=None, element_length=None):
    """Load the three configs, applying ``dt`` / ``element_length`` overrides. Dicts go
    through the same schema and cross-key rules as YAML files (``validate_config``)."""
    from .config import validate_config

    def get(kind, spec):
        if isinstance(spec, dict):
            return validate_config(kind, spec, spec.get("_source") or f"{kind}=<dict>")
        return load_config(kind, spec)

    cat, pan, sim = get("catenary", catenary), get("pantograph", pantograph), get("simulation", simulation)
    sim = override(sim, "--dt", time_step_s=dt) if dt is not None else sim
    sim = override(sim, "--element-length", element_length_m=element_length) if element_length is not None else sim
    # the converged range (warns); the filter's time-step limit is a schema rule (config.check_filter_step)
    check_resolution(cat, sim)
    return cat, pan, sim


def simulate(catenary="en50318", pantograph="en50318", speed_kmh: float = 300.0, *, simulation="default",
             dt: float | None = None, element_length: float | None = None, start_m: float | None = None,
             pantographs: int = 1, spacing_m: float = 0.0, progress: bool = False) -> Result:
    """Run one passive catenary–pantograph simulation and analyse it.

    ``catenary``/``pantograph``/``simulation`` are config names (``configs/<kind>/NAME.yaml``),
    paths, or already-loaded config dicts. ``dt`` (s) and ``element_length`` (m) override
    the simulation config. ``pantographs`` identical pantographs run ``spacing_m`` apart
    (the leading one first); the result's metrics are the leading one's and
    ``info["pantographs"]`` holds each one's over the same analysis section.
    """
    cat, pan, sim = resolve_configs(catenary, pantograph, simulation, dt, element_length)
    check_speed(cat, speed_kmh, warn=False)  # refuse before building; Simulation warns
    check_run_size(cat, pan, sim, speed_kmh, pantographs=pantographs, spacing_m=spacing_m, start_m=start_m)
    system = get_system(cat, pan, sim, pantographs, spacing_m)
    if start_m is None:
        check_train_fits(system, default_section(system))
    return Simulation(system, speed_kmh, start_m).run(progress=progress)
