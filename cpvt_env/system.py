"""The assembled, factorised catenary–pantograph system shared by simulations.

A :class:`System` holds everything that depends only on the configuration
(catenary, pantograph, time step, mesh, spectral radius, contact stiffness):
matrices in banded form, the Cholesky factor of the generalized-alpha effective
matrix, the windowed columns of its inverse used for the contact and
slack-dropper corrections, and the static state. It is built once and shared;
each :class:`~cpvt_env.simulation.Simulation` owns only a small
:class:`~cpvt_env.kernel.KernelState` (speed, start position, state vectors),
so many simulations can run on one system (vectorised environments).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit

from .catenary import Catenary, _pin, build_catenary
from .errors import InputError, SimulationError
from .fem import banded_inverse_band, bandwidth, to_banded, zero_band_dofs
from .integrator import GenAlpha
from .kernel import BW, F_SPEED, F_X0, KernelData, KernelState
from .pantograph import Pantograph, build_pantograph

WINDOW_TOL = 1e-14  # inverse-column entries below this fraction of the column peak are dropped
INVERSE_BAND_PER_BW = 48  # first half width of the inverse's band per half bandwidth of the factor (doubled
                          # until it holds every window; the bundled catenaries' windows need 2 x 67 (band 5)
                          # and 2 x 131 (band 7) DOFs: assumption, a starting guess that costs one pass)
LOCAL_PATCH_MARGIN = 800  # DOFs either side of a batch of columns in a patch (>= 4 half widths, checked)


class CoupledSystem:
    """Shared constant part of a simulation: a two-beam structure (catenary or
    track) and a lumped body (pantograph or vehicle) joined by moving contacts.

    Parameters
    ----------
    structure: a :class:`~cpvt_env.structure.BeamStructure` (mesh, M, K, bars, surface profile).
    body: lumped body with ``M, C, K`` (p x p), ``n_dof`` and ``constant_force(speed_ms)``.
    contacts: ``(dof, offset_m, sign, stiffness_N_per_m)`` arrays, one entry per contact.
    sim_cfg: validated simulation config (time step, spectral radius).
    """

    def __init__(self, structure, body, contacts, sim_cfg: dict):
        t0 = time.perf_counter()
        self.sim_cfg = sim_cfg
        self.dt = sim_cfg["time_step_s"]
        self.ga = GenAlpha.from_rho(sim_cfg["spectral_radius"])
        self.structure, self.body = structure, body
        st, bd, ga, dt = structure, body, self.ga, self.dt
        c_dof, c_off, c_sign, c_k = (np.asarray(v) for v in contacts)
        self.contacts = (c_dof.astype(np.int64), c_off.astype(float), c_sign.astype(float), c_k.astype(float))

        bw = max(bandwidth(st.K), bandwidth(st.M))
        if bw > BW:
            raise ValueError(f"assembled half bandwidth {bw} exceeds the kernel's {BW}")
        bwk = 5 if bw <= 5 else 7  # the kernel's two band widths (5: the classic layout, 7: stitch wires)
        Mb, Kb = to_banded(st.M, bwk), to_banded(st.K, bwk)
        alpha, beta = st.rayleigh
        Ab = ga.effective(Mb, alpha * Mb + beta * Kb, Kb, dt)
        Ab[0, st.fixed_dofs] = 1.0  # pinned DOFs: decoupled identity rows
        Lb = sla.cholesky_banded(Ab, lower=True)
        self.Ab = Ab  # effective matrix (lower band storage), for windows of the structure (line_sim)
        self.bandwidth = bw
        Apinv = np.linalg.inv(ga.effective(bd.M, bd.C, bd.K, dt))
        Zc_start, Zc, Zd_start, Zd, half = self._inverse_windows(Lb)
        n_drop = len(st.bar_dofs)
        n_c = len(self.contacts[0])
        seg = band_segments(abs(sp.csr_matrix(st.M)) + abs(sp.csr_matrix(st.K)), bwk)  # no cancellation in the pattern
        self.data = KernelData(
            coef=np.array([dt, ga.alpha_m, ga.alpha_f, ga.gamma, ga.beta, alpha, beta]),
            MU=_upper_diagonals(Mb), KU=_upper_diagonals(Kb), **_ldl(Lb), seg=seg,
            Mp=np.array(bd.M, float), Cp=np.array(bd.C, float), Kp=np.array(bd.K, float), Apinv=Apinv,
            xn=st.x.copy(), ln_dof=st.line_dofs.copy(), ln_ptr=np.array([0, st.n_node], np.int64),
            zs=st.z_contact.copy(), Zc_start=Zc_start, Zc=Zc, Zd_start=Zd_start, Zd=Zd,
            d_lo=st.bar_dofs[:, 0].copy(), d_up=st.bar_dofs[:, 1].copy(),
            d_delta0=st.dropper_tension0 / st.dropper_k_tension if n_drop else np.zeros(0),
            d_dk=(st.dropper_k_tension - st.dropper_k_compression) if n_drop else np.zeros(0),
            c_dof=self.contacts[0], c_line=np.zeros(n_c, np.int64), c_opt=np.zeros(n_c, np.int64),
            c_off=self.contacts[1], c_sign=self.contacts[2], c_k=self.contacts[3],
            rec_dofs=st.rec_dofs.copy(), dp_dof=np.zeros(0, np.int64), dp_c=np.zeros(0),
        )
        # one memory layout for every field, so the data of all subsystems share one compiled type
        self.data = KernelData(*(np.ascontiguousarray(a) for a in self.data))
        self.window_half_width = half
        self._K_static_lu = None
        self.build_s = time.perf_counter() - t0

    # ------------------------------------------------------------------
    def _window_columns(self) -> list:
        """The inverse-effective-matrix columns the kernel needs, in its order: per
        contact-line node its w and θ columns, then per bar ``A^-1 (e_up - e_lo)``; each as
        ``(dof its extent is measured from, dof its window is centred on, [(dof, value)])``
        (both columns of a node share the window centred on its w DOF)."""
        ld, bd = self.structure.line_dofs, self.structure.bar_dofs
        centres = []
        for node in range(self.structure.n_node):
            w, th = int(ld[node, 0]), int(ld[node, 1])
            centres.append((w, w, [(w, 1.0)]))
            centres.append((th, w, [(th, 1.0)]))
        for j in range(len(bd)):
            lo, up = int(bd[j, 0]), int(bd[j, 1])
            centres.append((lo, lo, [(up, 1.0), (lo, -1.0)]))
        return centres

    def _inverse_windows(self, Lb: np.ndarray):
        """Columns of the inverse effective matrix for every contact-line DOF and every
        bar vector (:meth:`_window_columns`), truncated to a common window of half width
        ``half`` DOFs: where every column has fallen below ``WINDOW_TOL`` of its peak.

        The columns come from the band of the inverse, computed by selected inversion
        (:func:`~cpvt_env.fem.banded_inverse_band`, O(n W b)) on a band ``W`` doubled from
        ``INVERSE_BAND_PER_BW`` times the factor's half bandwidth until twice the extent fits
        in it: then every window fits too, those shifted at the structure's ends (which
        reach ``2 half`` plus a bar's span) included. They equal the triangular solves of
        :meth:`_inverse_windows_by_solves` to rounding (tested)."""
        st = self.structure
        n = st.n_dof
        centres = self._window_columns()
        fixed = np.array(sorted(set(int(d) for d in st.fixed_dofs)), dtype=np.int64)
        ext = np.array([c[0] for c in centres], np.int64)
        wc = np.array([c[1] for c in centres], np.int64)
        ent = np.zeros((len(centres), 2), np.int64)
        val = np.zeros((len(centres), 2))
        for i, (_, _, entries) in enumerate(centres):
            for e, (dof, v) in enumerate(entries):
                ent[i, e], val[i, e] = dof, v
            if len(entries) == 1:
                ent[i, 1] = ent[i, 0]
        reach = int(max(np.abs(ent - ext[:, None]).max(initial=0), np.abs(wc - ext).max(initial=0)))
        W = INVERSE_BAND_PER_BW * (Lb.shape[0] - 1)
        while True:
            W = min(W, n - 1)
            Zb = banded_inverse_band(Lb, W)
            zero_band_dofs(Zb, fixed)  # pinned DOFs: no load, zero response (as the solves have them)
            R = W - reach  # rows ext +- R of every column lie in the band
            half = _band_extent(Zb, ext, ent, val, R, WINDOW_TOL)
            # the extent well within R (as the patches had it); a window shifted at the structure's ends
            # reaches 2 half (+ a bar's span) from its column, so 2 half <= R holds those too
            if W >= n - 1 or 2 * half <= R:
                break
            W *= 2
        Lw = min(2 * half + 1, n)
        starts = np.clip(wc - half, 0, n - Lw)
        wins = _band_gather(Zb, starts, Lw, ent, val)
        n_node = st.n_node
        Zc_start = starts[0:2 * n_node:2].copy()
        Zc = wins[:2 * n_node].reshape(n_node, 2, Lw).copy()
        return Zc_start, Zc, starts[2 * n_node:].copy(), wins[2 * n_node:].copy(), half

    def _inverse_windows_by_solves(self, Lb: np.ndarray, Ab: np.ndarray | None = None):
        """:meth:`_inverse_windows` by triangular solves of the columns (the reference the
        selected inversion is tested against).

        With ``Ab`` (the effective matrix, lower band storage) the columns are solved on
        patches of the structure, ``LOCAL_PATCH_MARGIN`` DOFs either side of a batch of
        columns, instead of on the whole: the columns decay by 1e-14 within ``half`` DOFs,
        so a patch margin of several ``half`` changes nothing (the windows come out bit for
        bit the same as from whole-structure solves for the bundled catenaries; tested), and
        the cost is linear in the length instead of quadratic (long tension sections).
        Without ``Ab``, or when the columns reach too far for the patches, whole-structure
        solves."""
        st = self.structure
        n = st.n_dof
        n_node = st.n_node
        centres = self._window_columns()
        batch = 256
        fixed_arr = np.array(sorted(set(int(d) for d in st.fixed_dofs)), dtype=np.int64)
        if n <= 2 * LOCAL_PATCH_MARGIN + 1:  # a patch would be the whole structure anyway
            Ab = None

        def solved(b0):
            """Columns ``b0 .. b0 + batch`` of the inverse on rows ``a .. a + len(Z)``:
            ``(chunk, Z, a)``, pinned DOFs zeroed."""
            chunk = centres[b0:b0 + batch]
            rhs = [entries for _, _, entries in chunk]
            if Ab is None:
                return chunk, solve_columns(Lb, 0, rhs, fixed_arr), 0
            a, b = patch_bounds(rhs, LOCAL_PATCH_MARGIN, n)
            return chunk, solve_columns(sla.cholesky_banded(band_block(Ab, a, b), lower=True), a, rhs, fixed_arr), a

        half = 0
        if Ab is None:
            # two passes, so that memory stays linear in the line length: the common half width
            # first, then the windows (the same solves, repeated, instead of every full column kept)
            for b0 in range(0, len(centres), batch):
                chunk, Z, a = solved(b0)
                for c, (centre, _, _) in enumerate(chunk):
                    half = max(half, _extent(Z[:, c], a, centre))
            Lw = min(2 * half + 1, n)
            starts = np.zeros(len(centres), np.int64)
            wins = np.zeros((len(centres), Lw))
            for b0 in range(0, len(centres), batch):
                chunk, Z, a = solved(b0)
                for c, (_, centre, _) in enumerate(chunk):
                    st = min(max(centre - half, 0), n - Lw)
                    starts[b0 + c], wins[b0 + c] = st, Z[st - a:st - a + Lw, c]
        else:
            # one pass: each column kept on K DOFs either side of its window centre (linear memory)
            K = LOCAL_PATCH_MARGIN // 2
            Ls = 2 * K + 1
            s0 = np.zeros(len(centres), np.int64)
            kept = np.zeros((len(centres), Ls))
            for b0 in range(0, len(centres), batch):
                chunk, Z, a = solved(b0)
                for c, (centre, wc, _) in enumerate(chunk):
                    half = max(half, _extent(Z[:, c], a, centre))
                    st = min(max(wc - K, 0), n - Ls)
                    s0[b0 + c], kept[b0 + c] = st, Z[st - a:st - a + Ls, c]
            if 2 * half > K:  # the patches are not wide enough for these columns: solve on the whole
                return self._inverse_windows_by_solves(Lb, None)
            Lw = 2 * half + 1
            starts = np.zeros(len(centres), np.int64)
            wins = np.zeros((len(centres), Lw))
            for i, (_, wc, _) in enumerate(centres):
                st = min(max(wc - half, 0), n - Lw)
                starts[i], wins[i] = st, kept[i, st - s0[i]:st - s0[i] + Lw]

        Zc_start = np.zeros(n_node, np.int64)
        Zc = np.zeros((n_node, 2, Lw))
        for node in range(n_node):
            for col in range(2):
                Zc_start[node] = starts[2 * node + col]
                Zc[node, col] = wins[2 * node + col]
        Zd_start = starts[2 * n_node:].copy()
        Zd = wins[2 * n_node:].copy()
        return Zc_start, Zc, Zd_start, Zd, half

    def __getstate__(self):  # the static solver's SuperLU factor cannot be pickled; rebuilt on demand
        d = dict(self.__dict__)
        d["_K_static_lu"] = None
        return d

    # ------------------------------------------------------------------
    @property
    def n_dof(self) -> int:
        """Total DOFs: beams plus body."""
        return self.structure.n_dof + self.body.n_dof

    @property
    def n_contacts(self) -> int:
        return len(self.contacts[0])

    def static_flexibility(self, x: float) -> float:
        """Static displacement (m) of beam 1 at ``x`` per newton of force there."""
        dofs, N = self.structure.shape_at(x)
        f = np.zeros(self.structure.n_dof)
        f[dofs] = N
        u = self._static_solve(f)
        return float(N @ u[dofs])

    def _static_solve(self, f: np.ndarray) -> np.ndarray:
        if self._K_static_lu is None:
            self._K_static_lu = spla.splu(self.structure.K.tocsc())
        u = self._K_static_lu.solve(f)
        u[self.structure.fixed_dofs] = 0.0
        return u

    def new_state(self, speed_ms: float, x0: float) -> KernelState:
        """A fresh state: structure and body in static equilibrium with the
        reference point at ``x0`` (m), travelling at ``speed_ms``.

        The static problem keeps the unilateral contacts and slack bars: it is
        solved on the coupled sparse system with an active-set iteration, so the
        state is consistent with the kernel's first step (zero accelerations)."""
        st, bd = self.structure, self.body
        c_dof, c_off, _, _ = self.contacts
        for off in c_off:
            if not st.x[0] <= x0 + off < st.x[-1]:
                raise InputError(f"start position {x0 + off:g} m of a contact is outside the structure "
                                 f"[{st.x[0]:g}, {st.x[-1]:g}] m")
        n, p = st.n_dof, bd.n_dof
        fconst = bd.constant_force(speed_ms)
        u_all, lam, slack, corr = self._static_equilibrium(x0, fconst)
        n_c = self.n_contacts
        S = KernelState(
            u=u_all[:n].copy(), v=np.zeros(n), a=np.zeros(n), up=u_all[n:].copy(), vp=np.zeros(p), ap=np.zeros(p),
            fs=np.zeros(8), ist=np.zeros(8, np.int64), c_elem=np.zeros(n_c, np.int64),
            c_pelem=np.zeros(n_c, np.int64), c_lam=lam, c_N=np.zeros((n_c, 4)), c_prev=corr,
            slack=slack.astype(np.int8), fconst=fconst, fext=np.zeros(p), fcoup=np.zeros(p), fact=np.zeros(p),
            fact_prev=np.zeros(p),
            r=np.zeros(n), x1=np.zeros(n + 2 * BW), x2=np.zeros(n + 2 * BW),
            anew=np.zeros(n + BW), apnew=np.zeros(p),
        )
        for c in range(n_c):
            e = st.element_of(x0 + c_off[c])
            S.c_elem[c] = S.c_pelem[c] = e
            S.c_N[c] = st.shape_at(x0 + c_off[c])[1]
        S.fs[F_X0] = x0
        S.fs[F_SPEED] = speed_ms
        # predictor terms of the first step (v = a = 0): x1 = 0, x2 = u
        S.x2[BW:BW + n] = S.u
        return S

    def _static_equilibrium(self, x0: float, fconst: np.ndarray):
        """Static coupled solution with the reference point at ``x0``:
        (u (n+p,), contact forces (n_c,), slack flags, bar tension corrections)."""
        st, bd = self.structure, self.body
        n = st.n_dof
        c_dof, c_off, c_sign, c_k = self.contacts
        geo = []  # per contact: DOF indices and g such that penetration = sign * (g . u - zs)
        for c in range(self.n_contacts):
            dofs, N = st.shape_at(x0 + c_off[c])
            zs = float(st.static_height(x0 + c_off[c])[0])
            geo.append((np.concatenate([dofs, [n + c_dof[c]]]), np.concatenate([-N, [1.0]]), zs))
        lo, up = st.bar_dofs[:, 0], st.bar_dofs[:, 1]
        dk = st.dropper_k_compression - st.dropper_k_tension  # true - linear stiffness when slack
        delta0 = st.dropper_tension0 / st.dropper_k_tension if len(lo) else np.zeros(0)
        K0 = sp.block_diag([st.K, sp.csr_matrix(bd.K)]).tocsr()
        f0 = np.concatenate([np.zeros(n), fconst])
        u, pen, contact, eps, slack = static_active_set(K0, f0, st.fixed_dofs, geo, c_k, c_sign,
                                                        (lo, up, delta0, dk), x0)
        lam = np.where(contact, c_k * pen, 0.0)
        corr = np.where(slack, dk * eps, 0.0)
        return u, lam, slack, corr


