"""Numerical sanity limits of a run, checked before anything is built.

* **Memory.** :func:`estimate_run` estimates, from the configs alone, the memory a
  run needs and :func:`check_run_size` refuses (one-line :class:`InputError`,
  the estimate in the message) a run whose estimate exceeds the limit: the
  memory the machine has available now (``MemAvailable`` of ``/proc/meminfo``,
  else ``os.sysconf``), or ``CPVT_MEMORY_LIMIT_GB`` when that is set. The terms:

  - nodes ≈ line length / element length + supports + droppers (every support,
    dropper, stitch clamp and stitch dropper is a node; the exact count of
    ``build_mesh`` is computed without building it), 4 DOFs per node plus 2 per
    stitch-wire element (a ``stitch_wire`` section), plus the body's DOFs;
  - banded matrices and solver vectors: ``BANDED_DOUBLES_PER_DOF`` doubles per DOF;
  - the windowed columns of the inverse effective matrix: 2 per node plus 1 per
    dropper, each bounded by the structure's length (the window half-width is
    about 67 DOFs at 1 ms and 0.5 m but grows with the time step, and it is known
    only once the system is factorised). An upper bound: the build keeps only
    the windows (two passes over the columns), so for long lines this term is
    pessimistic. Measured peaks when the build still kept every full column:
    108 MB at the defaults, 1.49 GB at 0.125 m, 5.8 GB at 0.0625 m, against
    estimates of 97 MB, 1.49 GB and 5.9 GB;
  - histories: steps × (4 + 2 × contacts + body DOFs + recorded supports)
    doubles, steps = (line length − start) / (speed × dt).

  ``get_system`` checks the structure (it has no speed), ``simulate`` and
  ``simulate_cpvt`` the whole run, histories included.

* **Resolution** (:func:`check_resolution`, from ``resolve_configs``): the
  analysis low-pass needs ``time_step_s < 1 / (2 cutoff_Hz)`` (refused by the
  config schema, :mod:`cpvt_env.config`); an element length or time step beyond
  the range the convergence study of ``docs/validation.md`` shows converged
  warns with a :class:`ResolutionWarning` that says what it costs.
"""

from __future__ import annotations

import contextlib
import math
import os
import warnings
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError

# converged range of docs/validation.md (EN 50318 case, sigma within 1 % of the default run)
CONVERGED_ELEMENT_LENGTH_M = 1.0  # 1 m: sigma -0.12 % / +0.23 %; 1.375 m (1.5 m asked): +2.4 % at 300 km/h
CONVERGED_TIME_STEP_S = 0.001     # 1 ms is the default; 2 ms moves sigma by 1.5-1.6 %
BANDED_DOUBLES_PER_DOF = 40       # M, K (upper and lower rows), LDL^T factor rows, state and solver vectors
MEMORY_LIMIT_ENV = "CPVT_MEMORY_LIMIT_GB"
GIB = 2.0 ** 30
_TRACK_MARGIN_M, _TRACK_WINDOW_SHIFT_M = 20.0, 20.0  # cpvt.TRACK_MARGIN_M, VehicleTrackSystem window_shift_m


class ResolutionWarning(UserWarning):
    """An element length or time step beyond the converged range of the convergence study."""


# ----------------------------------------------------------------------------- mesh counts
def _span_breaks(cat_cfg: dict) -> tuple[np.ndarray, float, int]:
    """Break-point intervals of the mesh (m), the line length (m) and the dropper count,
    without ``span_layout``'s (n_span, n_dropper) array for uniform spans."""
    n_span = int(cat_cfg["spans"]["number"])
    local = [float(v) for v in cat_cfg["droppers"]["positions_m"]]
    if cat_cfg.get("irregular_spans"):  # its lists already hold one value per span / dropper
        from .catenary import span_layout

        starts, drops = span_layout(cat_cfg)
        breaks = np.sort(np.concatenate([starts, drops.ravel()]))
        return np.diff(breaks), float(starts[-1] - starts[0]), int(drops.size)
    span = float(cat_cfg["spans"]["length_m"])
    per_span = np.diff(np.array([0.0] + local + [span]))
    return per_span, span * n_span, n_span * len(local)  # intervals of one span (repeated n_span times)


def _n_elements(iv: np.ndarray, el: float) -> np.ndarray:
    return np.maximum(1.0, np.ceil(iv / el - 1e-9))  # the rule of assembly.grid


