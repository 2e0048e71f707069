"""Pantographs running along a whole line: tension sections streamed through the one
compiled driver.

Tension sections are mechanically independent structures: each is anchored at
both ends, and neighbours meet only through the pantograph head, which touches
both contact wires in an overlap. So a run simulates only the sections a
pantograph is on. They are stacked into one block-diagonal structure (one
contact line per section, each pantograph with one optional contact on each;
see :mod:`cpvt_env.kernel`): a section joins when the leading pantograph comes
within ``JOIN_MARGIN_M`` of its first anchor, and leaves when the trailing one
is that far past its last. A section that has not been touched is exactly at
its static equilibrium (zero displacement in the linearised model), and one
that no pantograph can reach again cannot act on the run, so this streaming is
exact, not an approximation: a section's blocks of the state are copied, never
recomputed, when the stack changes. Builds (assembly, shape finding,
factorisation, inverse windows) are cached per section and done when first
needed; ``wall_s`` includes them.

The active sections sit in the stack's slots in line order (slot ``j`` = the
``j``-th active section; the contacts, and so the small contact/dropper system of
each step, keep the same order whether or not other sections are simulated), so
history column ``slot * n_pantographs + i`` is pantograph ``i``'s contact force
on whichever section held that slot then (``stack_log``);
:meth:`LineSimulation.force` sums them and :meth:`LineSimulation.wire_forces`
sorts them by section.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .analysis import contact_metrics
from .catenary import build_catenary_layout
from .errors import InputError, SimulationError
from .kernel import (BW, C_DONE, C_HOFF, C_NSTEPS, F_SPEED, F_T, F_X0, I_STATUS,
                     Actuators, Histories, KernelData, KernelState, advance_runs, check_run, new_run_list)
from .pantograph import build_pantograph
from .system import CoupledSystem, PantographTrain, static_active_set

JOIN_MARGIN_M = 1.0  # m: a section joins this far before a pantograph can reach it, leaves this far after
WINDOW_STEP_SPANS = 4  # windowed mode: the simulated spans move on by this many spans at a time
WINDOW_CHECK_M = 20.0  # m: windowed mode: how often (distance run) the windows are checked
WINDOW_MIN_M = 150.0  # m: the smallest window margin accepted (two long spans and the check distance)
OVERLAP_WINDOW_M = 30.0  # m either side of the crossing point: the overlap's force extremes (issue spec)
RUN_IN_SPANS = 2  # spans at each end of the line left out of the analysis (at least two, issue spec)
MIN_ANALYSIS_SPANS = 2  # spans every pantograph must cover between run-in and run-out


class SectionSystem(CoupledSystem):
    """One tension section with the pantograph train: its catenary (from a
    :class:`~cpvt_env.layout.CatenaryLayout`) and one contact per pantograph."""

    def __init__(self, layout, body, offsets, sim_cfg: dict):
        self.layout = layout
        cat = build_catenary_layout(layout, sim_cfg["element_length_m"])
        k = sim_cfg["contact_stiffness_N_per_m"]
        p1 = body.n_dof // len(offsets)
        contacts = ([i * p1 for i in range(len(offsets))], list(offsets), [1.0] * len(offsets), [k] * len(offsets))
        super().__init__(cat, body, contacts, sim_cfg)
        self.cat = cat


@dataclass
class Piece:
    """What of a section a stack holds: its kernel data, from section DOF ``a`` (``n`` DOFs)
    and contact-line node ``n0``, and the section's bars it has (``bars``). ``K_cut``:
    what the piece's stiffness takes away from the section's rows and columns ``a .. a + n``
    (sparse ``n x n``: the severed elements' shares at absorbing ends), else ``None``."""

    data: KernelData
    a: int
    n0: int
    bars: np.ndarray
    k: int
    i0: int
    i1: int
    K_cut: object = None

    @property
    def n(self) -> int:
        return int(self.data.Dinv.shape[0])

    def static_stiffness(self, K_section) -> sp.csr_matrix:
        """The piece's stiffness (``n x n``, N/m) from its section's ``K_section``."""
        K = sp.csr_matrix(K_section)[self.a:self.a + self.n, self.a:self.a + self.n]
        return K if self.K_cut is None else (K - self.K_cut).tocsr()


WINDOW_ENDS = ("absorbing", "clamped")


def _check_window_ends(ends) -> None:
    if ends not in WINDOW_ENDS:
        raise InputError(f"window_ends must be one of {', '.join(WINDOW_ENDS)}, got {ends!r}")


def _cut_elements(st, a: int, b: int, nA: int, nB: int) -> list:
    """The wire elements a cut to nodes ``nA .. nB`` (DOFs ``a .. b-1``) severs: for each,
    ``(wire, element DOF map (4,), element length m, inside positions in the map (2,))``."""
    cuts = []
    if a > 0:
        cuts.append((nA, nA - 1))
    if b < st.n_dof:
        cuts.append((nB, nB + 1))
    out = []
    for wire in st.wires:
        first, last = wire.first, wire.first + len(wire.dofs) - 1
        for ni, no in cuts:
            if not (first <= min(ni, no) and max(ni, no) <= last):
                continue
            e = min(ni, no) - first
            E = wire.element_dofs()[e]
            inside = (2, 3) if no < ni else (0, 1)
            if not all(a <= E[q] < b for q in inside) or any(a <= E[q] < b for q in {0, 1, 2, 3} - set(inside)):
                raise SimulationError(f"wire {wire.name}: its element at node {min(ni, no)} does not cross the cut")
            h = float(st.x[first + e + 1] - st.x[first + e])
            out.append((wire, E, h, inside))
    return out


def _absorbing_ends(sysk, a: int, b: int, nA: int, nB: int, sub: np.ndarray, band: dict):
    """Make the cut to DOFs ``a .. b-1`` end in dashpots instead of clamps, in place: each
    severed wire element's share is taken out of its inside node (mass, stiffness, effective
    matrix ``sub`` in lower band storage, ``band``'s ``MU``/``KU`` in the kernel's upper
    storage), and the inside node's ``w`` gets a dashpot to ground of the wire's wave
    impedance ``sqrt(T m)`` (N·s/m), which absorbs a transverse wave of a taut string
    arriving at the end (bending makes the match approximate at short wavelengths). Returns
    ``(dashpot DOFs, coefficients, the stiffness taken out)`` (DOFs local to the cut; the
    last sparse ``n x n``)."""
    from .fem import beam_mass, beam_stiffness

    st, ga, dt = sysk.structure, sysk.ga, sysk.dt
    alpha, beta = st.rayleigh
    rows, cols, vals = [], [], []
    dp_dof, dp_c = [], []
    for wire, E, h, inside in _cut_elements(st, a, b, nA, nB):
        Ke = beam_stiffness(h, wire.bending_stiffness, wire.tension)
        Me = beam_mass(h, wire.mass_per_length)
        Ae = ga.effective(Me, alpha * Me + beta * Ke, Ke, dt)
        for qi in inside:
            for qj in inside:
                i, j = int(E[qi]) - a, int(E[qj]) - a
                rows.append(i); cols.append(j); vals.append(Ke[qi, qj])
                if i > j:
                    continue
                sub[j - i, i] -= Ae[qi, qj]
                band["MU"][j - i, BW + i] -= Me[qi, qj]
                band["KU"][j - i, BW + i] -= Ke[qi, qj]
        w = int(E[inside[0]]) - a
        c = math.sqrt(wire.tension * wire.mass_per_length)
        sub[0, w] += (1.0 - ga.alpha_f) * ga.gamma * dt * c
        dp_dof.append(w)
        dp_c.append(c)
    K_cut = sp.csr_matrix((vals, (rows, cols)), shape=(b - a, b - a))
    return np.array(dp_dof, np.int64), np.array(dp_c, float), K_cut


def window_piece(sysk: "SectionSystem", k: int, i0: int, i1: int, ends: str = "absorbing") -> Piece:
    """Section ``k`` cut to supports ``i0 .. i1``: the DOFs of the nodes between them, every
    DOF outside held at zero (its static position). ``ends``: ``"absorbing"`` (the severed
    wire elements removed and a dashpot of each wire's wave impedance at its end, so that
    waves leave the window; :func:`_absorbing_ends`) or ``"clamped"`` (the end nodes still
    tied to the outside DOFs held at zero, which reflects the waves). Band storage and the
    factor are the cut matrix's; inverse-column windows are the section's where the column
    lies four window half widths (at most ``LOCAL_PATCH_MARGIN`` DOFs, at least two half
    widths) inside the cuts (its entries have decayed below 1e-14 of its peak well before
    the cut), recomputed on the cut structure elsewhere."""
    import scipy.linalg as sla

    from .system import LOCAL_PATCH_MARGIN, _ldl, _upper_diagonals, band_block

    _check_window_ends(ends)
    st, D = sysk.structure, sysk.data
    n_s, n_node = st.n_dof, st.n_node
    sup = st.support_nodes
    nA, nB = int(sup[i0]), int(sup[i1])
    a = int(st.line_dofs[nA, 0])
    b = int(st.line_dofs[nB + 1, 0]) if nB + 1 < n_node else n_s
    n = b - a
    sub = band_block(sysk.Ab, a, b)
    band = {}
    for name in ("MU", "KU"):  # the cut's rows, stored as the kernel stores them (padded, tails zero)
        band[name] = _upper_diagonals(getattr(D, name)[:, BW + a:BW + b])
    dp_dof, dp_c, K_cut = np.zeros(0, np.int64), np.zeros(0), None
    if ends == "absorbing":
        dp_dof, dp_c, K_cut = _absorbing_ends(sysk, a, b, nA, nB, sub, band)
    L = _ldl(sla.cholesky_banded(sub, lower=True))
    seg = []
    for s0, s1, bd in D.seg:
        lo, hi = max(s0, a), min(s1, b)
        if hi > lo:
            seg.append([lo - a, hi - a, bd])
    nodes = np.arange(nA, nB + 1)
    bars = np.nonzero((D.d_lo >= a) & (D.d_lo < b) & (D.d_up >= a) & (D.d_up < b))[0]
    half = sysk.window_half_width
    Lw = D.Zc.shape[2]
    M = max(min(LOCAL_PATCH_MARGIN, 4 * half), 2 * half + 1)  # columns this far inside the cuts are the section's
    fixed = np.asarray(st.fixed_dofs)
    fixed = fixed[(fixed >= a) & (fixed < b)] - a
    # inverse-column windows: copied inside, recomputed near the cuts
    Zc_start = D.Zc_start[nodes] - a
    Zc = D.Zc[nodes].copy()
    Zd_start = D.Zd_start[bars] - a
    Zd = D.Zd[bars].copy()
    redo = []  # (kind, index, rhs entries (local dof, value), window centre)
    for j, node in enumerate(nodes):
        w, th = int(st.line_dofs[node, 0]) - a, int(st.line_dofs[node, 1]) - a
        if not (M <= w < n - M and M <= th < n - M):
            redo.append(("c", j, 0, [(w, 1.0)], w))
            redo.append(("c", j, 1, [(th, 1.0)], w))
    for j, bi in enumerate(bars):
        lo, up = int(D.d_lo[bi]) - a, int(D.d_up[bi]) - a
        if not (M <= min(lo, up) and max(lo, up) < n - M):
            redo.append(("d", j, 0, [(up, 1.0), (lo, -1.0)], lo))
    if redo:
        Lw_ = min(Lw, n)
        cols = _patch_columns(sub, fixed, redo, M)
        for (kind, j, col, _, centre), z in zip(redo, cols):
            stt = min(max(centre - half, 0), n - Lw_)
            win = np.zeros(Lw)
            win[:Lw_] = z[stt:stt + Lw_]
            if kind == "c":
                Zc_start[j] = stt
                Zc[j, col] = win
            else:
                Zd_start[j] = stt
                Zd[j] = win
    data = KernelData(
        coef=D.coef, **band, **L, seg=np.array(seg, np.int64), Mp=D.Mp, Cp=D.Cp, Kp=D.Kp, Apinv=D.Apinv,
        xn=D.xn[nodes].copy(), ln_dof=D.ln_dof[nodes] - a, ln_ptr=np.array([0, len(nodes)], np.int64),
        zs=D.zs[nodes].copy(), Zc_start=Zc_start, Zc=Zc, Zd_start=Zd_start, Zd=Zd,
        d_lo=D.d_lo[bars] - a, d_up=D.d_up[bars] - a, d_delta0=D.d_delta0[bars], d_dk=D.d_dk[bars],
        c_dof=D.c_dof, c_line=D.c_line, c_opt=D.c_opt, c_off=D.c_off, c_sign=D.c_sign, c_k=D.c_k,
        rec_dofs=np.zeros(0, np.int64), dp_dof=dp_dof, dp_c=dp_c)
    data = KernelData(*(np.ascontiguousarray(x) for x in data))
    return Piece(data, a, nA, bars, k, i0, i1, K_cut)


def _patch_columns(sub: np.ndarray, fixed: np.ndarray, cols: list, margin: int) -> list:
    """Columns (full length of ``sub``'s matrix) of the inverse of the banded matrix ``sub``
    (lower storage) for the right-hand sides ``cols[i][3]`` (local DOF, value), each solved on
    a patch ``margin`` DOFs either side of its entries; pinned ``fixed`` DOFs zeroed."""
    import scipy.linalg as sla

    from .system import band_block, patch_bounds, solve_columns

    n = sub.shape[1]
    fixed = np.asarray(sorted(int(f) for f in fixed), dtype=np.int64)
    order = sorted(range(len(cols)), key=lambda i: cols[i][4])
    groups, cur = [], []
    for i in order:  # columns close together share a patch
        if cur and cols[i][4] - cols[cur[0]][4] > margin:
            groups.append(cur)
            cur = []
        cur.append(i)
    if cur:
        groups.append(cur)
    res = [None] * len(cols)
    for g in groups:
        rhs = [cols[i][3] for i in g]
        a, b = patch_bounds(rhs, margin, n)
        Z = solve_columns(sla.cholesky_banded(band_block(sub, a, b), lower=True), a, rhs, fixed)
        for c, i in enumerate(g):
            z = np.zeros(n)
            z[a:b] = Z[:, c]
            z[fixed] = 0.0
            res[i] = z
    return res


@dataclass
class LineResult:
    """Outcome of a line run: per pantograph, metrics over the whole line and per section
    and overlap (see :meth:`LineSimulation.result`)."""

    pantographs: list
    sections: list
    overlaps: list
    simulated_s: float
    wall_s: float
    build_s: float
    info: dict = field(default_factory=dict)
    histories: dict = field(default_factory=dict, repr=False)

    def to_dict(self) -> dict:
        return {"pantographs": self.pantographs, "sections": self.sections, "overlaps": self.overlaps,
                "simulated_s": self.simulated_s, "wall_s": self.wall_s, "build_s": self.build_s, "info": self.info}

    def save(self, out_dir, stem: str = "line_run") -> list:
        """Write ``stem.json`` (metrics), ``stem.npz`` (histories) and ``stem.csv`` (per step:
        t, x of the leading pantograph, raw and filtered force of each pantograph), atomically."""
        import json
        from pathlib import Path

        from .io import write_csv_array, write_npz, write_text

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = [out / f"{stem}.json", out / f"{stem}.npz", out / f"{stem}.csv"]
        write_text(paths[0], json.dumps(self.to_dict(), indent=2))
        write_npz(paths[1], compressed=True, **self.histories)
        h = self.histories
        n_p = h["contact_force_N"].shape[1]
        cols = np.column_stack([h["t_s"], h["x_m"], h["contact_force_N"], h["contact_force_filtered_N"]])
        header = ",".join(["t_s", "x_m"] + [f"force_N_{i}" for i in range(n_p)]
                          + [f"force_filtered_N_{i}" for i in range(n_p)])
        write_csv_array(paths[2], cols, delimiter=",", fmt="%.9g", header=header, comments="")
        return paths


class LineSimulation:
    """Passive run of ``pantographs`` identical pantographs (``spacing_m`` apart, the leading
    one first) at ``speed_kmh`` along ``line`` (a :class:`~cpvt_env.line.Line`), from the
    start of the line (the trailing pantograph at the first anchor) to its end.

    ``pantograph_cfg`` and ``sim_cfg`` are validated configs. ``start_m``: the leading
    pantograph's start (m; default: the trailing one 0.5 m past the first anchor).
    ``streaming=False`` simulates every section for the whole run (the reference the
    streamed run must equal; memory and time grow with the line). ``window=(ahead_m,
    behind_m)`` is the *windowed mode*: of each active section only the spans from
    ``behind_m`` behind the trailing pantograph to ``ahead_m`` ahead of the leading one are
    simulated (the rest held at its static position), moved on in steps of
    ``WINDOW_STEP_SPANS`` spans; its error against whole sections is measured in
    docs/validation.md. ``None``: whole sections (exact). ``window_ends``: the window's cut
    ends, ``"absorbing"`` (dashpots of each wire's wave impedance: :func:`window_piece`) or
    ``"clamped"`` (held at the static position, reflecting); only with ``window``. ``actuators``:
    :class:`~cpvt_env.simulation.ActuatorSpec` list on the train's body DOFs (pantograph
    ``i``'s stage ``j`` is DOF ``i * n_stages + j``; ``subsystem`` must be 0 or -1).

    Closed loop: ``advance(n)`` integrates ``n`` more physics steps (the stack of
    sections follows), ``measurements(i)`` reads pantograph ``i``'s sensors,
    ``set_command(N)`` sets an actuator's command; ``run()`` goes to the end."""

    def __init__(self, line, pantograph_cfg: dict, sim_cfg: dict, speed_kmh: float, pantographs: int = 1,
                 spacing_m: float = 0.0, start_m: float | None = None, streaming: bool = True,
                 window: tuple[float, float] | None = None, actuators=(), window_ends: str = "absorbing"):
        t_start = time.perf_counter()
        if not (isinstance(speed_kmh, (int, float)) and math.isfinite(speed_kmh) and speed_kmh > 0):
            raise InputError(f"speed_kmh must be a positive number, got {speed_kmh!r}")
        if isinstance(pantographs, bool) or not isinstance(pantographs, (int, np.integer)) or pantographs < 1:
            raise InputError(f"pantographs must be a whole number >= 1, got {pantographs!r}")
        if pantographs > 1 and not (isinstance(spacing_m, (int, float)) and math.isfinite(spacing_m)
                                    and spacing_m > 0):
            raise InputError(f"spacing_m must be a positive number of metres with several pantographs, got {spacing_m!r}")
        self.line, self.sim_cfg, self.pantograph_cfg = line, sim_cfg, pantograph_cfg
        from .simulation import check_speed

        weakest = min(line.sections, key=lambda sec: sec.contact_tension_N)  # the slowest waves on the line
        cw = dict(weakest.params["contact_wire"], tension_N=float(weakest.contact_tension_N))
        check_speed({"contact_wire": cw, "_source": f"{weakest.source} (lowest contact-wire tension on the line)"},
                    float(speed_kmh))
        self.speed_kmh = float(speed_kmh)
        self.speed_ms = self.speed_kmh / 3.6
        self.dt = sim_cfg["time_step_s"]
        self.n_p = int(pantographs)
        self.spacing_m = float(spacing_m) if self.n_p > 1 else 0.0
        self.train_m = (self.n_p - 1) * self.spacing_m
        self.streaming = bool(streaming)
        if window is not None:
            ok = (isinstance(window, (tuple, list)) and len(window) == 2
                  and all(isinstance(v, (int, float)) and math.isfinite(v) for v in window))
            if not ok or window[0] < WINDOW_MIN_M or window[1] < WINDOW_MIN_M:
                raise InputError(f"window must be (ahead_m, behind_m), each >= {WINDOW_MIN_M:g} m, got {window!r}")
            if not self.streaming:
                raise InputError("window needs streaming (the windowed mode moves the simulated spans)")
        self.window = None if window is None else (float(window[0]), float(window[1]))
        _check_window_ends(window_ends)
        if window is None and window_ends != "absorbing":
            raise InputError("window_ends needs window (whole tension sections end at their anchors)")
        self.window_ends = window_ends
        self._pieces: dict = {}
        panto = build_pantograph(pantograph_cfg)
        self.p1 = panto.n_dof
        self.body = panto if self.n_p == 1 else PantographTrain(panto, self.n_p)
        self.offsets = [-i * self.spacing_m for i in range(self.n_p)]
        self.bounds = np.array([[s.start_m, s.end_m] for s in line.sections])
        first, last = float(self.bounds[0, 0]), float(self.bounds[-1, 1])
        self.x0 = first + self.train_m + 0.5  # default: the trailing pantograph just past the first anchor
        if start_m is not None:
            if isinstance(start_m, bool) or not (isinstance(start_m, (int, float, np.integer, np.floating))
                                                 and first + self.train_m <= start_m < last - 1.0):
                raise InputError(f"start_m must be in [{first + self.train_m:g}, {last - 1.0:g}) m "
                                 f"(the whole train on the line), got {start_m!r}")
            self.x0 = float(start_m)
        self.x_end = last - 0.5
        if self.x_end - self.x0 < 1.0:
            raise InputError(f"the line ({last - first:.0f} m) is too short for the train ({self.train_m:g} m) "
                             f"to start at {self.x0:g} m: it ends at {last:g} m")
        self.total_steps = int((self.x_end - self.x0) / (self.speed_ms * self.dt))
        self._systems: dict[int, SectionSystem] = {}
        self._profiles: dict[int, tuple] = {}  # released sections: contact-wire nodes and static profile
        self._builds = 0  # section systems built (a released one built again counts twice)
        self.build_s = 0.0
        self.n_slots = self._max_active()
        self._check_memory()
        m = self.total_steps + 1
        n_c = self.n_slots * self.n_p
        p = self.body.n_dof
        self.hist = Histories(t=np.zeros(m), x=np.zeros(m), lam=np.zeros((m, n_c)), y=np.zeros((m, p)),
                              w=np.zeros((m, n_c)), rec=np.zeros((m, 0)), slack=np.zeros(m, np.int64),
                              iters=np.zeros(m, np.int64))
        from .simulation import _no_links

        self.links = _no_links()
        self.actuators = self._actuators(actuators, m)
        self.active: list[int] = self._active_at(self.x0)
        self.windows = self._windows_at(self.x0, self.active)
        self.D, self.offs = self._stack(self.active, self.windows)
        # (first step, active sections, their support ranges, stack DOFs) each time the stack changes
        self.stack_log = [(0, list(self.active), dict(self.windows), int(self.D.Dinv.shape[0]))]
        self.S = self._initial_state()
        self.steps_done = 0
        self._static_up = self.S.up.copy()
        self._event_list = list(self._events())
        self._run = None  # the typed list for the compiled driver, rebuilt when the stack changes
        self.stack_version = 0  # counts the stack changes (a Batch refreshes its run tuple on a change)
        self._ctl = np.zeros((1, 3), np.int64)
        self.wall_s = time.perf_counter() - t_start

    def _check_memory(self) -> None:
        """Refuse (one line) a run whose histories would not fit: checked before anything is built."""
        from .sanity import GIB, _history_bytes, memory_limit

        # the histories, and the per-overlap wire forces of the analysis (two sections at a time)
        need = _history_bytes(float(self.total_steps + 1), self.n_slots * self.n_p + 2, self.body.n_dof, 0)
        limit, where = memory_limit()
        if limit is not None and need > limit:
            raise InputError(f"line run too large: its histories need about {need / GIB:.3g} GiB "
                             f"({self.total_steps:.3g} steps) but {limit / GIB:.3g} GiB {where}; use a higher "
                             f"speed (--speed), a larger time step (time_step_s) or a shorter line (--length-km)")

    # ------------------------------------------------------------------ sections
    def system(self, k: int) -> SectionSystem:
        """Section ``k``'s system (built once, cached)."""
        if k not in self._systems:
            t0 = time.perf_counter()
            self._systems[k] = SectionSystem(self.line.sections[k], self.body, self.offsets, self.sim_cfg)
            self._builds += 1
            self.build_s += time.perf_counter() - t0
        return self._systems[k]

    def piece(self, k: int, i0: int | None = None, i1: int | None = None) -> "Piece":
        """Section ``k`` from support ``i0`` to support ``i1`` (whole section by default) as a
        structure of its own, the rest of the section held at its static position (cached)."""
        sysk = self.system(k)
        n_sup = len(sysk.structure.support_nodes)
        i0 = 0 if i0 is None else i0
        i1 = n_sup - 1 if i1 is None else i1
        key = (k, i0, i1)
        if key not in self._pieces:
            t0 = time.perf_counter()
            self._pieces[key] = (Piece(sysk.data, 0, 0, np.arange(len(sysk.data.d_lo)), k, i0, i1)
                                 if (i0, i1) == (0, n_sup - 1) else window_piece(sysk, k, i0, i1, self.window_ends))
            self.build_s += time.perf_counter() - t0
            if len(self._pieces) > 64:  # windows behind the train are not needed again
                for old in [q for q in self._pieces if q[0] < k][:16]:
                    del self._pieces[old]
        return self._pieces[key]

    def _windows_at(self, x: float, active: list[int]) -> dict:
        """Support range (i0, i1) simulated of each active section with the leading pantograph at ``x``."""
        out = {}
        for k in active:
            n_sup = len(self.system(k).structure.support_nodes)
            if self.window is None:
                out[k] = (0, n_sup - 1)
                continue
            sup = self.line.sections[k].supports_m
            lo, hi = x - self.train_m - self.window[1], x + self.window[0]
            i0 = max(int(np.searchsorted(sup, lo, side="right")) - 1, 0)
            i1 = min(int(np.searchsorted(sup, hi, side="left")), n_sup - 1)
            step = WINDOW_STEP_SPANS
            i0 = (i0 // step) * step
            i1 = min(-(-i1 // step) * step, n_sup - 1)
            if n_sup - 1 - i1 < step:  # no short remnant at the end
                i1 = n_sup - 1
            if i0 < step:
                i0 = 0
            out[k] = (i0, i1)
        return out

    def _active_at(self, x: float) -> list[int]:
        """Sections a pantograph may touch with the leading one at ``x``."""
        if not self.streaming:
            return list(range(len(self.bounds)))
        lo, hi = x - self.train_m - JOIN_MARGIN_M, x + JOIN_MARGIN_M
        return [k for k, (a, b) in enumerate(self.bounds) if a <= hi and b >= lo]

    def _events(self) -> np.ndarray:
        """Leading-pantograph positions where the set of active sections changes."""
        if not self.streaming:
            return np.zeros(0)
        ev = np.concatenate([self.bounds[:, 0] - JOIN_MARGIN_M, self.bounds[:, 1] + self.train_m + JOIN_MARGIN_M])
        if self.window is not None:
            ev = np.concatenate([ev, np.arange(self.x0 + WINDOW_CHECK_M, self.x_end, WINDOW_CHECK_M)])
        return np.unique(ev[(ev > self.x0) & (ev < self.x_end)])

    def _max_active(self) -> int:
        xs = [self.x0] + [e + 1e-6 for e in self._events()]
        return max(len(self._active_at(x)) for x in xs)

    # ------------------------------------------------------------------ stacking
    def _stack(self, active: list[int], windows: dict):
        """KernelData of the active sections (in line order; each its ``windows[k]`` support
        range) stacked block-diagonally, one slot each (empty slots get a dummy line far
        away), and each section's DOF offset in the stack."""
        if list(active) != sorted(active) or len(active) > self.n_slots:
            raise SimulationError(f"sections {active} cannot be stacked in {self.n_slots} slots")
        slots: list[int | None] = list(active) + [None] * (self.n_slots - len(active))
        datas = {k: self.piece(k, *windows[k]).data for k in active}
        bwk = max(d.Lrow.shape[0] - 1 for d in datas.values())
        Lw = max(d.Zc.shape[2] for d in datas.values())
        Lwd = max(d.Zd.shape[1] for d in datas.values())
        offs, n = {}, 0
        for k in active:
            offs[k] = n
            n += datas[k].Dinv.shape[0]
        parts = {f: [] for f in KernelData._fields}

        def band(a):  # pad band storage to bwk + 1 diagonals
            out = np.zeros((bwk + 1, a.shape[1]))
            out[:a.shape[0]] = a
            return out

        def replace(starts, wins, L, off, nk):
            """Windows of length L (zero-padded) inside the section's block [off, off + nk)."""
            new_st = np.minimum(starts, nk - L)
            out = np.zeros((len(starts),) + wins.shape[1:-1] + (L,))
            shift = starts - new_st
            for i in range(len(starts)):
                out[i, ..., shift[i]:shift[i] + wins.shape[-1]] = wins[i]
            return new_st + off, out

        ln_ptr = [0]
        for slot in range(self.n_slots):
            k = slots[slot]
            if k is None:  # dummy line: two nodes far before the line, never reached
                parts["xn"].append(np.array([-1e12, -1e12 + 1.0]))
                parts["ln_dof"].append(np.zeros((2, 2), np.int64))
                parts["zs"].append(np.zeros((2, 2)))
                parts["Zc_start"].append(np.zeros(2, np.int64))
                parts["Zc"].append(np.zeros((2, 2, Lw)))
            else:
                d, off, nk = datas[k], offs[k], datas[k].Dinv.shape[0]
                parts["xn"].append(d.xn)
                parts["ln_dof"].append(d.ln_dof + off)
                parts["zs"].append(d.zs)
                st, win = replace(d.Zc_start, d.Zc, Lw, off, nk)
                parts["Zc_start"].append(st)
                parts["Zc"].append(win)
            ln_ptr.append(ln_ptr[-1] + len(parts["xn"][-1]))
        for k in active:
            d, off, nk = datas[k], offs[k], datas[k].Dinv.shape[0]
            for f in ("MU", "KU"):  # without their padding; the stack's is added once
                parts[f].append(band(getattr(d, f)[:, BW:]))
            for f in ("Lrow", "Lcol"):
                parts[f].append(band(getattr(d, f)))
            parts["Dinv"].append(d.Dinv)
            seg = d.seg.copy()
            seg[:, :2] += off
            parts["seg"].append(seg)
            st, win = replace(d.Zd_start, d.Zd, Lwd, off, nk)
            parts["Zd_start"].append(st)
            parts["Zd"].append(win)
            parts["d_lo"].append(d.d_lo + off)
            parts["d_up"].append(d.d_up + off)
            parts["d_delta0"].append(d.d_delta0)
            parts["d_dk"].append(d.d_dk)
            parts["dp_dof"].append(d.dp_dof + off)
            parts["dp_c"].append(d.dp_c)
        first = datas[active[0]]
        n_c = self.n_slots * self.n_p
        c_dof = np.tile(first.c_dof, self.n_slots)
        D = KernelData(
            coef=first.coef, seg=np.concatenate(parts["seg"]),
            **{f: np.concatenate([np.zeros((bwk + 1, BW))] + parts[f], axis=1) for f in ("MU", "KU")},
            **{f: np.concatenate(parts[f], axis=1) for f in ("Lrow", "Lcol")},
            Dinv=np.concatenate(parts["Dinv"]), Mp=first.Mp, Cp=first.Cp, Kp=first.Kp, Apinv=first.Apinv,
            xn=np.concatenate(parts["xn"]), ln_dof=np.concatenate(parts["ln_dof"]),
            ln_ptr=np.array(ln_ptr, np.int64), zs=np.concatenate(parts["zs"]),
            Zc_start=np.concatenate(parts["Zc_start"]), Zc=np.concatenate(parts["Zc"]),
            Zd_start=np.concatenate(parts["Zd_start"]), Zd=np.concatenate(parts["Zd"]),
            d_lo=np.concatenate(parts["d_lo"]), d_up=np.concatenate(parts["d_up"]),
            d_delta0=np.concatenate(parts["d_delta0"]), d_dk=np.concatenate(parts["d_dk"]),
            c_dof=c_dof, c_line=np.repeat(np.arange(self.n_slots, dtype=np.int64), self.n_p),
            c_opt=np.ones(n_c, np.int64), c_off=np.tile(first.c_off, self.n_slots),
            c_sign=np.tile(first.c_sign, self.n_slots), c_k=np.tile(first.c_k, self.n_slots),
            rec_dofs=np.zeros(0, np.int64), dp_dof=np.concatenate(parts["dp_dof"]),
            dp_c=np.concatenate(parts["dp_c"]))
        D = KernelData(*(np.ascontiguousarray(a) for a in D))
        return D, offs

    def _blank_state(self, D) -> KernelState:
        n, p = D.Dinv.shape[0], self.body.n_dof
        n_c, n_drop = D.c_dof.shape[0], D.d_lo.shape[0]
        c_elem = D.ln_ptr[D.c_line].copy()
        return KernelState(
            u=np.zeros(n), v=np.zeros(n), a=np.zeros(n), up=np.zeros(p), vp=np.zeros(p), ap=np.zeros(p),
            fs=np.zeros(8), ist=np.zeros(8, np.int64), c_elem=c_elem, c_pelem=c_elem.copy(),
            c_lam=np.zeros(n_c), c_N=np.zeros((n_c, 4)), c_prev=np.zeros(n_drop), slack=np.zeros(n_drop, np.int8),
            fconst=self.body.constant_force(self.speed_ms), fext=np.zeros(p), fcoup=np.zeros(p), fact=np.zeros(p),
            fact_prev=np.zeros(p), r=np.zeros(n), x1=np.zeros(n + 2 * BW), x2=np.zeros(n + 2 * BW),
            anew=np.zeros(n + BW), apnew=np.zeros(p))

    def _initial_state(self) -> KernelState:
        """Static equilibrium at the start: the sections a pantograph is on solved together
        with the train (unilateral contacts); every other section is at rest (zero)."""
        S = self._blank_state(self.D)
        x0 = self.x0
        n_tot = self.D.Dinv.shape[0]
        p = self.body.n_dof
        touched = [k for k in self.active
                   if any(self.bounds[k, 0] <= x0 + o <= self.bounds[k, 1] for o in self.offsets)]
        # the static problem over the touched sections only (the same matrix whether or not the
        # others are simulated, so that the start does not depend on them)
        loc, n_loc, pcs = {}, 0, {}
        for k in touched:
            loc[k] = n_loc
            pcs[k] = self.piece(k, *self.windows[k])
            n_loc += pcs[k].n
        rows, cols, vals, fixed, geo = [], [], [], [], []
        for k in touched:
            st, off, pc = self.system(k).structure, loc[k], pcs[k]
            Kc = sp.coo_matrix(pc.static_stiffness(st.K))  # the rest held at rest
            rows.append(Kc.row + off); cols.append(Kc.col + off); vals.append(Kc.data)
            fd = np.asarray(st.fixed_dofs)
            fixed.append(fd[(fd >= pc.a) & (fd < pc.a + pc.n)] - pc.a + off)
            for i, o in enumerate(self.offsets):
                xc = x0 + o
                if st.x[0] <= xc <= st.x[-1]:
                    dofs, N = st.shape_at(xc)
                    zs = float(st.static_height(xc)[0])
                    geo.append((k, i, np.concatenate([dofs - pc.a + off, [n_loc + i * self.p1]]),
                                np.concatenate([-N, [1.0]]), zs))
        Kb = sp.coo_matrix(self.body.K)
        rows.append(Kb.row + n_loc); cols.append(Kb.col + n_loc); vals.append(Kb.data)
        N = n_loc + p
        K0 = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(N, N))
        fixed = np.concatenate(fixed)
        # the bars of the touched sections: local DOFs, static elongation, (compression - tension) stiffness,
        # and where each sits in the stack's bar list
        bar_pos, pos = {}, 0
        for k in self.active:
            bar_pos[k] = pos
            pos += len(self.piece(k, *self.windows[k]).bars)
        b_lo = np.concatenate([pcs[k].data.d_lo + loc[k] for k in touched])
        b_up = np.concatenate([pcs[k].data.d_up + loc[k] for k in touched])
        b_d0 = np.concatenate([pcs[k].data.d_delta0 for k in touched])
        b_dk = -np.concatenate([pcs[k].data.d_dk for k in touched])
        b_at = np.concatenate([bar_pos[k] + np.arange(len(pcs[k].bars)) for k in touched])
        f0 = np.concatenate([np.zeros(n_loc), S.fconst])
        kc = self.sim_cfg["contact_stiffness_N_per_m"]
        u, pen, on, eps, slack = static_active_set(
            K0, f0, fixed, [(gi, gv, zs) for (_, _, gi, gv, zs) in geo], np.full(len(geo), kc),
            np.ones(len(geo)), (b_lo, b_up, b_d0, b_dk), x0)
        for k in touched:
            nk = pcs[k].n
            S.u[self.offs[k]:self.offs[k] + nk] = u[loc[k]:loc[k] + nk]
        S.up[:] = u[n_loc:]
        S.slack[b_at] = slack.astype(np.int8)
        S.c_prev[b_at] = np.where(slack, b_dk * eps, 0.0)
        for g, (k, i, gi, gv, zs) in enumerate(geo):
            slot = self.active.index(k)
            c = slot * self.n_p + i
            S.c_lam[c] = kc * pen[g] if on[g] else 0.0
            st = self.system(k).structure
            e = st.element_of(x0 + self.offsets[i]) - pcs[k].n0
            S.c_elem[c] = S.c_pelem[c] = self.D.ln_ptr[slot] + e
            S.c_N[c] = st.shape_at(x0 + self.offsets[i])[1]
        S.fs[F_X0] = x0
        S.fs[F_SPEED] = self.speed_ms
        S.x2[BW:BW + n_tot] = S.u
        return S

    def _restack(self, active: list[int], windows: dict) -> None:
        """Move the run onto a new stack, copying what the old and the new stack share of
        each section (DOFs, bars, contacts, by their index in the section)."""
        D_old, S_old, offs_old = self.D, self.S, self.offs
        D, offs = self._stack(active, windows)
        S = self._blank_state(D)
        for arr in ("up", "vp", "ap", "fs", "ist", "fext", "fcoup", "fact", "fact_prev"):
            getattr(S, arr)[:] = getattr(S_old, arr)

        def bar_offsets(act, wins):
            out, pos = {}, 0
            for k in act:
                out[k] = pos
                pos += len(self.piece(k, *wins[k]).bars)
            return out
        bars_old, bars_new = bar_offsets(self.active, self.windows), bar_offsets(active, windows)
        for k in active:
            if k not in offs_old:
                continue
            po, pn = self.piece(k, *self.windows[k]), self.piece(k, *windows[k])
            g0, g1 = max(po.a, pn.a), min(po.a + po.n, pn.a + pn.n)  # section DOFs in both
            if g1 > g0:
                so_, sn_ = offs_old[k] + g0 - po.a, offs[k] + g0 - pn.a
                m = g1 - g0
                for arr in ("u", "v", "a"):
                    getattr(S, arr)[sn_:sn_ + m] = getattr(S_old, arr)[so_:so_ + m]
                for arr in ("x1", "x2"):
                    getattr(S, arr)[BW + sn_:BW + sn_ + m] = getattr(S_old, arr)[BW + so_:BW + so_ + m]
            _, io, inn = np.intersect1d(po.bars, pn.bars, assume_unique=True, return_indices=True)
            S.slack[bars_new[k] + inn] = S_old.slack[bars_old[k] + io]
            S.c_prev[bars_new[k] + inn] = S_old.c_prev[bars_old[k] + io]
            so, sn = self.active.index(k), active.index(k)  # its slot before and after
            n_nodes = D.ln_ptr[sn + 1] - D.ln_ptr[sn]
            for i in range(self.n_p):
                co, cn = so * self.n_p + i, sn * self.n_p + i
                for name, arr_o, arr_n in (("c_elem", S_old.c_elem, S.c_elem), ("c_pelem", S_old.c_pelem, S.c_pelem)):
                    node = arr_o[co] - D_old.ln_ptr[so] + po.n0 - pn.n0  # section node -> new window's
                    if S_old.c_lam[co] != 0.0 and not 0 <= node <= n_nodes - 2:
                        raise SimulationError(f"pantograph {i} in contact outside the simulated window of section {k}")
                    arr_n[cn] = D.ln_ptr[sn] + min(max(node, 0), n_nodes - 2)
                S.c_lam[cn] = S_old.c_lam[co]
                S.c_N[cn] = S_old.c_N[co]
        self.D, self.S, self.offs, self.active, self.windows = D, S, offs, list(active), dict(windows)
        self.stack_log.append((self.steps_done, list(active), dict(windows), int(D.Dinv.shape[0])))
        if self.streaming:  # sections behind the train are not needed again: keep only their profile
            for k in [k for k in self._systems if k < min(active)]:
                self._release(k)

    # ------------------------------------------------------------------ running
    def _actuators(self, specs, m: int) -> Actuators:
        from .simulation import ActuatorSpec, build_actuators

        specs = list(specs)
        for q, sp_ in enumerate(specs):
            if not isinstance(sp_, ActuatorSpec):
                raise InputError(f"actuators[{q}] must be an ActuatorSpec, got {type(sp_).__name__}")
            if sp_.subsystem not in (0, -1):
                raise InputError(f"actuators[{q}].subsystem must be 0 or -1 (a line run has one), got {sp_.subsystem}")
            if not 0 <= int(sp_.dof) < self.body.n_dof:
                raise InputError(f"actuators[{q}].dof must be in 0..{self.body.n_dof - 1}, got {sp_.dof}")
            if int(sp_.delay_steps) < 0 or not (math.isfinite(sp_.lag_s) and sp_.lag_s >= 0):
                raise InputError(f"actuators[{q}]: delay_steps and lag_s must be non-negative")
        return build_actuators(specs, m, self.dt)

    @property
    def t(self) -> float:
        return float(self.S.fs[F_T])

    @property
    def done(self) -> bool:
        """Whether the run reached the end of the line."""
        return self.steps_done >= self.total_steps

    def set_command(self, cmd_N: float, actuator: int = 0) -> None:
        """Command (N) of actuator ``actuator`` for the next steps."""
        if isinstance(cmd_N, bool) or not (isinstance(cmd_N, (int, float, np.floating, np.integer))
                                           and math.isfinite(cmd_N)):
            raise InputError(f"actuator command must be a finite number of newtons, got {cmd_N!r}")
        self.actuators.cmd[self._actuator_index(actuator)] = float(cmd_N)

    def _actuator_index(self, actuator) -> int:
        n_a = self.actuators.dof.shape[0]
        if isinstance(actuator, bool) or not isinstance(actuator, (int, np.integer)) or not 0 <= actuator < n_a:
            raise InputError(f"actuator must be in 0..{n_a - 1}, got {actuator!r}" if n_a else
                             "this run has no actuators (LineSimulation(..., actuators=[ActuatorSpec(...)]))")
        return int(actuator)

    def switch_off_actuators(self) -> None:
        """Zero every actuator's command, force and delay line (the run goes on passive)."""
        self.actuators.cmd[:] = 0.0
        self.actuators.f[:] = 0.0
        self.actuators.buf[:] = 0.0

    def actuator_force(self, actuator: int = 0) -> float:
        """Actuator force now (after delay and lag), N."""
        return float(self.actuators.f[self._actuator_index(actuator)])

    def measurements(self, pantograph: int = 0):
        """Sensor readings of ``pantograph`` (0 = leading) now: total contact force on its head
        (every wire), head and frame displacement from the start and velocity, position."""
        from .simulation import Measurements

        if not -self.n_p <= pantograph < self.n_p:
            raise InputError(f"pantograph must be in 0..{self.n_p - 1}, got {pantograph!r}")
        i = pantograph % self.n_p
        head, frame = i * self.p1, i * self.p1 + self.p1 - 1
        up, vp, up0 = self.S.up, self.S.vp, self._static_up
        force = float(sum(self.S.c_lam[s * self.n_p + i] for s in range(self.n_slots)))
        return Measurements(force, float(up[head] - up0[head]), float(vp[head]), float(up[frame] - up0[frame]),
                            float(vp[frame]), float(self.x0 + self.speed_ms * self.t + self.offsets[i]))

    def displacement_means(self, pantograph: int = 0, start: int = 0) -> tuple[float, float]:
        """Mean head and frame displacement (m) of ``pantograph`` from the start, over the
        history rows ``start .. steps_done - 1`` (:func:`~cpvt_env.simulation.displacement_means`)."""
        from .simulation import displacement_means

        if not -self.n_p <= pantograph < self.n_p:
            raise InputError(f"pantograph must be in 0..{self.n_p - 1}, got {pantograph!r}")
        i = pantograph % self.n_p
        return displacement_means(self.hist.y, self._static_up, i * self.p1, i * self.p1 + self.p1 - 1, start,
                                  self.steps_done)

    def advance(self, n_steps: int) -> int:
        """Integrate ``n_steps`` more physics steps (fewer at the end of the line); returns the
        steps done. The stack of sections changes between steps when due."""
        if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 0:
            raise InputError(f"n_steps must be a whole number >= 0, got {n_steps!r}")
        if self.failed:
            self._raise_failure()
        goal = min(self.total_steps, self.steps_done + int(n_steps))
        start = self.steps_done
        ctl = self._ctl
        while self.steps_done < goal:
            chunk = self._chunk_limit(goal - self.steps_done)
            if self._run is None:
                tup = self.run_tuple()
                check_run(*tup, rows=self.total_steps + 1)
                self._run = new_run_list(tup)
            ctl[0, C_NSTEPS], ctl[0, C_HOFF] = chunk, self.steps_done
            t0 = time.perf_counter()
            advance_runs(self._run, ctl)
            self.wall_s += time.perf_counter() - t0
            self._after(int(ctl[0, C_DONE]))
        return self.steps_done - start

    # ------------------------------------------------------------------ the Batch protocol
    # (cpvt_env.simulation.Batch advances line runs side by side, each with this arithmetic)
    @property
    def batch_kind(self) -> tuple:
        """What the runs of one :class:`~cpvt_env.simulation.Batch` must share: one subsystem."""
        return ("LineSimulation", 1)

    @property
    def failed(self) -> bool:
        """Whether a step failed (the run cannot go on)."""
        return int(self.S.ist[I_STATUS]) != 0

    def run_tuple(self) -> tuple:
        """``(Ds, Ss, Hs, A, L)`` of the current stack, as :func:`~cpvt_env.kernel.advance_run`
        takes them (a new tuple after every stack change: see ``stack_version``)."""
        return ((self.D,), (self.S,), (self.hist,), self.actuators, self.links)

    def _chunk_limit(self, n: int) -> int:
        """Change the stack when due here (builds timed into ``wall_s``); returns the steps the
        compiled driver may take before the next change, at most ``n``."""
        t0 = time.perf_counter()
        x_now = self.x0 + self.speed_ms * self.S.fs[F_T]
        ev = self._event_list
        while ev and ev[0] <= x_now:
            ev.pop(0)
            new = self._active_at(x_now)
            wins = self._windows_at(x_now, new)
            if new != self.active or wins != self.windows:
                self._restack(new, wins)
                self._run = None
                self.stack_version += 1
        self.wall_s += time.perf_counter() - t0
        if not ev:
            return n
        return min(n, max(1, math.ceil((ev[0] - x_now) / (self.speed_ms * self.dt))))

    def _after_chunk(self, done: int) -> None:
        """Nothing to do between chunks beyond :meth:`_chunk_limit`'s stack changes."""

    def _after(self, done: int) -> None:
        """Book ``done`` steps and raise the SimulationError of a failed step."""
        self.steps_done += done
        if self.failed:
            self._raise_failure()

    def check_analysable(self) -> None:
        """Refuse (one line) a run whose pantographs would not all cover a run-in, ``MIN_ANALYSIS_SPANS``
        analysed spans and a run-out: checked before integrating, not after (:meth:`run` does)."""
        smax = float(self.line.spans_m.max())
        need = 2 * self.train_m + (2 * RUN_IN_SPANS + MIN_ANALYSIS_SPANS) * smax + 1.0
        if self.x_end - self.x0 + self.train_m < need:  # what every pantograph covers, run-in and -out included
            raise InputError(f"the line from the start ({self.x_end - self.x0 + self.train_m:.0f} m) is too short "
                             f"for the train ({self.train_m:g} m), a run-in and run-out of {RUN_IN_SPANS} spans "
                             f"and {MIN_ANALYSIS_SPANS} spans analysed: need about {need:.0f} m")
        self.analysis_range()

    def run(self, progress: bool = False) -> "LineResult":
        """Integrate to the end of the line and analyse (refused up front when the line is too
        short for the analysis: :meth:`check_analysable`)."""
        if self.steps_done == 0:
            self.check_analysable()
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=self.total_steps, unit="step", desc="line", leave=False, delay=2.0)
        chunk = max(1, self.total_steps // 200)
        try:
            while not self.done:
                d = self.advance(chunk)
                if bar is not None:
                    bar.update(d)
        finally:
            if bar is not None:
                bar.close()
        return self.result()

    def _raise_failure(self) -> None:
        from .simulation import run_failure

        raise run_failure(int(self.S.ist[I_STATUS]), self.t, self.steps_done, self.x0 + self.speed_ms * self.t)

    # ------------------------------------------------------------------ analysis
    def force(self, i: int) -> np.ndarray:
        """Total contact force (N) on pantograph ``i``'s head (all wires), per step done."""
        m = self.steps_done
        cols = [s * self.n_p + i for s in range(self.n_slots)]
        return self.hist.lam[:m, cols].sum(axis=1)

    def section_force(self, i: int, k: int) -> np.ndarray:
        """Force (N) of section ``k``'s contact wire on pantograph ``i``, per step done (zero
        while the section is not simulated)."""
        m = self.steps_done
        out = np.zeros(m)
        log = self.stack_log + [(m, None, None, 0)]
        for (s0, active, _, _), (s1, _, _, _) in zip(log[:-1], log[1:]):
            if k in active:
                out[s0:s1] = self.hist.lam[s0:s1, active.index(k) * self.n_p + i]
        return out

    def wire_forces(self, i: int) -> np.ndarray:
        """Force (N) of each section's contact wire on pantograph ``i``: (steps, n_sections)
        (dense: steps x sections doubles; the analysis uses :meth:`section_force`)."""
        return np.column_stack([self.section_force(i, k) for k in range(len(self.line.sections))])

    def _release(self, k: int) -> None:
        """Drop section ``k``'s system and windows, keeping its contact-wire profile for the analysis."""
        st = self._systems.pop(k).structure
        self._profiles[k] = (st.x.copy(), st.z_contact.copy())
        for key in [q for q in self._pieces if q[0] == k]:
            del self._pieces[key]

    def static_height(self, k: int, x: float) -> float:
        """Static contact-wire height (m, above working height) of section ``k`` at ``x``."""
        if k in self._systems:
            return float(self._systems[k].structure.static_height(x)[0])
        if k not in self._profiles:
            return float(self.system(k).structure.static_height(x)[0])
        from .fem import hermite

        xn, z = self._profiles[k]
        e = min(max(int(np.searchsorted(xn, x, side="right") - 1), 0), len(xn) - 2)
        h = xn[e + 1] - xn[e]
        return float(hermite((x - xn[e]) / h, h) @ np.array([z[e, 0], z[e, 1], z[e + 1, 0], z[e + 1, 1]]))

    def analysis_range(self) -> tuple[float, float]:
        """Stretch of line (m) every pantograph's metrics cover: past the leading one's start
        and before the trailing one's end by at least ``RUN_IN_SPANS`` spans, at masts."""
        masts = self.line.masts_m
        a = self.x0 + RUN_IN_SPANS * float(self.line.spans_m.max())
        b = self.x_end - self.train_m - RUN_IN_SPANS * float(self.line.spans_m.max())
        xa, xb = masts[masts >= a], masts[masts <= b]
        if not len(xa) or not len(xb) or xb[-1] <= xa[0]:
            raise InputError(f"no stretch of line between the run-in ({a:.0f} m) and the run-out ({b:.0f} m)")
        return float(xa[0]), float(xb[-1])

    def result(self) -> LineResult:
        m = self.steps_done
        h = self.hist
        filt_cfg = self.sim_cfg["filter"]
        xa, xb = self.analysis_range()
        t = h.t[:m]
        mid = [float(o[2]) for o in self.line.overlaps]
        # each position belongs to one section: from the crossing point before to the one after
        cuts = [float(self.bounds[0, 0])] + mid + [float(self.bounds[-1, 1])]
        pantos, secs, ovs, filts = [], [], [], []
        for i in range(self.n_p):
            x = h.x[:m] + self.offsets[i]
            F = self.force(i)
            ana, filt = contact_metrics(t, x, F, h.y[:m, i * self.p1], np.zeros(0), np.zeros((m, 0)),
                                        (xa, xb), filt_cfg)
            filts.append(filt)
            met = {k: v for k, v in ana["metrics"].items() if k != "uplift_max_mm"}
            met["raw_std_N"] = ana["indicators"]["raw_std_N"]
            pantos.append({"position": "leading" if i == 0 else "trailing", "offset_m": -self.offsets[i],
                           "metrics": met, "analysis_m": [xa, xb]})
            per = []
            for k in range(len(self.line.sections)):
                a, b = max(cuts[k], xa), min(cuts[k + 1], xb)
                if b - a < 10.0:
                    per.append(None)
                    continue
                sel = (x >= a) & (x <= b)
                f = filt[sel]
                per.append({"start_m": a, "end_m": b, "mean_N": float(f.mean()), "std_N": float(f.std()),
                            "max_N": float(f.max()), "min_N": float(f.min()),
                            "loss_pct": float(100.0 * np.count_nonzero(F[sel] <= 0.0) / max(1, sel.sum()))})
            secs.append(per)
            per_ov = []
            dx = self.speed_ms * self.dt
            for j, (s_m, e_m, mid_m) in enumerate(self.line.overlaps):
                sel = (x >= mid_m - OVERLAP_WINDOW_M) & (x <= mid_m + OVERLAP_WINDOW_M)
                if not np.any(sel) or x[0] > s_m or x[-1] < e_m:
                    per_ov.append(None)
                    continue
                f = filt[sel]
                rows = np.nonzero((x >= s_m) & (x <= e_m))[0]
                xo = x[rows]
                f_out, f_in = self.section_force(i, j)[rows], self.section_force(i, j + 1)[rows]
                both = (f_out > 0.0) & (f_in > 0.0)
                # the hand-over: where the in-running wire starts to carry more than the other for good
                behind = np.nonzero(f_in <= f_out)[0]
                k_h = (behind[-1] + 1) if len(behind) else 0
                handed = k_h < len(rows)
                r_h = rows[k_h] if handed else None
                touched_in, touched_out = np.nonzero(f_in > 0.0)[0], np.nonzero(f_out > 0.0)[0]
                per_ov.append({
                    "start_m": float(s_m), "end_m": float(e_m), "mid_m": float(mid_m),
                    "max_N": float(f.max()), "min_N": float(f.min()),
                    "loss_steps": int(np.count_nonzero(F[sel] <= 0.0)),
                    "handover_m": float(x[r_h]) if handed else None,
                    # static height of the in-running wire there (m above working height), and the head's
                    "handover_wire_height_m": self.static_height(j + 1, float(x[r_h])) if handed else None,
                    "handover_head_height_m": float(h.y[r_h, i * self.p1]) if handed else None,
                    "in_running_first_touch_m": float(xo[touched_in[0]]) if len(touched_in) else None,
                    "out_of_running_last_touch_m": float(xo[touched_out[-1]]) if len(touched_out) else None,
                    "both_wires_length_m": float(np.count_nonzero(both) * dx),
                })
            ovs.append(per_ov)
        sections = [{"index": k, "start_m": float(a), "end_m": float(b),
                     "pantographs": [secs[i][k] for i in range(self.n_p)]} for k, (a, b) in enumerate(self.bounds)]
        overlaps = [{"index": j, "start_m": float(o[0]), "end_m": float(o[1]), "mid_m": float(o[2]),
                     "pantographs": [ovs[i][j] for i in range(self.n_p)]} for j, o in enumerate(self.line.overlaps)]
        info = {"speed_kmh": self.speed_kmh, "pantographs": self.n_p, "spacing_m": self.spacing_m,
                "section_builds": self._builds, "slots": self.n_slots, "steps": m,
                "run_in_spans": RUN_IN_SPANS, "analysis_m": [xa, xb],
                "n_dof_max": max(n for _, _, _, n in self.stack_log),
                "window_m": None if self.window is None else list(self.window),
                "stack_changes": len(self.stack_log) - 1}
        hist = {"t_s": t, "x_m": h.x[:m], "contact_force_N": np.column_stack([self.force(i) for i in range(self.n_p)]),
                "contact_force_filtered_N": np.column_stack(filts),
                "head_disp_m": h.y[:m, [i * self.p1 for i in range(self.n_p)]].copy(),
                "offsets_m": np.array(self.offsets), "overlaps_m": np.array(self.line.overlaps).reshape(-1, 3)}
        return LineResult(pantos, sections, overlaps, float(t[-1]) if m else 0.0, self.wall_s, self.build_s, info, hist)


def simulate_line(line="realistic", pantograph="en50318", speed_kmh: float = 300.0, *, seed: int = 0,
                  length_m: float | None = None, simulation="default", pantographs: int = 1,
                  spacing_m: float = 0.0, window: tuple[float, float] | None = None,
                  window_ends: str = "absorbing", progress: bool = False) -> tuple["LineResult", object]:
    """Generate line ``line`` (config NAME or PATH) with ``seed`` and ``length_m`` and run
    the pantographs along it: ``(LineResult, Line)``. ``wall_s`` includes every build.
    ``window``, ``window_ends``: the windowed mode (:class:`LineSimulation`)."""
    from .line import generate_line, load_line
    from .simulation import resolve_configs

    t0 = time.perf_counter()
    _, pan, sim = resolve_configs("en50318", pantograph, simulation)
    ln = generate_line(load_line(line), seed, length_m)
    ls = LineSimulation(ln, pan, sim, speed_kmh, pantographs=pantographs, spacing_m=spacing_m, window=window,
                        window_ends=window_ends)
    ls.check_analysable()
    res = ls.run(progress=progress)
    res.wall_s = time.perf_counter() - t0
    res.info["line"] = ln.summary()
    return res, ln


def plot_line_run(res: "LineResult", path):
    """PNG: filtered contact force of each pantograph along the line, overlaps shaded."""
    from matplotlib.figure import Figure

    from .io import savefig

    h = res.histories
    fig = Figure(figsize=(10, 3.6))
    ax = fig.subplots()
    for s_m, e_m, mid in h["overlaps_m"]:
        ax.axvspan(s_m, e_m, color="0.9", lw=0)
        ax.axvline(mid, color="0.6", lw=0.6)
    for i, off in enumerate(h["offsets_m"]):
        label = "leading" if i == 0 else f"trailing ({-off:g} m)"
        ax.plot(h["x_m"] + off, h["contact_force_filtered_N"][:, i], lw=0.7, label=label)
    a, b = res.info["analysis_m"]
    ax.set_xlim(a, b)
    ax.set_xlabel("position along the line (m); grey: overlaps, line: crossing point")
    ax.set_ylabel("contact force, 20 Hz (N)")
    ax.set_title(f"{res.info.get('line', {}).get('name', 'line')} at {res.info['speed_kmh']:g} km/h")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    savefig(fig, path, dpi=110)
    return path