def static_active_set(K0, f0, fixed, geo, k, sign, bars, x0: float):
    """Static solution of ``K0 u = f0`` (``fixed`` DOFs held at zero) with unilateral penalty
    contacts and tension-only bars, by iterating their active sets until they settle.

    ``geo``: per contact ``(dofs, g, zs)``, its penetration ``sign * (g . u - zs)`` and
    stiffness ``k`` (arrays over the contacts); ``bars``: ``(lo, up, delta0, dk)`` arrays,
    a bar's elongation ``delta0 + u[up] - u[lo]`` and ``dk`` = compression minus tension
    stiffness, its change when slack. Returns ``(u, penetration, contact on, elongation,
    slack)``; ``x0`` (m) names the position in the error."""
    lo, up, delta0, dk = bars
    contact, slack = np.ones(len(geo), bool), np.zeros(len(lo), bool)
    for _ in range(100):
        rows, cols, vals = [], [], []
        f = f0.copy()
        for c, (g_idx, g_val, zs) in enumerate(geo):
            if contact[c]:  # contact force -k (g g^T u - zs g), whatever the sign
                for i, gi in zip(g_idx, g_val):
                    for j, gj in zip(g_idx, g_val):
                        rows.append(i); cols.append(j); vals.append(k[c] * gi * gj)
                f[g_idx] += k[c] * zs * g_val
        for j in np.nonzero(slack)[0]:
            # correction force dk (delta0 + g.u) (e_lo - e_up), g = e_up - e_lo:
            # moves to the left as +dk g g^T u, leaves dk delta0 (e_lo - e_up) on the right
            for a_, sa in ((up[j], 1.0), (lo[j], -1.0)):
                for b_, sb in ((up[j], 1.0), (lo[j], -1.0)):
                    rows.append(a_); cols.append(b_); vals.append(dk[j] * sa * sb)
            f[lo[j]] += dk[j] * delta0[j]
            f[up[j]] -= dk[j] * delta0[j]
        Kt = _pin(K0 + sp.csr_matrix((vals, (rows, cols)), shape=K0.shape), fixed)
        f[fixed] = 0.0
        u = spla.spsolve(Kt.tocsc(), f)
        pen = np.array([sign[c] * (g_val @ u[g_idx] - zs) for c, (g_idx, g_val, zs) in enumerate(geo)])
        eps = delta0 + u[up] - u[lo]
        new_contact, new_slack = pen > 0.0, eps < 0.0
        if np.array_equal(new_contact, contact) and np.array_equal(new_slack, slack):
            return u, pen, contact, eps, slack
        contact, slack = new_contact, new_slack
    raise SimulationError(f"static equilibrium at x = {x0} m: active-set iteration did not converge")


