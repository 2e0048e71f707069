"""The compiled engine: generalized-alpha steps of two-beam structures
(catenary: contact + messenger wire; track: rail + bridge deck), each coupled
to a lumped body (pantographs; vehicle) through moving unilateral contacts,
with tension-only bars (droppers) between the beams. One driver,
:func:`advance_runs`, advances every kind of run: a run is a tuple of such
subsystems, the links between their bodies (car roof -> pantograph base) and
the actuators that act on body DOFs; a batch is a list of runs, advanced in one
call (in parallel over the runs with :func:`advance_runs_parallel`).

Per step of one subsystem (``n`` beam DOFs, ``p`` body DOFs, ``n_c`` contacts):

1. contact geometry (:func:`_contact_geometry`) and right-hand side from two
   symmetric banded mat-vecs (:func:`_rhs`; Rayleigh damping lets ``C`` be
   folded into ``M`` and ``K``), the forces of the dashpots to ground (the
   absorbing ends of a window cut from a structure: ``dp_dof``, ``dp_c``) and the
   ``alpha_f``-weighted nonlinear forces of the previous step;
2. one banded LDL^T solve for the *base* accelerations (contact and bar
   corrections of this step left out) and a ``p x p`` product for the body
   (:func:`_base_solve`);
3. the nonlinear forces of this step (contact forces ``lam_c``, tension
   corrections ``c_j`` of slack bars) from a small linear system whose
   coefficients are entries of the inverse effective matrix
   (:func:`_active_set`). Its columns decay within a few metres, so they are
   stored once, truncated where they fall below ``1e-14`` of their peak; the
   active set (each contact on/off, each bar slack/taut) is iterated until it no
   longer changes;
4. the corrections are added inside those windows and the Newmark updates close
   the step (:func:`_update`); :func:`_record` writes the history row.

Contact ``c`` joins body DOF ``c_dof[c]`` to beam 1 at ``x = x0 + v t + c_off[c]``;
its penetration is ``c_sign[c] * (y - zs(x) - w(x))`` (``+1``: the body pushes the
beam up, a pantograph; ``-1``: it pushes down, a wheel), ``zs`` being the beam's
surface profile (static contact-wire height; rail irregularity).

Per physics step of a run, for each subsystem ``s`` in order: its body force is
``fext`` (set by the caller) + the actuator forces on it (command through a
delay line, then a first-order lag) + the link forces on it (spring-damper from
a point of an earlier subsystem's body, already advanced this step) + the link
reactions on it (from later subsystems, of the previous step); then it steps.

All state lives in arrays (:class:`KernelState`, :class:`Histories`,
:class:`Actuators`), so many runs can share one :class:`KernelData`; every
index the kernel uses is checked in Python before a run is built
(:func:`check_run`).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange
from numba.typed import List

from .fpu import FTZ_DAZ, get_mxcsr, set_mxcsr

KernelData = namedtuple(
    "KernelData",
    [
        "coef",  # (7,) dt, alpha_m, alpha_f, gamma, beta, rayleigh_mass, rayleigh_stiff
        "MU", "KU",  # (bw+1, BW+n) upper diagonals of the symmetric mass / stiffness: XU[d, BW+i] = X[i, i+d]; 0 in the first BW columns and past row n-1-d
        "Lrow", "Lcol", "Dinv",  # (bw+1, n) unit-lower LDL^T factor: Lrow[d, i] = L[i, i-d], Lcol[d, i] = L[i+d, i]; (n,) 1/D
        "seg",  # (n_seg, 3) int: the band profile as segments of rows [start, end) with half bandwidth 5 or 7
        "Mp", "Cp", "Kp", "Apinv",  # (p, p) body matrices and inverse effective matrix
        "xn",  # (n_node,) contact-line node positions, m (every contact line's nodes, line after line)
        "ln_dof",  # (n_node, 2) int: w and theta DOF of each contact-line node
        "ln_ptr",  # (n_line + 1,) int: line l holds nodes ln_ptr[l] .. ln_ptr[l+1] - 1
        "zs",  # (n_node, 2) surface profile of the contact lines seen by the contacts: height (m) and slope
        "Zc_start", "Zc",  # (n_node,) int, (n_node, 2, Lw): windowed inverse columns of the nodes' w, theta DOFs
        "Zd_start", "Zd",  # (n_drop,) int, (n_drop, Lwd): windowed inverse columns of bar vectors
        "d_lo", "d_up",  # (n_drop,) int: beam-1 and beam-2 w DOF of each bar (dropper)
        "d_delta0",  # (n_drop,) static elongation N0 / k_t, m
        "d_dk",  # (n_drop,) k_t - k_c, N/m
        "c_dof",  # (n_c,) int: body DOF of each contact
        "c_line",  # (n_c,) int: contact line each contact runs on
        "c_opt",  # (n_c,) int: 1 = the contact is absent (no force) off its line's ends; 0 = off the ends ends the run
        "c_off",  # (n_c,) m: position of each contact relative to the reference point x0 + v t
        "c_sign",  # (n_c,) +1 (body below the beam) or -1 (body above)
        "c_k",  # (n_c,) N/m penalty stiffness
        "rec_dofs",  # (n_rec,) int: beam DOFs whose displacement is recorded every step
        "dp_dof",  # (n_dp,) int: beam DOFs with a dashpot to ground (absorbing ends of a cut structure)
        "dp_c",  # (n_dp,) dashpot coefficients, N·s/m (already in the effective matrix of the factor)
    ],
)

KernelState = namedtuple(
    "KernelState",
    [
        "u", "v", "a",  # (n,) beam state
        "up", "vp", "ap",  # (p,) body state
        "fs",  # (8,) floats: t, x0 (reference point at t = 0), speed (the rest spare)
        "ist",  # (8,) ints: step, -, -, iterations_total, loss_steps (a present contact without force), max_iter, status, n_slack
        "c_elem",  # (n_c,) int: element of each contact now (its first node's index in xn)
        "c_pelem",  # (n_c,) int: element of each contact at the previous step
        "c_lam",  # (n_c,) contact forces of the previous step, N
        "c_N",  # (n_c, 4) shape weights of the previous contact points
        "c_prev",  # (n_drop,) bar tension corrections of the previous step, N
        "slack",  # (n_drop,) int8: bar slack flags
        "fconst",  # (p,) constant body forces (uplift + aero; static wheel loads), N
        "fext",  # (p,) external body forces set by the caller, held until changed, N
        "fcoup",  # (p,) link reactions from later subsystems (previous step), N
        "fact", "fact_prev",  # (p,) total external force now / at the previous step, N
        "r", "x1", "x2", "anew", "apnew",  # scratch: r (n,), x1, x2 (n+2 BW,) predictor terms, anew (n+BW,), apnew (p,)
    ],
)

# the history arrays of one subsystem of a run; row k = step k of the run
Histories = namedtuple(
    "Histories",
    [
        "t",  # (m,) time, s
        "x",  # (m,) reference position x0 + v t, m
        "lam",  # (m, n_c) contact forces, N
        "y",  # (m, p) body displacements, m
        "w",  # (m, n_c) beam surface height at each contact (zs + w; 0 while an optional contact is absent), m
        "rec",  # (m, n_rec) recorded beam DOFs, m
        "slack",  # (m,) int: slack bars
        "iters",  # (m,) int: active-set iterations
    ],
)

# the actuators of a run: command -> transport delay (ring buffer) -> first-order lag -> body DOF
Actuators = namedtuple(
    "Actuators",
    [
        "sys",  # (n_a,) int: subsystem of the run the actuator acts on
        "dof",  # (n_a,) int: body DOF it acts on
        "nd",  # (n_a,) int: delay in physics steps (0: none)
        "buf",  # (n_a, max(nd, 1)) delay lines, N
        "pos",  # (n_a,) int: read/write index of each delay line
        "lag_a",  # (n_a,) 1 - exp(-dt / lag) (1: no lag)
        "cmd",  # (n_a,) command, N (held until changed)
        "f",  # (n_a,) actuator force now, N
        "hist",  # (m, n_a) actuator force per step, N
    ],
)

# spring-damper links from a point of body ``src`` (a weighted sum of two DOFs) to DOF ``dst_dof``
# of body ``dst`` (src < dst: the source is advanced first each step)
Links = namedtuple(
    "Links",
    [
        "src", "dst",  # (n_l,) int: subsystems
        "src_dof",  # (n_l, 2) int: source DOFs
        "src_w",  # (n_l, 2) their weights (point = w0 q[d0] + w1 q[d1])
        "dst_dof",  # (n_l,) int
        "k", "c",  # (n_l,) N/m, N s/m
        "feedback",  # (n_l,) int: 1 = the reaction acts back on the source
    ],
)

F_T, F_X0, F_SPEED = 0, 1, 2
I_STEP, I_ITERS, I_LOSS, I_MAXIT, I_STATUS, I_NSLACK = 0, 3, 4, 5, 6, 7
STATUS_OK, STATUS_NONFINITE, STATUS_NOCONV, STATUS_OFF_END = 0, 1, 2, 3
C_NSTEPS, C_HOFF, C_DONE = 0, 1, 2  # columns of the per-run control array of advance_runs

BW = 8  # padding of the predictor arrays x1, x2: the largest half bandwidth a structure may have
MAX_ACTIVE_SET_ITERS = 50
BLOWUP_M = 5.0  # m: a body or beam displacement this large is a numerical blow-up


@njit(cache=True)
def _window_value(start, vals, dof):
    k = dof - start
    if k >= 0 and k < vals.shape[0]:
        return vals[k]
    return 0.0


@njit(cache=True)
def _solve_small(A, b, m):
    """Gaussian elimination with partial pivoting on the leading m x m block (in place)."""
    for k in range(m):
        piv = k
        for i in range(k + 1, m):
            if abs(A[i, k]) > abs(A[piv, k]):
                piv = i
        if piv != k:
            for j in range(m):
                A[k, j], A[piv, j] = A[piv, j], A[k, j]
            b[k], b[piv] = b[piv], b[k]
        for i in range(k + 1, m):
            f = A[i, k] / A[k, k]
            for j in range(k, m):
                A[i, j] -= f * A[k, j]
            b[i] -= f * b[k]
    for k in range(m - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, m):
            s -= A[k, j] * b[j]
        b[k] = s / A[k, k]


@njit(cache=True)
def workspace(D, S):
    """Scratch arrays of one subsystem's step (allocated once per driver call)."""
    p = S.up.shape[0]
    n_drop = D.d_lo.shape[0]
    n_c = D.c_dof.shape[0]
    Nc = np.zeros((n_c, 4))
    dofs = np.zeros((n_c, 4), np.int64)
    p0 = np.zeros(n_c)
    zsx = np.zeros(n_c)
    on = np.zeros(n_c, np.bool_)
    Fcc = np.zeros((n_c, n_c))
    lam = np.zeros(n_c)
    e0 = np.zeros(n_drop)
    H = np.zeros((n_c, n_drop))
    n_unk = n_drop + n_c
    act = np.zeros(n_unk, np.int64)
    Amat = np.zeros((n_unk, n_unk))
    bvec = np.zeros(n_unk)
    qsol = np.zeros(n_unk)
    cnew = np.zeros(n_drop)
    slack_new = np.zeros(n_drop, np.int8)
    rp = np.zeros(p)
    vtp = np.zeros(p)
    utp = np.zeros(p)
    present = np.zeros(n_c, np.bool_)
    return (Nc, dofs, p0, zsx, on, Fcc, lam, e0, H, act, Amat, bvec, qsol, cnew, slack_new, rp, vtp, utp, present)