def _elements_between(breaks: np.ndarray, n_el: np.ndarray, a: float, b: float) -> float:
    """Elements of the grid on ``breaks`` (``n_el`` per interval) between the break points
    ``a`` and ``b`` (merged points within 1e-6 m, as ``merge_breaks``)."""
    cum = np.concatenate([[0.0], np.cumsum(n_el)])
    i, j = np.searchsorted(breaks, [a - 1e-6, b - 1e-6])
    return float(cum[j] - cum[i])


def _stitched_counts(cat_cfg: dict, el: float) -> dict:
    """:func:`mesh_counts` of a config with a ``stitch_wire`` section (the layout of
    ``catenary.layout_from_config``): the clamps and the stitch droppers are break points
    too, the anchor spans carry messenger droppers at the stitch dropper offsets, and every
    stitch wire adds 2 DOFs per element between its clamps (2 per interior node, 1 at each
    clamp). Uniform spans are counted per span type (first, interior, last: no arrays of
    the line's size); irregular spans from the layout (their config lists are that long)."""
    st = cat_cfg["stitch_wire"]
    half, offs = 0.5 * float(st["length_m"]), np.array(st["dropper_offsets_m"], dtype=float)
    n_span = int(cat_cfg["spans"]["number"])
    n_stitch = max(n_span - 1, 0)
    from .assembly import merge_breaks

    if cat_cfg.get("irregular_spans"):
        from .catenary import layout_from_config

        lay = layout_from_config(cat_cfg)
        pts = [lay.supports_m, lay.droppers_m] + [np.array([s.start_m, s.end_m]) for s in lay.stitches]
        breaks = merge_breaks(np.concatenate(pts + [s.droppers_m for s in lay.stitches]))
        iv = np.diff(breaks)
        n_el = _n_elements(iv, el)
        stitch_el = sum(_elements_between(breaks, n_el, s.start_m, s.end_m) for s in lay.stitches)
        n_drop = len(lay.droppers_m) + sum(len(s.droppers_m) for s in lay.stitches)
        nodes, el_max = 1.0 + float(n_el.sum()), float((iv / n_el).max())
        length = float(lay.supports_m[-1] - lay.supports_m[0])
    else:
        L = float(cat_cfg["spans"]["length_m"])
        local = [float(v) for v in cat_cfg["droppers"]["positions_m"]]

        def span(left_anchor: bool, right_anchor: bool):  # local break points of one span type
            pts = [0.0, L] + local + (offs.tolist() if left_anchor else [half] + offs.tolist())
            pts += (L - offs).tolist() + ([] if right_anchor else [L - half])
            b = merge_breaks(np.array(pts))
            return b, _n_elements(np.diff(b), el)
        types = [((True, True), 1)] if n_span == 1 else \
            [((True, False), 1), ((False, False), n_span - 2), ((False, True), 1)]
        nodes, el_max = 1.0, 0.0
        for (la, ra), count in (t for t in types if t[1]):
            b, n_el = span(la, ra)
            nodes += count * float(n_el.sum())
            el_max = max(el_max, float((np.diff(b) / n_el).max()))
        stitch_el = 0.0
        if n_stitch:  # the stitch at support i: the right end of span i - 1 (first or interior), the
            # left end of span i (last or interior)
            left = {t: _elements_between(*span(*t), L - half, L) for t in ((True, False), (False, False))}
            right = {t: _elements_between(*span(*t), 0.0, half) for t in ((False, True), (False, False))}
            stitch_el = left[True, False] + right[False, True] + \
                (n_stitch - 1) * (left[False, False] + right[False, False])
        n_drop = n_span * len(local) + 2 * len(offs) * n_span  # anchor spans' + stitch droppers
        length = L * n_span
    return {"nodes": nodes, "supports": n_span + 1, "droppers": n_drop, "length_m": length,
            "element_max_m": el_max, "n_dof": 4.0 * nodes + 2.0 * stitch_el, "stitches": n_stitch}