class PantographTrain:
    """Several identical pantographs as one lumped body: block-diagonal matrices, pantograph
    ``i`` owning DOFs ``i*p1 .. (i+1)*p1 - 1`` (head first, as in :class:`Pantograph`)."""

    def __init__(self, panto: Pantograph, count: int):
        self.panto, self.count = panto, int(count)
        self.stage_count = panto.n_dof
        self.n_dof = panto.n_dof * self.count
        self.M = sla.block_diag(*[panto.M] * self.count)
        self.C = sla.block_diag(*[panto.C] * self.count)
        self.K = sla.block_diag(*[panto.K] * self.count)

    def constant_force(self, speed_ms: float) -> np.ndarray:
        return np.tile(self.panto.constant_force(speed_ms), self.count)


class System(CoupledSystem):
    """Catenary + pantographs: pantograph ``i`` (0 = leading) touches the contact wire
    ``i * spacing_m`` behind the reference point (its head pushing up).

    Parameters
    ----------
    catenary_cfg, pantograph_cfg, sim_cfg:
        Validated configs (see :mod:`cpvt_env.config`).
    pantographs: number of identical pantographs (>= 1).
    spacing_m: distance between neighbouring pantographs, m (> 0 with several).
    """

    def __init__(self, catenary_cfg: dict, pantograph_cfg: dict, sim_cfg: dict, pantographs: int = 1,
                 spacing_m: float = 0.0):
        if isinstance(pantographs, bool) or not isinstance(pantographs, (int, np.integer)) or pantographs < 1:
            raise InputError(f"pantographs must be a whole number >= 1, got {pantographs!r}")
        if pantographs > 1 and not (isinstance(spacing_m, (int, float, np.number)) and np.isfinite(spacing_m)
                                    and spacing_m > 0):
            raise InputError(f"spacing_m must be a positive number of metres with several pantographs, got {spacing_m!r}")
        self.catenary_cfg, self.pantograph_cfg = catenary_cfg, pantograph_cfg
        self.cat: Catenary = build_catenary(catenary_cfg, sim_cfg["element_length_m"])
        self.panto: Pantograph = build_pantograph(pantograph_cfg)
        self.n_pantographs = int(pantographs)
        self.spacing_m = float(spacing_m) if self.n_pantographs > 1 else 0.0
        self.train_length_m = (self.n_pantographs - 1) * self.spacing_m
        p1 = self.panto.n_dof
        body = self.panto if self.n_pantographs == 1 else PantographTrain(self.panto, self.n_pantographs)
        k = sim_cfg["contact_stiffness_N_per_m"]
        contacts = ([i * p1 for i in range(self.n_pantographs)], [-i * self.spacing_m for i in range(self.n_pantographs)],
                    [1.0] * self.n_pantographs, [k] * self.n_pantographs)
        super().__init__(self.cat, body, contacts, sim_cfg)

    def stage_dof(self, pantograph: int, stage: int) -> int:
        """Body DOF of ``stage`` (0 = head, -1 = frame / bottom stage) of ``pantograph`` (0 = leading)."""
        p1 = self.panto.n_dof
        if not -self.n_pantographs <= pantograph < self.n_pantographs:
            raise InputError(f"pantograph must be in 0..{self.n_pantographs - 1}, got {pantograph!r}")
        if not -p1 <= stage < p1:
            raise InputError(f"stage must be in 0..{p1 - 1} for the {p1}-stage pantograph, got {stage!r}")
        return (pantograph % self.n_pantographs) * p1 + stage % p1

    def body_slice(self, pantograph: int) -> slice:
        """The DOFs of ``pantograph`` in the body state."""
        p1 = self.panto.n_dof
        i = pantograph % self.n_pantographs
        return slice(i * p1, (i + 1) * p1)