# ---------------------------------------------------------------------------
# one step of one subsystem, in named parts
# ---------------------------------------------------------------------------
@njit(cache=True, fastmath={"contract"})  # FMA contraction only: no reassociation
def _contact_geometry(D, S, W, xref):
    """Element, Hermite weights, DOFs and surface height of every contact at ``xref``.
    Returns False when a required contact is off its line; an optional one is absent there
    (zero weights, ``present[c]`` False)."""
    Nc, dofs, zsx, present = W[0], W[1], W[3], W[18]
    for c in range(D.c_dof.shape[0]):
        xc = xref + D.c_off[c]
        first = D.ln_ptr[D.c_line[c]]
        last = D.ln_ptr[D.c_line[c] + 1] - 1
        if xc > D.xn[last] or xc < D.xn[first]:
            if D.c_opt[c] == 0:
                return False
            e = first if xc < D.xn[first] else last - 1
            S.c_elem[c] = e
            present[c] = False
            for q in range(4):
                Nc[c, q] = 0.0
            dofs[c, 0] = D.ln_dof[e, 0]
            dofs[c, 1] = D.ln_dof[e, 1]
            dofs[c, 2] = D.ln_dof[e + 1, 0]
            dofs[c, 3] = D.ln_dof[e + 1, 1]
            zsx[c] = 0.0
            continue
        present[c] = True
        e = S.c_elem[c]
        while e < last - 1 and xc > D.xn[e + 1]:
            e += 1
        S.c_elem[c] = e
        h = D.xn[e + 1] - D.xn[e]
        xi = (xc - D.xn[e]) / h
        xi2 = xi * xi
        xi3 = xi2 * xi
        Nc[c, 0] = 1.0 - 3.0 * xi2 + 2.0 * xi3
        Nc[c, 1] = h * (xi - 2.0 * xi2 + xi3)
        Nc[c, 2] = 3.0 * xi2 - 2.0 * xi3
        Nc[c, 3] = h * (xi3 - xi2)
        dofs[c, 0] = D.ln_dof[e, 0]
        dofs[c, 1] = D.ln_dof[e, 1]
        dofs[c, 2] = D.ln_dof[e + 1, 0]
        dofs[c, 3] = D.ln_dof[e + 1, 1]
        zsx[c] = (Nc[c, 0] * D.zs[e, 0] + Nc[c, 1] * D.zs[e, 1]
                  + Nc[c, 2] * D.zs[e + 1, 0] + Nc[c, 3] * D.zs[e + 1, 1])
    return True