def mesh_counts(cat_cfg: dict, element_length_m: float) -> dict:
    """Nodes, supports, droppers (every bar: stitch droppers included), line length (m),
    the longest element (m) and the catenary's DOFs (``n_dof``) of the catenary mesh
    ``build_mesh`` would make (same rule: each interval between supports, droppers and
    stitch clamps in equal elements no longer than ``element_length_m``)."""
    el = float(element_length_m)
    if cat_cfg.get("stitch_wire"):
        return _stitched_counts(cat_cfg, el)
    iv, length, n_drop = _span_breaks(cat_cfg)
    n_el = _n_elements(iv, el)
    repeat = 1 if cat_cfg.get("irregular_spans") else int(cat_cfg["spans"]["number"])
    nodes = 1 + repeat * float(n_el.sum())
    return {"nodes": nodes, "supports": int(cat_cfg["spans"]["number"]) + 1,
            "droppers": n_drop, "length_m": length, "element_max_m": float((iv / n_el).max()),
            "n_dof": 4.0 * nodes, "stitches": 0}


# ----------------------------------------------------------------------------- memory
@dataclass
class SizeEstimate:
    """Estimated memory of a run, bytes per part (see the module docstring)."""

    n_dof: float
    steps: float
    parts: dict = field(default_factory=dict)

    @property
    def total(self) -> float:
        return float(sum(self.parts.values()))


def _structure_parts(nodes: float, n_bar: float, n_body: int, label: str, n_dof: float | None = None) -> dict:
    n = 4.0 * nodes if n_dof is None else float(n_dof)  # stitch wires add DOFs beyond 4 per node
    return {f"{label} banded": 8.0 * BANDED_DOUBLES_PER_DOF * (n + n_body),
            f"{label} inverse columns": 8.0 * (2.0 * nodes + n_bar) * n}


def _history_bytes(steps: float, contacts: int, body: int, recorded: float) -> float:
    return 8.0 * steps * (4 + 2 * contacts + body + recorded)


def estimate_run(cat_cfg: dict, pan_cfg: dict, sim_cfg: dict, speed_kmh=None, *, pantographs: int = 1,
                 spacing_m: float = 0.0, start_m=None, vehicle_cfg: dict | None = None,
                 track_cfg: dict | None = None, full_track: bool = False) -> SizeEstimate:
    """Memory estimate of a run from validated configs. Without ``speed_kmh`` only the
    structure (no histories); with ``vehicle_cfg`` and ``track_cfg`` the vehicle–track
    subsystem too (a moving track window, or the whole line with ``full_track``)."""
    m = mesh_counts(cat_cfg, sim_cfg["element_length_m"])
    n_p = max(int(pantographs), 1)
    body = len(pan_cfg["stages"]) * n_p
    parts = _structure_parts(m["nodes"], m["droppers"], body, "catenary", m["n_dof"])
    dt = float(sim_cfg["time_step_s"])
    steps = 0.0
    if isinstance(speed_kmh, (int, float)) and not isinstance(speed_kmh, bool) and math.isfinite(speed_kmh) \
            and speed_kmh > 0:
        x0 = float(sim_cfg["start_offset_m"]) + (n_p - 1) * float(spacing_m or 0.0) if start_m is None \
            else float(start_m)
        steps = max(m["length_m"] - x0, 0.0) / (speed_kmh / 3.6 * dt)
        parts["catenary histories"] = _history_bytes(steps, n_p, body, m["supports"])
    if vehicle_cfg is not None and track_cfg is not None:
        wheels = vehicle_cfg["bogie_centre_distance_m"] + vehicle_cfg["wheelbase_m"]
        extent = (m["length_m"] if full_track else _TRACK_WINDOW_SHIFT_M) + wheels + 2 * _TRACK_MARGIN_M
        sup = track_cfg["support"]
        sleepers = extent / sup["spacing_m"] + 2
        parts.update(_structure_parts(sleepers * sup["elements_per_bay"], 0.0, 10, "track"))
        if steps:
            parts["track histories"] = _history_bytes(steps, 4, 10, 0)  # the track records no supports
    n_dof = m["n_dof"] + body
    return SizeEstimate(n_dof=n_dof, steps=steps, parts=parts)


def memory_limit() -> tuple[float | None, str]:
    """(bytes, where the figure comes from): ``CPVT_MEMORY_LIMIT_GB`` (GiB) if set, else the
    memory available now; ``(None, ...)`` where neither can be read (no check)."""
    text = os.environ.get(MEMORY_LIMIT_ENV)
    if text:
        try:
            gb = float(text)
        except ValueError:
            gb = float("nan")
        if not (math.isfinite(gb) and gb > 0):
            raise InputError(f"{MEMORY_LIMIT_ENV} must be a positive number of GiB, got {text!r}")
        return gb * GIB, f"the limit {MEMORY_LIMIT_ENV}={text}"
    share = 1
    with contextlib.suppress(ValueError):
        share = max(1, int(os.environ.get("CPVT_MEMORY_SHARE", "1")))  # local --jobs workers (cpvt_env.parallel)
    per = f" for each of {share} workers" if share > 1 else ""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0 / share, f"available on this machine{per}"
    except (OSError, ValueError, IndexError):
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")) / share, f"free on this machine{per}"
    except (ValueError, OSError, AttributeError):
        return None, "unknown"