MIN_SEGMENT_ROWS = 32  # band-5 stretches shorter than this join their band-7 neighbours (fewer switches)


def band_block(Ab: np.ndarray, a: int, b: int) -> np.ndarray:
    """Rows and columns ``a .. b-1`` of a banded matrix in lower storage (couplings that
    leave the block dropped: the DOFs outside held at zero)."""
    sub = Ab[:, a:b].copy()
    for d in range(1, sub.shape[0]):
        sub[d, b - a - d:] = 0.0
    return sub


def patch_bounds(rhs: list, margin: int, n: int) -> tuple[int, int]:
    """Rows ``[a, b)`` of a patch ``margin`` DOFs either side of the right-hand sides' entries."""
    dofs = [dof for entries in rhs for dof, _ in entries]
    return max(min(dofs) - margin, 0), min(max(dofs) + margin + 1, n)


def solve_columns(L: np.ndarray, a: int, rhs: list, fixed: np.ndarray) -> np.ndarray:
    """Solutions (rows ``a .. a + n_L``, one column per right-hand side) with the banded Cholesky
    factor ``L`` of the block starting at row ``a``; ``rhs``: per column its ``(dof, value)``
    entries (global DOFs). Pinned ``fixed`` DOFs (sorted array) get no load and are zeroed."""
    m = L.shape[1]
    fixed_set = set(int(f) for f in fixed)
    R = np.zeros((m, len(rhs)))
    for c, entries in enumerate(rhs):
        for dof, val in entries:
            if dof not in fixed_set:
                R[dof - a, c] += val
    Z = sla.cho_solve_banded((L, True), R)
    Z[fixed[(fixed >= a) & (fixed < a + m)] - a, :] = 0.0
    return Z


