"""Finite-element model of a catenary (contact wire, messenger and optional stitch
wires): mesh, assembly over element DOF maps and static shape finding.

Model (planar, vertical plane):

* the contact wire, the messenger and every stitch (Y) wire are tensioned
  Euler–Bernoulli beams on one grid of nodes along ``x`` (m); every support,
  dropper, stitch clamp and stitch dropper lies on a node. The contact wire and
  the messenger run over the whole layout (first to last support), a stitch wire
  from its first clamp to its second;
* DOFs are numbered node by node along ``x``; at a node: contact wire
  ``(w, theta)``, messenger ``(w, theta)``, then the stitch wire ``(w, theta)``
  where one passes. A stitch wire's end nodes (its clamps on the messenger)
  share the messenger's ``w`` DOF (a pin joint) and have their own ``theta``; at
  a stitch's *first* clamp the messenger's two DOFs are taken in the order
  ``(theta, w)``, so that the shared ``w`` sits next to the stitch ``theta`` it
  couples with. Half bandwidth: 5 without stitches (the classic layout is
  exactly ``[w_c, theta_c, w_m, theta_m]`` at DOFs ``4k .. 4k+3``), 7 in
  stitched regions;
* droppers (messenger -> contact wire) and stitch droppers (stitch wire ->
  contact wire) are vertical bars (stiffness ``k_t`` in tension, ``k_c`` in
  compression) with clamp masses at both ends and half the dropper mass lumped
  at each clamp;
* at each interior support the messenger sits on a spring (the support) and the
  contact wire on a spring (the steady arm, stiffness scaled per support), each
  with a lumped mass;
* the contact wire and the messenger are pinned (``w`` fixed) at the first and
  the last support (the anchors).

The dynamic model is linearised about the static equilibrium under gravity:
the unknowns are displacements from that equilibrium, gravity and all static
pre-loads cancel, and the only nonlinearities left are slack droppers and the
unilateral pantograph contact.

Static shape finding: the design contact-wire heights of the layout
(:class:`~cpvt_env.layout.CatenaryLayout`, relative to the nominal working
height) are imposed at every dropper and stitch dropper; the bar forces that
realise them follow from a small linear solve (unknowns: all bar forces). The
supports' design heights are prescribed static displacements: the messenger at
every support (anchors included) at ``support_height_m`` relative to its own
nominal height (working height + encumbrance; assumption: constant
encumbrance), the contact wire at the anchors at ``support_height_m`` and at an
interior support too with ``steady_arm.static_load: carried`` (the steady arm
holds it there and carries the reaction; with ``none`` the steady arm is
unloaded in the static state and the contact wire hangs where the droppers put
it). The messenger and stitch shapes follow from the bar forces; a bar's length
is the difference of the two heights plus the encumbrance (the stitch wire's
heights are in the messenger's frame: it is clamped to the messenger).

Static shapes stored on :class:`Catenary`: ``z_static`` (n_dof,) the whole
static displacement vector (contact-wire heights relative to the working
height, messenger and stitch heights relative to the messenger's nominal
height, slopes); ``z_contact`` and ``z_messenger`` (n_node, 2) its contact-wire
and messenger (height, slope) per grid node; ``z_stitch[k]`` (n_k, 2) those of
stitch ``k`` at its nodes ``stitch_nodes[k]``.

Classic catenary configs become a layout through :func:`layout_from_config`;
:func:`build_catenary` is :func:`build_catenary_layout` of that layout.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .assembly import BeamWire, assemble_beams, beam_gravity, grid, merge_breaks, nodes_of
from .errors import ConfigError
from .fem import bandwidth
from .layout import CatenaryLayout, Stitch
from .structure import BeamStructure

G = 9.81  # m/s², standard gravity (assumption: 9.81 as in EN 50318 practice)


@dataclass
class Catenary(BeamStructure):
    """Assembled catenary (contact wire = the contact line, messenger, stitch wires; bars = droppers).

    ``z_contact`` is the static contact-wire height (m, relative to the nominal
    working height) and slope; ``support_nodes`` are all span supports;
    ``dropper_nodes`` the contact-wire node of every bar (messenger and stitch
    droppers, ordered along ``x``). Static shapes: see the module docstring.
    """

    dropper_length: np.ndarray = None  # (n_drop,) static length, m
    z_messenger: np.ndarray = None  # (n_node, 2) static messenger height (m, relative to its nominal height) and slope
    steady_arm_force0: np.ndarray = None  # (n_sup,) static vertical force of the steady arms on the contact wire, N
    layout: CatenaryLayout = None  # the layout it was built from
    z_static: np.ndarray = None  # (n_dof,) static displacement vector (heights as in the module docstring)
    messenger_dofs: np.ndarray = None  # (n_node, 2) w, theta DOF of the messenger at each node
    stitch_nodes: list = field(default_factory=list)  # per stitch: (n_k,) grid nodes, clamps included
    stitch_dofs: list = field(default_factory=list)  # per stitch: (n_k, 2) w, theta DOFs (clamp w = messenger w)
    z_stitch: list = field(default_factory=list)  # per stitch: (n_k, 2) static height (messenger frame) and slope
    bar_wire: np.ndarray = None  # (n_drop,) int: 0 = messenger dropper, k + 1 = dropper of stitch k
    wires: list = field(default_factory=list)  # the BeamWire of every wire (contact, messenger, stitches)
    anchor_coupling: sp.csc_matrix = None  # (n_dof, n_fixed) columns of the unpinned K at fixed_dofs (fixed rows zero)

    def span_bounds(self, first: int, last: int) -> tuple[float, float]:
        """x range (m) of spans ``first..last`` (1-based, inclusive)."""
        starts = self.layout.supports_m
        return float(starts[first - 1]), float(starts[last])

    @property
    def n_span(self) -> int:
        return len(self.layout.supports_m) - 1


# ---------------------------------------------------------------------------
# classic configs -> layout
# ---------------------------------------------------------------------------
def span_layout(cfg: dict) -> tuple[np.ndarray, np.ndarray]:
    """Support positions (n_span + 1,) and absolute dropper positions (n_span, n_per_span), m.

    Uniform spans unless the optional ``irregular_spans`` section gives per-span
    lengths and per-dropper shifts (spans that are not identical).
    """
    n_span = cfg["spans"]["number"]
    local = np.array(cfg["droppers"]["positions_m"])
    irr = cfg.get("irregular_spans") or {}
    lengths = np.array(irr.get("span_lengths_m") or [cfg["spans"]["length_m"]] * n_span, dtype=float)
    starts = np.concatenate([[0.0], np.cumsum(lengths)])
    scale = lengths / cfg["spans"]["length_m"]  # dropper layout stretched with its span
    drops = starts[:-1, None] + local[None, :] * scale[:, None]
    shifts = irr.get("dropper_shifts_m")
    if shifts:
        drops = drops + np.array(shifts, dtype=float).reshape(n_span, len(local))
    return starts, drops


def design_presag(cfg: dict, x: np.ndarray) -> np.ndarray:
    """Designed contact-wire height (m, relative to the supports): a parabola
    per span with ``presag_mm`` at mid-span (negative = below the supports)."""
    starts, _ = span_layout(cfg)
    x = np.asarray(x, dtype=float)
    k = np.clip(np.searchsorted(starts, x, side="right") - 1, 0, len(starts) - 2)
    xi = (x - starts[k]) / (starts[k + 1] - starts[k])
    return -cfg["presag_mm"] * 1e-3 * 4.0 * xi * (1.0 - xi)


def layout_from_config(cfg: dict) -> CatenaryLayout:
    """The :class:`CatenaryLayout` of a classic catenary config: ``spans`` (with the
    optional ``irregular_spans``), ``droppers.positions_m`` per span, the parabolic
    ``presag_mm`` as design heights, supports at the nominal height, and with a
    ``stitch_wire`` section a stitch wire centred on every interior support
    (clamps ``length_m / 2`` either side, stitch droppers at ``dropper_offsets_m``
    either side). At the two anchors, where there is no stitch wire, the
    droppers a stitch would carry hang from the messenger at the same offsets
    (assumption: the anchor spans keep the stitched spans' dropper layout)."""
    starts, drops = span_layout(cfg)
    n_sup = len(starts)
    irr = cfg.get("irregular_spans") or {}
    sa_scale = np.array(irr.get("steady_arm_scales") or [1.0] * n_sup, dtype=float)
    drops_m = drops.ravel()
    stitches = []
    st = cfg.get("stitch_wire")
    if st:
        offs = np.array(st["dropper_offsets_m"], dtype=float)
        half = 0.5 * st["length_m"]
        for i in range(1, n_sup - 1):
            s = starts[i]
            pos = np.concatenate([s - offs[::-1], s + offs])
            stitches.append(Stitch(support=i, start_m=float(s - half), end_m=float(s + half), droppers_m=pos,
                                   dropper_height_m=design_presag(cfg, pos), tension_N=float(st["tension_N"])))
        drops_m = np.sort(np.concatenate([drops_m, starts[0] + offs, starts[-1] - offs[::-1]]))
    params = {k: copy.deepcopy(v) for k, v in cfg.items() if not k.startswith("_")}
    return CatenaryLayout(
        name=cfg.get("name", "catenary"), source=cfg.get("_source", "catenary config"), params=params,
        supports_m=starts, support_height_m=np.zeros(n_sup), steady_arm_scale=sa_scale,
        droppers_m=drops_m, dropper_height_m=design_presag(cfg, drops_m),
        contact_tension_N=float(cfg["contact_wire"]["tension_N"]),
        messenger_tension_N=float(cfg["messenger_wire"]["tension_N"]), stitches=stitches,
    )


def without_stitch(layout: CatenaryLayout) -> CatenaryLayout:
    """The same layout with its stitch wires removed: each stitch dropper becomes a
    messenger dropper at the same position and design height."""
    if not layout.stitches:
        return layout
    pos = np.concatenate([layout.droppers_m] + [s.droppers_m for s in layout.stitches])
    hgt = np.concatenate([layout.dropper_height_m] + [s.dropper_height_m for s in layout.stitches])
    order = np.argsort(pos, kind="stable")
    params = {k: v for k, v in layout.params.items() if k != "stitch_wire"}
    return replace(layout, name=f"{layout.name} (without stitch)", params=params, droppers_m=pos[order],
                   dropper_height_m=hgt[order], stitches=[])


# ---------------------------------------------------------------------------
# layout -> FE model
# ---------------------------------------------------------------------------
def _check_layout(layout: CatenaryLayout) -> None:
    """One-line ConfigErrors for a layout the builder cannot mesh."""
    src = layout.source
    sup = np.asarray(layout.supports_m, dtype=float)
    n_sup = len(sup)
    if n_sup < 2 or np.any(np.diff(sup) <= 0):
        raise ConfigError(f"{src}: the layout needs at least 2 supports in increasing order")
    for name, arr, want in (("support_height_m", layout.support_height_m, n_sup),
                            ("steady_arm_scale", layout.steady_arm_scale, n_sup),
                            ("dropper_height_m", layout.dropper_height_m, len(layout.droppers_m))):
        if len(arr) != want:
            raise ConfigError(f"{src}: layout {name} has {len(arr)} values, needs {want}")
    d = np.asarray(layout.droppers_m, dtype=float)
    if len(d) and (np.any(np.diff(d) <= 0) or d[0] <= sup[0] or d[-1] >= sup[-1] or np.any(np.isin(d, sup))):
        raise ConfigError(f"{src}: the layout's droppers must increase and lie strictly inside spans")
    prev_end = -np.inf
    for k, s in enumerate(layout.stitches):
        i = s.support
        if not 0 < i < n_sup - 1:
            raise ConfigError(f"{src}: stitch {k}: support {i} is not an interior support")
        if not sup[i - 1] < s.start_m < sup[i] < s.end_m < sup[i + 1]:
            raise ConfigError(f"{src}: stitch {k} ({s.start_m:g}..{s.end_m:g} m) must lie within the two spans "
                              f"at support {i} ({sup[i]:g} m)")
        if s.start_m <= prev_end:
            raise ConfigError(f"{src}: stitch {k} ({s.start_m:g}..{s.end_m:g} m) overlaps the stitch before it")
        prev_end = s.end_m
        sd = np.asarray(s.droppers_m, dtype=float)
        if len(sd) == 0 or len(s.dropper_height_m) != len(sd):
            raise ConfigError(f"{src}: stitch {k} needs at least one stitch dropper, with one design height each")
        if np.any(np.diff(sd) <= 0) or sd[0] <= s.start_m or sd[-1] >= s.end_m or np.any(np.isin(sd, sup)):
            raise ConfigError(f"{src}: stitch {k}: its droppers must increase and lie strictly between its clamps, "
                              f"off the support")
        if np.any(np.isin(sd, d)):
            raise ConfigError(f"{src}: stitch {k}: a stitch dropper coincides with a messenger dropper")
        if not s.tension_N > 0:
            raise ConfigError(f"{src}: stitch {k}: tension_N must be > 0, got {s.tension_N:g}")
    if layout.stitches and not layout.params.get("stitch_wire"):
        raise ConfigError(f"{src}: the layout has stitch wires but params has no stitch_wire section")


def _number_dofs(n_node: int, st_first: np.ndarray, st_last: np.ndarray):
    """Node-by-node DOF numbering: contact (w, theta), messenger (w, theta; (theta, w)
    at a stitch's first clamp), stitch (w, theta; theta only at a clamp, whose w is
    the messenger's). Returns ``(cw (n_node, 2), mw (n_node, 2), [stitch (n_k, 2)], n_dof)``."""
    cw = np.zeros((n_node, 2), dtype=np.int64)
    mw = np.zeros((n_node, 2), dtype=np.int64)
    st = [np.zeros((b - a + 1, 2), dtype=np.int64) for a, b in zip(st_first, st_last)]
    starts_at = {int(a): k for k, a in enumerate(st_first)}
    n = 0
    for k in range(n_node):
        cw[k] = n, n + 1
        mw[k] = (n + 3, n + 2) if k in starts_at else (n + 2, n + 3)
        n += 4
        for j, (a, b) in enumerate(zip(st_first, st_last)):
            if a <= k <= b:
                if k == a or k == b:
                    st[j][k - a] = mw[k, 0], n
                    n += 1
                else:
                    st[j][k - a] = n, n + 1
                    n += 2
    return cw, mw, st, n


def _solve_with_fixed(K: sp.spmatrix, f: np.ndarray, fixed: np.ndarray, values: np.ndarray | None = None) -> np.ndarray:
    """Solve ``K u = f`` with ``u[fixed] = values`` (0 without ``values``; several
    right-hand sides allowed, ``values`` then shaped like ``f[fixed]``)."""
    n = K.shape[0]
    free = np.setdiff1d(np.arange(n), fixed)
    Kc = sp.csc_matrix(K)
    Kf = Kc[free][:, free]
    lu = spla.splu(Kf)
    u = np.zeros(f.shape)
    rhs = f[free]
    if values is not None and np.any(values != 0.0):
        rhs = rhs - Kc[free][:, fixed] @ values
        u[fixed] = values
    u[free] = lu.solve(rhs)
    return u


def _loads(p: dict, x: np.ndarray, wires: list[BeamWire], bar_dofs: np.ndarray, clamp_dofs: np.ndarray,
           n_dof: int) -> np.ndarray:
    """Static gravity load vector (n_dof,), N (positive up): wires, bar clamps, stitch clamps."""
    f = beam_gravity(x, wires, n_dof, G)
    dr = p["droppers"]
    np.subtract.at(f, bar_dofs[:, 0], (dr["clamp_mass_contact_kg"] + 0.5 * dr["mass_kg"]) * G)
    np.subtract.at(f, bar_dofs[:, 1], (dr["clamp_mass_messenger_kg"] + 0.5 * dr["mass_kg"]) * G)
    if len(clamp_dofs):
        np.subtract.at(f, clamp_dofs, p["stitch_wire"].get("clamp_mass_kg", 0.0) * G)
    return f


def build_catenary_layout(layout: CatenaryLayout, element_length: float) -> Catenary:
    """Mesh, assemble and shape-find the catenary of ``layout`` (elements <= ``element_length`` m)."""
    _check_layout(layout)
    p, src = layout.params, layout.source
    sup_m = np.asarray(layout.supports_m, dtype=float)
    stitches = layout.stitches
    # ---------------- mesh: one grid of break points ------------------------
    pts = [sup_m, np.asarray(layout.droppers_m, dtype=float)]
    pts += [np.array([s.start_m, s.end_m]) for s in stitches] + [np.asarray(s.droppers_m, float) for s in stitches]
    x = grid(merge_breaks(np.concatenate(pts)), element_length)
    n_node = len(x)
    supports = nodes_of(x, sup_m)
    m_nodes = nodes_of(x, layout.droppers_m)
    st_first = nodes_of(x, [s.start_m for s in stitches]) if stitches else np.zeros(0, np.int64)
    st_last = nodes_of(x, [s.end_m for s in stitches]) if stitches else np.zeros(0, np.int64)
    for k in range(1, len(stitches)):
        if st_first[k] <= st_last[k - 1]:
            raise ConfigError(f"{src}: stitch {k} starts on or before the node where stitch {k - 1} ends")
    cw_dofs, mw_dofs, st_dofs, n_dof = _number_dofs(n_node, st_first, st_last)

    # ---------------- wires and bars ----------------------------------------
    cwp, mwp = p["contact_wire"], p["messenger_wire"]
    wires = [BeamWire("contact_wire", 0, cw_dofs, cwp["mass_per_length_kg_per_m"], cwp["bending_stiffness_Nm2"],
                      layout.contact_tension_N),
             BeamWire("messenger_wire", 0, mw_dofs, mwp["mass_per_length_kg_per_m"], mwp["bending_stiffness_Nm2"],
                      layout.messenger_tension_N)]
    bar_x = [np.asarray(layout.droppers_m, dtype=float)]
    bar_lo, bar_up, bar_h = [cw_dofs[m_nodes, 0]], [mw_dofs[m_nodes, 0]], [np.asarray(layout.dropper_height_m, float)]
    bar_w = [np.zeros(len(m_nodes), dtype=np.int64)]
    for k, s in enumerate(stitches):
        sw = p["stitch_wire"]
        wires.append(BeamWire(f"stitch_wire_{k}", int(st_first[k]), st_dofs[k], sw["mass_per_length_kg_per_m"],
                              sw["bending_stiffness_Nm2"], s.tension_N))
        sn = nodes_of(x, s.droppers_m)
        bar_x.append(np.asarray(s.droppers_m, dtype=float))
        bar_lo.append(cw_dofs[sn, 0])
        bar_up.append(st_dofs[k][sn - st_first[k], 0])
        bar_h.append(np.asarray(s.dropper_height_m, dtype=float))
        bar_w.append(np.full(len(sn), k + 1, dtype=np.int64))
    order = np.argsort(np.concatenate(bar_x), kind="stable")
    bar_pos = np.concatenate(bar_x)[order]
    bar_dofs = np.column_stack([np.concatenate(bar_lo)[order], np.concatenate(bar_up)[order]])
    target = np.concatenate(bar_h)[order]
    bar_wire = np.concatenate(bar_w)[order]
    drop_nodes = nodes_of(x, bar_pos) if len(bar_pos) else np.zeros(0, np.int64)
    n_drop = len(bar_pos)
    clamp_dofs = np.array([mw_dofs[n, 0] for a, b in zip(st_first, st_last) for n in (a, b)], dtype=np.int64)
    dr, sa, ms = p["droppers"], p["steady_arm"], p["messenger_support"]
    ends = np.array([supports[0], supports[-1]])
    interior = supports[1:-1]
    anchors = np.concatenate([cw_dofs[ends, 0], mw_dofs[ends, 0]])
    h_sup = np.asarray(layout.support_height_m, dtype=float)

    def bar_name(j):
        kind = "messenger dropper" if bar_wire[j] == 0 else f"stitch dropper (stitch {bar_wire[j] - 1})"
        return f"dropper {j} ({kind} at x = {bar_pos[j]:g} m)"

    # ---------------- static shape finding (bars as unknown forces) ---------
    r, c, kv, mv = assemble_beams(x, wires)
    K_wires = sp.csr_matrix((kv, (r, c)), shape=(n_dof, n_dof))
    f_g = _loads(p, x, wires, bar_dofs, clamp_dofs, n_dof)
    fixed_list = [cw_dofs[ends, 0], mw_dofs[ends, 0], mw_dofs[interior, 0]]
    value_list = [h_sup[[0, -1]], h_sup[[0, -1]], h_sup[1:-1]]
    if sa["static_load"] == "carried":
        fixed_list.append(cw_dofs[interior, 0])
        value_list.append(h_sup[1:-1])
    fixed_all, values_all = np.concatenate(fixed_list), np.concatenate(value_list)
    srt = np.argsort(fixed_all, kind="stable")
    fixed_static, fixed_values = fixed_all[srt], values_all[srt]
    # unit bar force pairs: +1 up on the contact wire, -1 on the upper wire
    B = np.zeros((n_dof, n_drop))
    B[bar_dofs[:, 0], np.arange(n_drop)] = 1.0
    B[bar_dofs[:, 1], np.arange(n_drop)] = -1.0
    rhs = np.column_stack([f_g, B])
    values = np.zeros((len(fixed_static), rhs.shape[1]))
    values[:, 0] = fixed_values
    sol = _solve_with_fixed(K_wires, rhs, fixed_static, values)
    u_g, U_B = sol[:, 0], sol[:, 1:]
    lo_rows = bar_dofs[:, 0]
    tension0 = np.linalg.solve(U_B[lo_rows, :], target - u_g[lo_rows]) if n_drop else np.zeros(0)
    z = u_g + U_B @ tension0
    if np.any(tension0 <= 0.0):
        j = int(np.argmin(tension0))
        raise ConfigError(
            f"{src}: shape finding needs a compressive force in {bar_name(j)} ({tension0[j]:.1f} N); "
            f"the design heights/dropper layout cannot be held by droppers"
        )
    H = p["encumbrance_m"]
    lengths = H + z[bar_dofs[:, 1]] - z[bar_dofs[:, 0]]
    if np.any(lengths <= 0.0):
        j = int(np.argmin(lengths))
        raise ConfigError(
            f"{src}: encumbrance_m = {H:g} m is too small: {bar_name(j)} would have length {lengths[j]:.3f} m"
        )
    z_c = z[cw_dofs]
    z_m = z[mw_dofs]
    # reactions: static force the steady arms exert on the contact wire
    resid = K_wires @ z - f_g - B @ tension0  # = reaction forces at fixed DOFs
    steady0 = np.zeros(len(supports))
    if sa["static_load"] == "carried":
        steady0[1:-1] = resid[cw_dofs[interior, 0]]

    # ---------------- dynamic matrices (linearised about that state) ---------
    rr, cc, kk, mm = [r], [c], [kv], [mv]

    def add(i, j, kval, mval=0.0):
        i = np.atleast_1d(i)
        rr.append(i); cc.append(np.atleast_1d(j))
        kk.append(np.broadcast_to(kval, i.shape)); mm.append(np.broadcast_to(mval, i.shape))
    kt = np.full(n_drop, dr["stiffness_tension_N_per_m"])
    kc = np.full(n_drop, dr["stiffness_compression_N_per_m"])
    lo, up = bar_dofs[:, 0], bar_dofs[:, 1]
    add(lo, lo, kt); add(up, up, kt); add(lo, up, -kt); add(up, lo, -kt)
    add(lo, lo, 0.0, dr["clamp_mass_contact_kg"] + 0.5 * dr["mass_kg"])
    add(up, up, 0.0, dr["clamp_mass_messenger_kg"] + 0.5 * dr["mass_kg"])
    sa_scale = np.asarray(layout.steady_arm_scale, dtype=float)
    add(cw_dofs[interior, 0], cw_dofs[interior, 0], sa["stiffness_N_per_m"] * sa_scale[1:-1], sa["mass_kg"])
    add(mw_dofs[interior, 0], mw_dofs[interior, 0], ms["stiffness_N_per_m"], ms["mass_kg"])
    if len(clamp_dofs):
        add(clamp_dofs, clamp_dofs, 0.0, p["stitch_wire"].get("clamp_mass_kg", 0.0))
    R, Cc = np.concatenate(rr), np.concatenate(cc)
    K_full = sp.csr_matrix((np.concatenate(kk), (R, Cc)), shape=(n_dof, n_dof))
    M = sp.csr_matrix((np.concatenate(mm), (R, Cc)), shape=(n_dof, n_dof))
    keep = np.ones(n_dof)
    keep[anchors] = 0.0
    anchor_coupling = (sp.diags(keep) @ K_full.tocsc()[:, anchors]).tocsc()
    K, M = _pin(K_full, anchors), _pin(M, anchors)
    dmp = p["damping"]
    alpha, beta = dmp["mass_coefficient_per_s"], dmp["stiffness_coefficient_s"]
    C = (alpha * M + beta * K).tocsr()
    C = _pin(C, anchors, diag=0.0)

    z_st = [z[d] for d in st_dofs]
    stitch_nodes = [np.arange(a, b + 1) for a, b in zip(st_first, st_last)]
    info = {
        "n_node": n_node,
        "n_dof": n_dof,
        "n_dropper": n_drop,
        "element_length_max_m": float(np.diff(x).max()),
        "element_length_min_m": float(np.diff(x).min()),
        "dropper_length_min_m": float(lengths.min()) if n_drop else float("nan"),
        "dropper_tension_min_N": float(tension0.min()) if n_drop else float("nan"),
        "dropper_tension_max_N": float(tension0.max()) if n_drop else float("nan"),
        "messenger_sag_max_m": float(-z_m[:, 0].min()),
        "bandwidth": bandwidth(K_full),
        "n_stitch": len(stitches),
        "n_stitch_dropper": int(np.count_nonzero(bar_wire)),
        "n_messenger_dropper": int(np.count_nonzero(bar_wire == 0)),
    }
    if stitches:
        # largest sag of a stitch wire below its clamps' messenger (m)
        info["stitch_sag_max_m"] = float(max(np.max(z[mw_dofs[nodes, 0]] - zs[:, 0])
                                             for nodes, zs in zip(stitch_nodes, z_st)))
        info["stitch_dropper_tension_min_N"] = float(tension0[bar_wire > 0].min())
    return Catenary(
        config=p if "_source" in p else {**p, "_source": src}, x=x, M=M, K=K, C=C, rayleigh=(alpha, beta),
        fixed_dofs=anchors, support_nodes=supports, dropper_nodes=drop_nodes, dropper_k_tension=kt,
        dropper_k_compression=kc, dropper_tension0=tension0, dropper_length=lengths, z_contact=z_c,
        z_messenger=z_m, steady_arm_force0=steady0, info=info, line_dofs=cw_dofs, bar_dofs=bar_dofs,
        rec_dofs=cw_dofs[supports, 0], layout=layout, z_static=z, messenger_dofs=mw_dofs,
        stitch_nodes=stitch_nodes, stitch_dofs=st_dofs, z_stitch=z_st,
        bar_wire=bar_wire, wires=wires, anchor_coupling=anchor_coupling,
    )


def build_mesh(cfg: dict, element_length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid nodes of a classic config's catenary: ``(x (n_node,), support_nodes (n_span+1,),
    dropper_nodes (n_drop,))`` (every bar's contact-wire node, ordered along ``x``).
    Each interval between break points is split into equal elements no longer than
    ``element_length`` (m): the grid :func:`build_catenary` meshes.

    Without a stitch wire the break points are taken span by span as listed (the
    rule :func:`cpvt_env.sanity.mesh_counts` reproduces, also for an unchecked
    config whose droppers leave their span); for a checked config that is the
    sorted list the layout builder uses."""
    layout = layout_from_config(cfg)
    if layout.stitches:
        pts = [layout.supports_m, layout.droppers_m]
        pts += [np.array([s.start_m, s.end_m]) for s in layout.stitches] + [s.droppers_m for s in layout.stitches]
        breaks = merge_breaks(np.concatenate(pts))
    else:
        starts, drops = span_layout(cfg)
        breaks = np.concatenate([[starts[0]]] + [np.append(drops[s], starts[s + 1]) for s in range(len(drops))])
    x = grid(breaks, element_length)
    drops = np.sort(np.concatenate([layout.droppers_m] + [s.droppers_m for s in layout.stitches]))
    return x, nodes_of(x, layout.supports_m), nodes_of(x, drops)


def build_catenary(cfg: dict, element_length: float) -> Catenary:
    """Mesh, assemble and shape-find the catenary described by the classic config ``cfg``."""
    cat = build_catenary_layout(layout_from_config(cfg), element_length)
    cat.config = cfg
    return cat


def _pin(A: sp.spmatrix, dofs: np.ndarray, diag: float = 1.0) -> sp.csr_matrix:
    """Decouple ``dofs``: rows and columns zeroed, ``diag`` on their diagonal."""
    keep = np.ones(A.shape[0])
    keep[dofs] = 0.0
    Dk = sp.diags(keep)
    return (Dk @ A @ Dk + sp.diags(diag * (1.0 - keep))).tocsr()


def static_check(cat: Catenary, full: bool = False) -> np.ndarray:
    """Independent check of shape finding: the static displacements of the *dynamic*
    model (bars as springs with their unstretched lengths, support springs with the
    rest positions at which they carry their static reactions) loaded by gravity
    alone, solved from the straight reference line with the fixed DOFs at their
    static values. Returns the contact-wire heights (n_node,), or with ``full`` the
    whole vector (n_dof,)."""
    p = cat.layout.params
    n_dof = cat.n_dof
    clamp_dofs = np.array([d[i, 0] for d in cat.stitch_dofs for i in (0, -1)], dtype=np.int64)
    f = _loads(p, cat.x, cat.wires, cat.bar_dofs, clamp_dofs, n_dof)
    kt = cat.dropper_k_tension
    H = p["encumbrance_m"]
    L0 = cat.dropper_length - cat.dropper_tension0 / kt  # unstretched lengths
    lo, up = cat.bar_dofs[:, 0], cat.bar_dofs[:, 1]
    # bar spring force kt * ((H + z_up - z_lo) - L0): constant part kt * (H - L0)
    np.add.at(f, lo, kt * (H - L0))
    np.add.at(f, up, -kt * (H - L0))
    fixed = cat.fixed_dofs
    z_static = cat.z_static
    z_fix = z_static[fixed]
    K = cat.K  # pinned: the fixed DOFs' coupling is in cat.anchor_coupling
    Kz = K @ z_static + cat.anchor_coupling @ z_fix
    # support springs: force -k (z - z_rest); the rest offsets supply the springs' static reactions
    interior = cat.support_nodes[1:-1]
    sup_dofs = np.concatenate([cat.line_dofs[interior, 0], cat.messenger_dofs[interior, 0]])
    resid = Kz - f
    f_rest = np.zeros(n_dof)
    f_rest[sup_dofs] = resid[sup_dofs]
    # the rest offsets are set from the support reactions only; every other DOF must balance by itself
    z = _solve_with_fixed(K, f + f_rest - cat.anchor_coupling @ z_fix, fixed)
    z[fixed] = z_fix
    return z if full else z[cat.line_dofs[:, 0]]