def check_run_size(cat_cfg: dict, pan_cfg: dict, sim_cfg: dict, speed_kmh=None, **kw) -> SizeEstimate:
    """:func:`estimate_run`, refused with a one-line :class:`InputError` above
    :func:`memory_limit`; returns the estimate."""
    est = estimate_run(cat_cfg, pan_cfg, sim_cfg, speed_kmh, **kw)
    limit, where = memory_limit()
    if limit is None or est.total <= limit:
        return est
    biggest = max(est.parts, key=est.parts.get)
    shown = ", ".join(f"{k} {v / GIB:.3g}" for k, v in est.parts.items() if v >= 0.001 * est.total)
    src = cat_cfg.get("_source", "catenary config")
    if biggest.endswith("histories"):
        fix = (f"fewer steps: a larger time step (--dt, time_step_s), a higher speed (--speed, speed_kmh) or a "
               f"shorter line (spans.number, {src})")
    else:
        fix = (f"fewer nodes: a larger element length (--element-length, element_length_m) or fewer "
               f"spans.number / droppers.positions_m ({src})")
    steps = f", {est.steps:.3g} steps" if est.steps else ""
    raise InputError(
        f"run too large: about {est.total / GIB:.3g} GiB needed ({est.n_dof:.4g} DOFs{steps}; GiB: {shown}) but "
        f"{limit / GIB:.3g} GiB {where}; use {fix}")


# ----------------------------------------------------------------------------- resolution
def check_resolution(cat_cfg: dict, sim_cfg: dict) -> None:
    """Warn (:class:`ResolutionWarning`) about an element length or a time step beyond the
    converged range. The message names the config key and the CLI flag, and does not
    depend on where the value came from, so a command that resolves its configs more
    than once shows it once."""
    el = mesh_counts(cat_cfg, sim_cfg["element_length_m"])["element_max_m"]
    if el > CONVERGED_ELEMENT_LENGTH_M * (1 + 1e-9):
        warnings.warn(
            f"element length {sim_cfg['element_length_m']:g} m (element_length_m, --element-length) gives elements up to {el:.3g} m, beyond the "
            f"converged range (<= {CONVERGED_ELEMENT_LENGTH_M:g} m, docs/validation.md): results are not "
            f"converged (EN 50318 case, 300 km/h: sigma +2.4 % at 1.375 m, +7.1 % at 1.83 m, "
            f"+113 % and 19.5 % contact loss at 6.5 m)", ResolutionWarning, stacklevel=3)
    dt = float(sim_cfg["time_step_s"])
    if dt > CONVERGED_TIME_STEP_S * (1 + 1e-9):
        warnings.warn(
            f"time step {dt:g} s (time_step_s, --dt) is beyond the converged range (<= {CONVERGED_TIME_STEP_S:g} s, "
            f"docs/validation.md): results are not converged (EN 50318 case, 300 km/h: sigma 33.7 N at 1 ms, "
            f"33.2 N at 2 ms, 42.7 N at 5 ms, 57.0 N at 10 ms)", ResolutionWarning, stacklevel=3)


def check_history_size(systems, steps: int) -> float:
    """Refuse (one-line :class:`InputError`) histories of ``steps`` steps for the subsystems
    ``systems`` (built :class:`~cpvt_env.system.CoupledSystem` objects) above
    :func:`memory_limit`; returns their size in bytes. For callers that know the step
    count only once the systems exist (``Stepper``: the env's runs, ``Simulation``)."""
    total = sum(_history_bytes(float(steps), s.n_contacts, s.body.n_dof, len(s.data.rec_dofs))
                for s in systems)
    limit, where = memory_limit()
    if limit is not None and total > limit:
        raise InputError(
            f"run too large: its histories need about {total / GIB:.3g} GiB ({float(steps):.3g} steps) but "
            f"{limit / GIB:.3g} GiB {where}; use fewer steps: a larger time step (--dt, time_step_s), a higher "
            f"speed (--speed, speed_kmh) or a shorter line (spans.number)")
    return total