@njit(cache=True)
def _band_value(Zb, r, ent, val, i):
    """``sum_e val[i, e] * Z[r, ent[i, e]]`` from the band ``Zb[d, j] = Z[j+d, j]`` (the
    callers keep ``|r - ent|`` within it)."""
    out = 0.0
    for e in range(ent.shape[1]):
        if val[i, e] != 0.0:  # single-entry columns carry a zero second entry
            c = ent[i, e]
            out += val[i, e] * (Zb[r - c, c] if r >= c else Zb[c - r, r])
    return out


@njit(cache=True)
def _band_extent(Zb, ext, ent, val, R, tol):
    """Largest distance from ``ext[i]`` of an entry above ``tol`` times its column's peak, over
    every column ``i`` (``sum_e val[i, e] Z[:, ent[i, e]]``) on rows ``ext[i] +- R``."""
    n = Zb.shape[1]
    half = 0
    col = np.zeros(2 * R + 1)
    for i in range(ext.shape[0]):
        peak = 0.0
        for o in range(-R, R + 1):
            r = ext[i] + o
            v = _band_value(Zb, r, ent, val, i) if 0 <= r < n else 0.0
            col[o + R] = v
            peak = max(peak, abs(v))
        if peak == 0.0:
            continue
        for o in range(-R, R + 1):
            if abs(col[o + R]) > tol * peak:
                half = max(half, abs(o))
    return half