# Band kernels for half bandwidths 5 and 7 (fixed, so that the loops unroll and the last
# results stay in registers; a row may use fewer diagonals, the band storage holding zeros
# there). The mat-vec runs over the whole band storage (a variable extent per row costs more
# than it saves: it stops the unrolling); the solves run segment by segment, each starting
# from the values its neighbour left in memory, so results do not depend on the cuts.
@njit(cache=True, fastmath={"contract"})
def _matvec5(D, x1, x2, r):
    """r = -(M x1 + K x2) with the band storage's 5 upper diagonals (zeros where a row has fewer).

    M and K are symmetric, so row i's lower entries X[i, i-d] are the upper ones of row i-d,
    read d rows after they were first read (from cache: half the memory traffic of separate
    lower diagonals). The storage is padded like x1 and x2: row i in column BW + i, the first
    BW columns zero (so the first rows add zeros, with no branch in the loop)."""
    MU, KU = D.MU, D.KU
    for i in range(r.shape[0]):
        c = BW + i
        acc = MU[0, c] * x1[c] + KU[0, c] * x2[c]
        for d in range(1, 6):
            acc += (MU[d, c] * x1[c + d] + KU[d, c] * x2[c + d]
                    + MU[d, c - d] * x1[c - d] + KU[d, c - d] * x2[c - d])
        r[i] = -acc


@njit(cache=True, fastmath={"contract"})
def _matvec7(D, x1, x2, r):
    """r = -(M x1 + K x2) with the band storage's 7 upper diagonals (as :func:`_matvec5`)."""
    MU, KU = D.MU, D.KU
    for i in range(r.shape[0]):
        c = BW + i
        acc = MU[0, c] * x1[c] + KU[0, c] * x2[c]
        for d in range(1, 8):
            acc += (MU[d, c] * x1[c + d] + KU[d, c] * x2[c + d]
                    + MU[d, c - d] * x1[c - d] + KU[d, c - d] * x2[c - d])
        r[i] = -acc


@njit(cache=True)
def _before(a, i):
    return a[i] if i >= 0 else 0.0


@njit(cache=True, fastmath={"contract"})
def _forward5(Lrow, r, anew, i0, i1):
    """Unit-lower solve L y = r over rows i0..i1-1 (y in anew; rows before i0 already done)."""
    L1, L2, L3, L4, L5 = Lrow[1], Lrow[2], Lrow[3], Lrow[4], Lrow[5]
    y1, y2, y3, y4, y5 = (_before(anew, i0 - 1), _before(anew, i0 - 2), _before(anew, i0 - 3),
                          _before(anew, i0 - 4), _before(anew, i0 - 5))
    for i in range(i0, i1):
        sacc = r[i] - L5[i] * y5 - L4[i] * y4 - L3[i] * y3 - L2[i] * y2
        sacc -= L1[i] * y1
        anew[i] = sacc
        y5 = y4
        y4 = y3
        y3 = y2
        y2 = y1
        y1 = sacc


@njit(cache=True, fastmath={"contract"})
def _forward7(Lrow, r, anew, i0, i1):
    L1, L2, L3, L4, L5, L6, L7 = Lrow[1], Lrow[2], Lrow[3], Lrow[4], Lrow[5], Lrow[6], Lrow[7]
    y1, y2, y3, y4, y5 = (_before(anew, i0 - 1), _before(anew, i0 - 2), _before(anew, i0 - 3),
                          _before(anew, i0 - 4), _before(anew, i0 - 5))
    y6, y7 = _before(anew, i0 - 6), _before(anew, i0 - 7)
    for i in range(i0, i1):
        sacc = r[i] - L7[i] * y7 - L6[i] * y6 - L5[i] * y5 - L4[i] * y4 - L3[i] * y3 - L2[i] * y2
        sacc -= L1[i] * y1
        anew[i] = sacc
        y7 = y6
        y6 = y5
        y5 = y4
        y4 = y3
        y3 = y2
        y2 = y1
        y1 = sacc


@njit(cache=True, fastmath={"contract"})
def _backward5(Lcol, Dinv, anew, i0, i1):
    """x = D^-1 y - L^T x over rows i1-1 down to i0 (rows after i1 already done; anew is
    padded with zeros past the last row)."""
    C1, C2, C3, C4, C5 = Lcol[1], Lcol[2], Lcol[3], Lcol[4], Lcol[5]
    y1, y2, y3, y4, y5 = anew[i1], anew[i1 + 1], anew[i1 + 2], anew[i1 + 3], anew[i1 + 4]
    for i in range(i1 - 1, i0 - 1, -1):
        sacc = anew[i] * Dinv[i] - C5[i] * y5 - C4[i] * y4 - C3[i] * y3 - C2[i] * y2
        sacc -= C1[i] * y1
        anew[i] = sacc
        y5 = y4
        y4 = y3
        y3 = y2
        y2 = y1
        y1 = sacc


@njit(cache=True, fastmath={"contract"})
def _backward7(Lcol, Dinv, anew, i0, i1):
    C1, C2, C3, C4, C5, C6, C7 = Lcol[1], Lcol[2], Lcol[3], Lcol[4], Lcol[5], Lcol[6], Lcol[7]
    y1, y2, y3, y4, y5 = anew[i1], anew[i1 + 1], anew[i1 + 2], anew[i1 + 3], anew[i1 + 4]
    y6, y7 = anew[i1 + 5], anew[i1 + 6]
    for i in range(i1 - 1, i0 - 1, -1):
        sacc = anew[i] * Dinv[i] - C7[i] * y7 - C6[i] * y6 - C5[i] * y5 - C4[i] * y4 - C3[i] * y3 - C2[i] * y2
        sacc -= C1[i] * y1
        anew[i] = sacc
        y7 = y6
        y6 = y5
        y5 = y4
        y4 = y3
        y3 = y2
        y2 = y1
        y1 = sacc