@njit(cache=True)
def _band_gather(Zb, starts, Lw, ent, val):
    """Windows (n_col, Lw): column ``i`` on rows ``starts[i] ..``, from the band."""
    out = np.zeros((starts.shape[0], Lw))
    for i in range(starts.shape[0]):
        for q in range(Lw):
            out[i, q] = _band_value(Zb, starts[i] + q, ent, val, i)
    return out


def _extent(z: np.ndarray, a: int, centre: int) -> int:
    """Largest distance (DOFs) from ``centre`` of an entry of column ``z`` (rows ``a ..``)
    above ``WINDOW_TOL`` of its peak (0 for a zero column)."""
    peak = np.abs(z).max()
    if peak == 0.0:
        return 0
    big = np.nonzero(np.abs(z) > WINDOW_TOL * peak)[0] + a
    return int(np.abs(big - centre).max())


def band_segments(A: sp.spmatrix, bwk: int) -> np.ndarray:
    """The band profile of symmetric ``A`` (n x n) as segments ``[start, end, band]`` (n_seg, 3)
    of consecutive rows whose mat-vec and Cholesky factor stay within half bandwidth ``band``
    (5 or 7). A row's extent is the larger of its envelope below the diagonal (first non-zero
    column; the factor keeps the envelope) and the factor's column below it (the last row
    whose envelope reaches it)."""
    A = sp.csr_matrix(A)
    n = A.shape[0]
    rows = np.arange(n)
    coo = A.tocoo()
    first = rows.copy()
    np.minimum.at(first, coo.row, coo.col)
    reach = rows.copy()
    np.maximum.at(reach, first, rows)
    reach = np.maximum.accumulate(reach)
    need = np.maximum(rows - first, reach - rows)
    if need.max(initial=0) > bwk:
        raise ValueError(f"band profile wider than the storage band {bwk}")
    band = np.where(need > 5, 7, 5)
    # runs of equal band; short band-5 runs between wider rows are widened
    cuts = np.flatnonzero(np.diff(band)) + 1
    starts, ends = np.concatenate([[0], cuts]), np.concatenate([cuts, [n]])
    vals = band[starts]
    for k in range(len(starts)):
        if vals[k] == 5 and ends[k] - starts[k] < MIN_SEGMENT_ROWS and len(starts) > 1:
            vals[k] = 7
    out = []
    for a, b, v in zip(starts, ends, vals):
        if out and out[-1][2] == v:
            out[-1][1] = int(b)
        else:
            out.append([int(a), int(b), int(v)])
    return np.array(out, dtype=np.int64)


def _upper_diagonals(B: np.ndarray) -> np.ndarray:
    """Symmetric banded ``B[d, i] = A[i, i+d]`` as the kernel's ``MU``/``KU`` (it reads the
    lower entries from them): padded with ``BW`` zero columns in front, like the kernel's
    vectors, and the entries past the last row (``[d, n-d:]``) zeroed. Shape (b, BW + n)."""
    n = B.shape[1]
    U = np.zeros((B.shape[0], BW + n))
    U[:, BW:] = B
    for d in range(1, B.shape[0]):
        U[d, BW + n - d:] = 0.0
    return U


def _ldl(Lb: np.ndarray) -> dict:
    """Banded Cholesky factor (lower storage ``Lb[d, i] = L[i+d, i]``) to the unit
    LDL^T form the kernel uses: ``Lcol[d, i] = L[i+d, i] / L[i, i]``,
    ``Lrow[d, i] = Lcol[d, i-d]``, ``Dinv = 1 / L[i, i]^2``."""
    n = Lb.shape[1]
    diag = Lb[0]
    Lcol = np.zeros_like(Lb)
    Lrow = np.zeros_like(Lb)
    for d in range(1, Lb.shape[0]):
        Lcol[d, : n - d] = Lb[d, : n - d] / diag[: n - d]
        Lrow[d, d:] = Lcol[d, : n - d]
    return {"Lrow": Lrow, "Lcol": Lcol, "Dinv": 1.0 / diag**2}