@njit(cache=True, fastmath={"contract"})
def _rhs(D, S):
    """r = -(M x1 + K x2) in one pass over the rows, plus the previous step's nonlinear forces.

    (x1, x2 are part of the state: set by the previous step's update loop, or by
    System.new_state for a fresh state, so results do not depend on how a run is chunked.)"""
    af = D.coef[2]
    if D.MU.shape[0] == 6:
        _matvec5(D, S.x1, S.x2, S.r)
    else:
        _matvec7(D, S.x1, S.x2, S.r)
    r = S.r
    for c in range(D.c_dof.shape[0]):
        lp = S.c_lam[c]
        if lp != 0.0:
            pe = S.c_pelem[c]
            w = af * D.c_sign[c] * lp
            r[D.ln_dof[pe, 0]] += w * S.c_N[c, 0]
            r[D.ln_dof[pe, 1]] += w * S.c_N[c, 1]
            r[D.ln_dof[pe + 1, 0]] += w * S.c_N[c, 2]
            r[D.ln_dof[pe + 1, 1]] += w * S.c_N[c, 3]
    for j in range(D.d_lo.shape[0]):
        if S.slack[j] != 0:
            r[D.d_lo[j]] += af * S.c_prev[j]
            r[D.d_up[j]] -= af * S.c_prev[j]
    if D.dp_dof.shape[0]:  # dashpots: their force at the predictor velocity (C v~, as Rayleigh C enters)
        c1 = (1.0 - af) * D.coef[0] * (1.0 - D.coef[3])
        for j in range(D.dp_dof.shape[0]):
            d = D.dp_dof[j]
            r[d] -= D.dp_c[j] * (S.v[d] + c1 * S.a[d])


@njit(cache=True, fastmath={"contract"})
def _base_solve(D, S, W):
    """Base accelerations: L D L^T anew = r over the band profile (segments of band 5 or 7), and the body's."""
    dt, am, af, gm, bt = D.coef[0], D.coef[1], D.coef[2], D.coef[3], D.coef[4]
    c1 = (1.0 - af) * dt * (1.0 - gm)
    c2 = dt * dt * (0.5 - bt)
    n = S.u.shape[0]
    p = S.up.shape[0]
    r, anew, apnew = S.r, S.anew, S.apnew
    vp, up, ap = S.vp, S.up, S.ap
    rp, vtp, utp = W[15], W[16], W[17]
    for g in range(D.seg.shape[0]):  # forward, segment by segment
        if D.seg[g, 2] == 5:
            _forward5(D.Lrow, r, anew, D.seg[g, 0], D.seg[g, 1])
        else:
            _forward7(D.Lrow, r, anew, D.seg[g, 0], D.seg[g, 1])
    for g in range(D.seg.shape[0] - 1, -1, -1):  # backward
        if D.seg[g, 2] == 5:
            _backward5(D.Lcol, D.Dinv, anew, D.seg[g, 0], D.seg[g, 1])
        else:
            _backward7(D.Lcol, D.Dinv, anew, D.seg[g, 0], D.seg[g, 1])
    for i in range(p):
        vtp[i] = vp[i] + c1 * ap[i]
        utp[i] = up[i] + (1.0 - af) * (dt * vp[i] + c2 * ap[i])
    for i in range(p):
        sacc = (S.fconst[i] + (1.0 - af) * S.fact[i] + af * S.fact_prev[i])
        for j in range(p):
            sacc -= am * D.Mp[i, j] * ap[j] + D.Cp[i, j] * vtp[j] + D.Kp[i, j] * utp[j]
        rp[i] = sacc
    for c in range(D.c_dof.shape[0]):
        rp[D.c_dof[c]] -= af * D.c_sign[c] * S.c_lam[c]
    for i in range(p):
        sacc = 0.0
        for j in range(p):
            sacc += D.Apinv[i, j] * rp[j]
        apnew[i] = sacc


@njit(cache=True, fastmath={"contract"})
def _active_set(D, S, W):
    """Contact forces and slack-bar corrections of this step (into W's ``lam``, ``cnew``,
    ``slack_new``). Returns the iterations, or -1 when the active set did not settle.
    In ``act`` a value ``-1 - c`` stands for contact ``c`` and ``j >= 0`` for bar ``j``."""
    (Nc, dofs, p0, zsx, on, Fcc, lam, e0, H, act, Amat, bvec, qsol, cnew, slack_new, rp, vtp, utp, present) = W
    dt, af, bt = D.coef[0], D.coef[2], D.coef[4]
    s_fac = (1.0 - af) * bt * dt * dt
    c2 = dt * dt * (0.5 - bt)
    bdt2 = bt * dt * dt
    u, v, a, anew = S.u, S.v, S.a, S.anew
    up, vp, ap, apnew = S.up, S.vp, S.ap, S.apnew
    n_c = D.c_dof.shape[0]
    n_drop = D.d_lo.shape[0]
    for c in range(n_c):
        dc = D.c_dof[c]
        y = up[dc] + dt * vp[dc] + c2 * ap[dc] + bdt2 * apnew[dc]
        wc = 0.0
        for q in range(4):
            dq = dofs[c, q]
            wc += Nc[c, q] * (u[dq] + dt * v[dq] + c2 * a[dq] + bdt2 * anew[dq])
        p0[c] = D.c_sign[c] * (y - zsx[c] - wc)
        on[c] = present[c] and p0[c] > 0.0
    for c in range(n_c):
        for c2_ in range(n_c):
            f = D.Apinv[D.c_dof[c], D.c_dof[c2_]]
            e2 = S.c_elem[c2_]
            for q1 in range(4):
                for q2 in range(4):
                    # entry (dofs[c, q1], column q2 of contact c2_'s element) of the inverse
                    node = e2 + q2 // 2
                    f += Nc[c, q1] * Nc[c2_, q2] * _window_value(D.Zc_start[node], D.Zc[node, q2 % 2], dofs[c, q1])
            Fcc[c, c2_] = D.c_sign[c] * D.c_sign[c2_] * f
    for j in range(n_drop):
        lo = D.d_lo[j]
        hi = D.d_up[j]
        e0[j] = (u[hi] + dt * v[hi] + c2 * a[hi] + bdt2 * anew[hi]) - (u[lo] + dt * v[lo] + c2 * a[lo] + bdt2 * anew[lo])
        for c in range(n_c):
            hsum = 0.0
            for q in range(4):
                hsum += Nc[c, q] * _window_value(D.Zd_start[j], D.Zd[j], dofs[c, q])
            H[c, j] = hsum
    for j in range(n_drop):
        slack_new[j] = 1 if (S.slack[j] != 0 or D.d_delta0[j] + e0[j] < 0.0) else 0
    iters = 0
    while iters < MAX_ACTIVE_SET_ITERS:
        iters += 1
        m = 0
        for c in range(n_c):
            if on[c]:
                act[m] = -1 - c
                m += 1
        for j in range(n_drop):
            if slack_new[j] != 0:
                act[m] = j
                m += 1
        for i1 in range(m):
            bi = act[i1]
            for i2 in range(m):
                bj = act[i2]
                if bi < 0:
                    ci = -1 - bi
                    if bj < 0:
                        cj = -1 - bj
                        Amat[i1, i2] = (1.0 if ci == cj else 0.0) + D.c_k[ci] * s_fac * Fcc[ci, cj]
                    else:
                        Amat[i1, i2] = -D.c_k[ci] * s_fac * D.c_sign[ci] * H[ci, bj]
                else:
                    dk = D.d_dk[bi]
                    if bj < 0:
                        cj = -1 - bj
                        Amat[i1, i2] = dk * s_fac * D.c_sign[cj] * H[cj, bi]
                    else:
                        g = (_window_value(D.Zd_start[bj], D.Zd[bj], D.d_up[bi])
                             - _window_value(D.Zd_start[bj], D.Zd[bj], D.d_lo[bi]))
                        Amat[i1, i2] = (1.0 if bi == bj else 0.0) - dk * s_fac * g
            if bi < 0:
                bvec[i1] = D.c_k[-1 - bi] * p0[-1 - bi]
            else:
                bvec[i1] = -D.d_dk[bi] * (D.d_delta0[bi] + e0[bi])
        for i1 in range(m):
            qsol[i1] = bvec[i1]
        _solve_small(Amat, qsol, m)
        for c in range(n_c):
            lam[c] = 0.0
        for j in range(n_drop):
            cnew[j] = 0.0
        for i1 in range(m):
            if act[i1] < 0:
                lam[-1 - act[i1]] = qsol[i1]
            else:
                cnew[act[i1]] = qsol[i1]
        # check the active set against the corrected state
        changed = False
        for c in range(n_c):
            if not present[c]:
                continue
            pc = p0[c]
            for c2_ in range(n_c):
                pc -= s_fac * Fcc[c, c2_] * lam[c2_]
            for i1 in range(m):
                if act[i1] >= 0:
                    pc += s_fac * D.c_sign[c] * H[c, act[i1]] * cnew[act[i1]]
            if (pc > 0.0) != on[c]:
                changed = True
                on[c] = pc > 0.0
        for j in range(n_drop):
            ej = e0[j]
            for c in range(n_c):
                ej += s_fac * D.c_sign[c] * lam[c] * H[c, j]
            for i1 in range(m):
                bk = act[i1]
                if bk >= 0:
                    g = _window_value(D.Zd_start[bk], D.Zd[bk], D.d_up[j]) - _window_value(D.Zd_start[bk], D.Zd[bk], D.d_lo[j])
                    ej -= s_fac * cnew[bk] * g
            sl = 1 if D.d_delta0[j] + ej < 0.0 else 0
            if sl != slack_new[j]:
                changed = True
            slack_new[j] = sl
        if not changed:
            for c in range(n_c):
                if not on[c]:
                    lam[c] = 0.0
            return iters
    return -1


@njit(cache=True, fastmath={"contract"})
def _update(D, S, W, t1, iters):
    """Corrections inside the windows, Newmark updates, state bookkeeping. Returns the slack-bar count."""
    Nc, lam, cnew, slack_new = W[0], W[6], W[13], W[14]
    dt, am, af, gm, bt, cM, cK = D.coef[0], D.coef[1], D.coef[2], D.coef[3], D.coef[4], D.coef[5], D.coef[6]
    c1 = (1.0 - af) * dt * (1.0 - gm)
    c2 = dt * dt * (0.5 - bt)
    bdt2 = bt * dt * dt
    u, v, a, anew = S.u, S.v, S.a, S.anew
    up, vp, ap, apnew = S.up, S.vp, S.ap, S.apnew
    x1, x2 = S.x1, S.x2
    n = u.shape[0]
    p = up.shape[0]
    n_c = D.c_dof.shape[0]
    Lw = D.Zc.shape[2]
    Lwd = D.Zd.shape[1]
    any_lost = False
    present = W[18]
    for c in range(n_c):
        if lam[c] == 0.0:
            if present[c]:
                any_lost = True
            continue
        fl = (1.0 - af) * D.c_sign[c] * lam[c]
        e = S.c_elem[c]
        for q in range(4):
            node = e + (q // 2)
            col = q % 2
            st = D.Zc_start[node]
            w = fl * Nc[c, q]
            for kk in range(Lw):
                anew[st + kk] += w * D.Zc[node, col, kk]
        for i in range(p):
            apnew[i] -= fl * D.Apinv[i, D.c_dof[c]]
    nsl = 0
    for j in range(D.d_lo.shape[0]):
        if slack_new[j] != 0:
            nsl += 1
            fcj = (1.0 - af) * cnew[j]
            st = D.Zd_start[j]
            for kk in range(Lwd):
                anew[st + kk] -= fcj * D.Zd[j, kk]
        S.slack[j] = slack_new[j]
        S.c_prev[j] = cnew[j] if slack_new[j] != 0 else 0.0
    for i in range(n):  # Newmark update, fused with the next step's predictor terms
        ui = u[i] + dt * v[i] + c2 * a[i] + bdt2 * anew[i]
        vi = v[i] + dt * ((1.0 - gm) * a[i] + gm * anew[i])
        ai = anew[i]
        u[i] = ui
        v[i] = vi
        a[i] = ai
        vt = vi + c1 * ai
        x1[BW + i] = am * ai + cM * vt
        x2[BW + i] = ui + (1.0 - af) * (dt * vi + c2 * ai) + cK * vt
    for i in range(p):
        up[i] += dt * vp[i] + c2 * ap[i] + bdt2 * apnew[i]
        vp[i] += dt * ((1.0 - gm) * ap[i] + gm * apnew[i])
        ap[i] = apnew[i]
        S.fact_prev[i] = S.fact[i]
    S.fs[F_T] = t1
    for c in range(n_c):
        S.c_lam[c] = lam[c]
        S.c_pelem[c] = S.c_elem[c]
        for q in range(4):
            S.c_N[c, q] = Nc[c, q]
    S.ist[I_STEP] += 1
    S.ist[I_ITERS] += iters
    if iters > S.ist[I_MAXIT]:
        S.ist[I_MAXIT] = iters
    if any_lost:
        S.ist[I_LOSS] += 1
    S.ist[I_NSLACK] = nsl
    return nsl


@njit(cache=True, fastmath={"contract"})
def _record(D, S, W, H, row, xref, nsl, iters):
    """Write history row ``row``. Returns False on a blow-up (non-finite or > BLOWUP_M)."""
    Nc, dofs, zsx, lam = W[0], W[1], W[3], W[6]
    u, up = S.u, S.up
    H.t[row] = S.fs[F_T]
    H.x[row] = xref
    ok = True
    for c in range(D.c_dof.shape[0]):
        w_at = 0.0
        for q in range(4):
            w_at += Nc[c, q] * u[dofs[c, q]]
        H.lam[row, c] = lam[c]
        H.w[row, c] = w_at + zsx[c]
        if not (np.isfinite(lam[c]) and abs(w_at) < BLOWUP_M):
            ok = False
    for i in range(up.shape[0]):
        H.y[row, i] = up[i]
        if not abs(up[i]) < BLOWUP_M:
            ok = False
    for i in range(D.rec_dofs.shape[0]):
        H.rec[row, i] = u[D.rec_dofs[i]]
    H.slack[row] = nsl
    H.iters[row] = iters
    return ok


@njit(cache=True)
def step_subsystem(D, S, W, H, row):
    """One generalized-alpha step of one subsystem (its ``S.fact`` already set); history row ``row``.
    Returns True when the step is done; otherwise ``S.ist[I_STATUS]`` says why not."""
    t1 = S.fs[F_T] + D.coef[0]
    xref = S.fs[F_X0] + S.fs[F_SPEED] * t1
    if not _contact_geometry(D, S, W, xref):
        S.ist[I_STATUS] = STATUS_OFF_END
        return False
    _rhs(D, S)
    _base_solve(D, S, W)
    iters = _active_set(D, S, W)
    if iters < 0:
        S.ist[I_STATUS] = STATUS_NOCONV
        return False
    nsl = _update(D, S, W, t1, iters)
    if not _record(D, S, W, H, row, xref, nsl, iters):
        S.ist[I_STATUS] = STATUS_NONFINITE
        return False  # the step is recorded (the blown-up row is kept for the report)
    return True


# ---------------------------------------------------------------------------
# the run: subsystems, links, actuators
# ---------------------------------------------------------------------------
@njit(cache=True)
def _body_forces(s, Ds, Ss, A, L):
    """``fact`` of subsystem ``s`` for the coming step: fext, then actuators, then links, then reactions."""
    S = Ss[s]
    for i in range(S.fact.shape[0]):
        S.fact[i] = S.fext[i]
    for q in range(A.dof.shape[0]):
        if A.sys[q] == s:
            nd = A.nd[q]
            if nd > 0:
                delayed = A.buf[q, A.pos[q]]
                A.buf[q, A.pos[q]] = A.cmd[q]
                A.pos[q] = (A.pos[q] + 1) % nd
            else:
                delayed = A.cmd[q]
            A.f[q] += A.lag_a[q] * (delayed - A.f[q])
            S.fact[A.dof[q]] += A.f[q]
    for l in range(L.src.shape[0]):
        if L.dst[l] == s:
            Src = Ss[L.src[l]]
            y = L.src_w[l, 0] * Src.up[L.src_dof[l, 0]] + L.src_w[l, 1] * Src.up[L.src_dof[l, 1]]
            yd = L.src_w[l, 0] * Src.vp[L.src_dof[l, 0]] + L.src_w[l, 1] * Src.vp[L.src_dof[l, 1]]
            S.fact[L.dst_dof[l]] += L.k[l] * y + L.c[l] * yd
    for i in range(S.fact.shape[0]):
        if S.fcoup[i] != 0.0:
            S.fact[i] += S.fcoup[i]
            S.fcoup[i] = 0.0  # used; this step's reactions accumulate anew (_link_reactions)


@njit(cache=True)
def _link_reactions(s, Ss, L):
    """After subsystem ``s`` stepped: the reactions of its feedback links on their sources."""
    for l in range(L.src.shape[0]):
        if L.dst[l] == s and L.feedback[l] != 0:
            Src = Ss[L.src[l]]
            Dst = Ss[s]
            y = L.src_w[l, 0] * Src.up[L.src_dof[l, 0]] + L.src_w[l, 1] * Src.up[L.src_dof[l, 1]]
            yd = L.src_w[l, 0] * Src.vp[L.src_dof[l, 0]] + L.src_w[l, 1] * Src.vp[L.src_dof[l, 1]]
            f = L.k[l] * (Dst.up[L.dst_dof[l]] - y) + L.c[l] * (Dst.vp[L.dst_dof[l]] - yd)
            Src.fcoup[L.src_dof[l, 0]] += L.src_w[l, 0] * f
            Src.fcoup[L.src_dof[l, 1]] += L.src_w[l, 1] * f


@njit(cache=True)
def advance_run(Ds, Ss, Hs, A, L, n_steps, h_off):
    """Advance one run ``n_steps`` physics steps, recording step ``k`` at row ``h_off + k``.

    ``Ds, Ss, Hs``: tuples (one entry per subsystem, in stepping order) of
    :class:`KernelData`, :class:`KernelState`, :class:`Histories`; ``A``:
    :class:`Actuators`; ``L``: :class:`Links`. Returns the steps done (fewer only
    when a subsystem's ``ist[I_STATUS]`` is set)."""
    n_sys = len(Ds)
    if n_sys == 1:  # the common cases, with the bundles taken out of their containers once
        return _advance_single(Ds, Ss, Hs[0], A, L, n_steps, h_off)
    if n_sys == 2:
        return _advance_pair(Ds, Ss, Hs[0], Hs[1], A, L, n_steps, h_off)
    Ws = [workspace(Ds[s], Ss[s]) for s in range(n_sys)]
    for k in range(n_steps):
        row = h_off + k
        for s in range(n_sys):
            _body_forces(s, Ds, Ss, A, L)
            if not step_subsystem(Ds[s], Ss[s], Ws[s], Hs[s], row):
                # a blow-up of the last subsystem leaves a complete, recorded row (the one
                # reported); any other failure leaves step k undone
                if Ss[s].ist[I_STATUS] == STATUS_NONFINITE and s == n_sys - 1:
                    for q in range(A.dof.shape[0]):
                        A.hist[row, q] = A.f[q]
                    return k + 1
                return k
            _link_reactions(s, Ss, L)
        for q in range(A.dof.shape[0]):
            A.hist[row, q] = A.f[q]
    return n_steps


@njit(cache=True)
def _advance_single(Ds, Ss, H, A, L, n_steps, h_off):
    """:func:`advance_run` for a run of one subsystem (no links)."""
    D = Ds[0]
    S = Ss[0]
    W = workspace(D, S)
    n_a = A.dof.shape[0]
    for k in range(n_steps):
        row = h_off + k
        if n_a > 0:
            _body_forces(0, Ds, Ss, A, L)
        else:
            for i in range(S.fact.shape[0]):
                S.fact[i] = S.fext[i]
        if not step_subsystem(D, S, W, H, row):
            if S.ist[I_STATUS] == STATUS_NONFINITE:
                for q in range(n_a):
                    A.hist[row, q] = A.f[q]
                return k + 1
            return k
        for q in range(n_a):
            A.hist[row, q] = A.f[q]
    return n_steps


@njit(cache=True)
def _advance_pair(Ds, Ss, H0, H1, A, L, n_steps, h_off):
    """:func:`advance_run` for a run of two subsystems (CPVT: vehicle-track, then catenary)."""
    D0, D1 = Ds[0], Ds[1]
    S0, S1 = Ss[0], Ss[1]
    W0 = workspace(D0, S0)
    W1 = workspace(D1, S1)
    n_a = A.dof.shape[0]
    for k in range(n_steps):
        row = h_off + k
        _body_forces(0, Ds, Ss, A, L)
        if not step_subsystem(D0, S0, W0, H0, row):
            return k
        _link_reactions(0, Ss, L)
        _body_forces(1, Ds, Ss, A, L)
        if not step_subsystem(D1, S1, W1, H1, row):
            if S1.ist[I_STATUS] == STATUS_NONFINITE:
                for q in range(n_a):
                    A.hist[row, q] = A.f[q]
                return k + 1
            return k
        _link_reactions(1, Ss, L)
        for q in range(n_a):
            A.hist[row, q] = A.f[q]
    return n_steps


@njit(cache=True)
def advance_runs(runs, ctl):
    """Advance every run of the list ``runs`` (items ``(Ds, Ss, Hs, A, L)``, see
    :func:`advance_run`): run ``b`` by ``ctl[b, C_NSTEPS]`` steps from history row
    ``ctl[b, C_HOFF]``; the steps done go to ``ctl[b, C_DONE]``. Flush-to-zero is set
    around each run (see :mod:`cpvt_env.fpu`)."""
    for b in range(len(runs)):
        _advance_one(runs, ctl, b)


@njit(cache=True, parallel=True)
def advance_runs_parallel(runs, ctl):
    """:func:`advance_runs` with the runs spread over the cores (each run's arithmetic unchanged)."""
    for b in prange(len(runs)):
        _advance_one(runs, ctl, np.int64(b))  # prange's induction variable is unsigned


@njit(cache=True)
def _advance_one(runs, ctl, b):
    Ds, Ss, Hs, A, L = runs[b]
    old = get_mxcsr()  # per thread: the MXCSR register is not shared between threads
    set_mxcsr(old | FTZ_DAZ)
    ctl[b, C_DONE] = advance_run(Ds, Ss, Hs, A, L, ctl[b, C_NSTEPS], ctl[b, C_HOFF])
    set_mxcsr(old)


@njit(cache=True)
def new_run_list(run):
    """A typed list holding ``run`` (built in compiled code, so that its code is cached on disk:
    typed-list methods called from Python are compiled anew in every process)."""
    lst = List()
    lst.append(run)
    return lst


@njit(cache=True)
def append_run(lst, run):
    lst.append(run)


@njit(cache=True)
def set_run(lst, i, run):
    lst[i] = run


def check_run(Ds, Ss, Hs, A, L, rows: int | None = None) -> None:
    """Check every index and array extent the compiled driver will use (raises ``ValueError``):
    the kernel itself does no bounds checking. ``rows``: the history rows the run will
    write (default: the shortest history)."""
    n_sys = len(Ds)
    if not (len(Ss) == len(Hs) == n_sys >= 1):
        raise ValueError("a run needs one state and one history per subsystem")
    m = min(H.t.shape[0] for H in Hs)
    if rows is not None:
        if rows > m:
            raise ValueError(f"the run writes {rows} history rows but its histories hold {m}")
        m = rows
    for s, (D, S, H) in enumerate(zip(Ds, Ss, Hs)):
        p, n_c = S.up.shape[0], D.c_dof.shape[0]
        n, n_node, n_drop = S.u.shape[0], D.xn.shape[0], D.d_lo.shape[0]
        where = f"subsystem {s}: "
        if D.zs.shape != (n_node, 2) or D.ln_dof.shape != (n_node, 2) or n_node < 2:
            raise ValueError(where + "contact-line node positions, surface profile and DOF map do not match")
        if np.any((D.ln_dof < 0) | (D.ln_dof >= n)):
            raise ValueError(where + "contact-line DOF outside the beam DOFs")
        ptr = D.ln_ptr
        n_line = ptr.shape[0] - 1
        if n_line < 1 or ptr[0] != 0 or ptr[-1] != n_node or np.any(np.diff(ptr) < 2):
            raise ValueError(where + "contact lines must partition the nodes, two nodes at least each")
        for l in range(n_line):
            if np.any(np.diff(D.xn[ptr[l]:ptr[l + 1]]) <= 0.0):
                raise ValueError(where + f"contact line {l}: node positions must increase")
        for name, a in (("c_line", D.c_line), ("c_opt", D.c_opt)):
            if a.shape != (n_c,):
                raise ValueError(where + f"{name} does not match the {n_c} contacts")
        if np.any((D.c_line < 0) | (D.c_line >= n_line)):
            raise ValueError(where + "contact on a line that does not exist")
        for name, a, size in (("v", S.v, n), ("a", S.a, n), ("r", S.r, n), ("x1", S.x1, n + 2 * BW),
                              ("x2", S.x2, n + 2 * BW), ("anew", S.anew, n + BW)):
            if a.shape != (size,):
                raise ValueError(where + f"state array {name} has shape {a.shape}, expected ({size},)")
        bwk = D.Lrow.shape[0] - 1
        if bwk not in (5, 7):
            raise ValueError(where + f"band storage of half bandwidth {bwk}: the kernel has 5 and 7")
        for name, a, cols in (("MU", D.MU, BW + n), ("KU", D.KU, BW + n), ("Lrow", D.Lrow, n), ("Lcol", D.Lcol, n)):
            if a.shape != (bwk + 1, cols):
                raise ValueError(where + f"{name} has shape {a.shape}, expected ({bwk + 1}, {cols})")
        seg = D.seg
        if seg.ndim != 2 or seg.shape[1] != 3 or seg.shape[0] < 1 or seg[0, 0] != 0 or seg[-1, 1] != n \
                or np.any(seg[1:, 0] != seg[:-1, 1]) or np.any(seg[:, 1] <= seg[:, 0]) \
                or np.any((seg[:, 2] != 5) & (seg[:, 2] != 7)) or np.any(seg[:, 2] > bwk):
            raise ValueError(where + "band segments must partition the rows, with bands 5 or 7 within the storage")
        if bwk > 5:
            narrow = np.zeros(n, bool)
            for g0, g1, band in seg:
                narrow[g0:g1] = band == 5
            wide = np.vstack([X[6:, narrow] for X in (D.MU[:, BW:], D.KU[:, BW:], D.Lrow, D.Lcol)])
            if np.any(wide != 0.0):
                raise ValueError(where + "a band-5 segment holds rows with diagonals beyond 5")
        for name, a in (("MU", D.MU), ("KU", D.KU)):  # the matvecs read row i's lower entries as XU[d, BW+i-d]
            if np.any(a[:, :BW] != 0.0) or any(np.any(a[d, BW + n - d:] != 0.0) for d in range(1, bwk + 1)):
                raise ValueError(where + f"{name}: the padding columns and the last d columns of diagonal d "
                                         "must be zero")
        if D.Dinv.shape != (n,):
            raise ValueError(where + "Dinv does not match the beam DOFs")
        for name, a in (("vp", S.vp), ("ap", S.ap), ("apnew", S.apnew), ("fconst", S.fconst), ("fext", S.fext),
                        ("fcoup", S.fcoup), ("fact", S.fact), ("fact_prev", S.fact_prev)):
            if a.shape != (p,):
                raise ValueError(where + f"body array {name} does not match the {p} body DOFs")
        for name, a in (("Mp", D.Mp), ("Cp", D.Cp), ("Kp", D.Kp), ("Apinv", D.Apinv)):
            if a.shape != (p, p):
                raise ValueError(where + f"{name} does not match the {p} body DOFs")
        if np.any((D.c_dof < 0) | (D.c_dof >= p)):
            raise ValueError(where + "contact body DOF outside the body")
        for name, a in (("c_off", D.c_off), ("c_sign", D.c_sign), ("c_k", D.c_k), ("c_elem", S.c_elem),
                        ("c_pelem", S.c_pelem), ("c_lam", S.c_lam)):
            if a.shape != (n_c,):
                raise ValueError(where + f"{name} does not match the {n_c} contacts")
        if S.c_N.shape != (n_c, 4):
            raise ValueError(where + "contact shape weights must be (contacts, 4)")
        for c in range(n_c):
            lo, hi = ptr[D.c_line[c]], ptr[D.c_line[c] + 1] - 2
            if not (lo <= S.c_elem[c] <= hi and lo <= S.c_pelem[c] <= hi):
                raise ValueError(where + f"contact {c}: element outside its contact line")
        Lw = D.Zc.shape[2]
        if D.Zc.shape[:2] != (n_node, 2) or D.Zc_start.shape != (n_node,) \
                or np.any((D.Zc_start < 0) | (D.Zc_start + Lw > n)):
            raise ValueError(where + "inverse windows of the contact wire outside the beam DOFs")
        for name, a in (("d_up", D.d_up), ("d_delta0", D.d_delta0), ("d_dk", D.d_dk), ("Zd_start", D.Zd_start),
                        ("c_prev", S.c_prev), ("slack", S.slack)):
            if a.shape != (n_drop,):
                raise ValueError(where + f"{name} does not match the {n_drop} bars")
        if np.any((D.d_lo < 0) | (D.d_lo >= n)) or np.any((D.d_up < 0) | (D.d_up >= n)):
            raise ValueError(where + "bar DOF outside the beam DOFs")
        if n_drop and (D.Zd.shape[0] != n_drop or np.any((D.Zd_start < 0) | (D.Zd_start + D.Zd.shape[1] > n))):
            raise ValueError(where + "inverse windows of the bars outside the beam DOFs")
        if np.any((D.rec_dofs < 0) | (D.rec_dofs >= n)):
            raise ValueError(where + "recorded DOF outside the beam DOFs")
        if D.dp_c.shape != D.dp_dof.shape or D.dp_dof.ndim != 1 or np.any((D.dp_dof < 0) | (D.dp_dof >= n)) \
                or not np.all(np.isfinite(D.dp_c)) or np.any(D.dp_c < 0.0):
            raise ValueError(where + "dashpots: one finite coefficient >= 0 per DOF, each DOF inside the beam DOFs")
        if np.any(S.anew[n:] != 0.0) or np.any(S.x1[:BW] != 0.0) or np.any(S.x1[BW + n:] != 0.0) \
                or np.any(S.x2[:BW] != 0.0) or np.any(S.x2[BW + n:] != 0.0):
            raise ValueError(where + "the padding of anew, x1 or x2 must be zero (the band sweeps read it)")
        if D.coef.shape != (7,):
            raise ValueError(where + "coef must hold the 7 integration coefficients")
        if S.fs.shape[0] < 3 or S.ist.shape[0] < 8:
            raise ValueError(where + "state counters too short")
        for name, a, tail in (("t", H.t, ()), ("x", H.x, ()), ("lam", H.lam, (n_c,)), ("y", H.y, (p,)),
                              ("w", H.w, (n_c,)), ("rec", H.rec, D.rec_dofs.shape), ("slack", H.slack, ()),
                              ("iters", H.iters, ())):
            if a.shape[0] < m or a.shape[1:] != tail:
                raise ValueError(where + f"history {name} has shape {a.shape}, expected ({m}, ...{tail})")
    n_a = A.dof.shape[0]
    for name, a in (("sys", A.sys), ("nd", A.nd), ("pos", A.pos), ("lag_a", A.lag_a), ("cmd", A.cmd), ("f", A.f)):
        if a.shape != (n_a,):
            raise ValueError(f"actuator array {name} does not match the {n_a} actuators")
    if np.any((A.sys < 0) | (A.sys >= n_sys)):
        raise ValueError(f"actuator subsystem outside 0..{n_sys - 1}")
    for q in range(n_a):
        p = Ss[int(A.sys[q])].up.shape[0]
        if not 0 <= int(A.dof[q]) < p:
            raise ValueError(f"actuator {q} acts on body DOF {int(A.dof[q])}, outside 0..{p - 1}")
        if not (0 <= int(A.nd[q]) <= A.buf.shape[1] and 0 <= int(A.pos[q]) < max(int(A.nd[q]), 1)):
            raise ValueError(f"actuator {q}: delay line index outside its buffer")
    if A.buf.shape[0] != n_a or A.hist.shape[1:] != (n_a,) or A.hist.shape[0] < m:
        raise ValueError("actuator history does not match the run")
    for name, a in (("dst", L.dst), ("dst_dof", L.dst_dof), ("k", L.k), ("c", L.c), ("feedback", L.feedback)):
        if a.shape != L.src.shape:
            raise ValueError(f"link array {name} does not match the {L.src.shape[0]} links")
    if L.src_dof.shape != (L.src.shape[0], 2) or L.src_w.shape != (L.src.shape[0], 2):
        raise ValueError("link source arrays must be (links, 2)")
    for l in range(L.src.shape[0]):
        s, d = int(L.src[l]), int(L.dst[l])
        if not 0 <= s < d < n_sys:
            raise ValueError(f"link {l}: source {s} must be an earlier subsystem than its destination {d}")
        ps, pd = Ss[s].up.shape[0], Ss[d].up.shape[0]
        if np.any((L.src_dof[l] < 0) | (L.src_dof[l] >= ps)) or not 0 <= int(L.dst_dof[l]) < pd:
            raise ValueError(f"link {l}: DOF outside its body")
