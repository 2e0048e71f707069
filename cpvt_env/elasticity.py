"""Static elasticity of a catenary: the contact wire's uplift per newton of upward force,
along a span, and its non-uniformity ``(max - min) / (max + min)`` in % (EN 50119's
measure of how even a catenary is; a stitch wire exists to lower it).

``elasticity(catenary, points=121)`` evaluates it on the first of the two central spans
(away from the anchors' influence) from the catenary's static stiffness ``K`` alone
(all droppers taut, the anchors' pinned DOFs decoupled): a unit upward force at ``x``
is distributed on the contact wire's DOFs by the Hermite shape functions
(:meth:`~cpvt_env.structure.BeamStructure.shape_at`), ``K`` is factorised once and all
positions are solved as one multi-right-hand-side solve. No dynamic system is built,
so it works for any assembled catenary (stitched ones included).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import InputError


FLEX_BLOCK = 32  # right-hand sides per solve of the sparse-LU reference: wide dense blocks are slow


def flexibility(cat, xs) -> np.ndarray:
    """Static uplift (m) of the contact wire at each position ``xs`` (m) per newton of
    upward force there, from ``cat.K`` (pinned DOFs held at zero).

    The flexibility at ``x`` is ``N^T Z N`` with ``N`` the contact wire's Hermite weights on
    the four DOFs of the element at ``x`` and ``Z = K^-1``. Those four DOFs are coupled by
    the element's stiffness, so every entry of ``Z`` needed lies within ``K``'s band: one
    banded Cholesky factorisation and the band of ``Z`` by selected inversion
    (:func:`~cpvt_env.fem.banded_inverse_band`, O(n b^2)) give every position at once, in place of one
    solve per position (:func:`flexibility_lu`, the reference; equal to rounding, tested)."""
    import scipy.linalg as sla

    from .fem import banded_inverse_band, bandwidth, to_banded, zero_band_dofs

    xs = np.atleast_1d(np.asarray(xs, dtype=float))
    K = sp.csr_matrix(cat.K)
    fixed = np.asarray(cat.fixed_dofs, dtype=np.int64)
    b = max(int(bandwidth(K)), 1)
    Kb = to_banded(K, b)
    zero_band_dofs(Kb, fixed)  # pinned DOFs decoupled (held at zero): identity rows
    Kb[0, fixed] = 1.0
    Lb = sla.cholesky_banded(Kb, lower=True)
    Zb = banded_inverse_band(Lb, b)
    zero_band_dofs(Zb, fixed)  # no load on a pinned DOF, no response there (as the solves have them)
    out = np.empty(len(xs))
    for j, x in enumerate(xs):
        dofs, N = cat.shape_at(float(x))
        tot = 0.0
        for p in range(len(dofs)):
            for q in range(len(dofs)):
                lo_, hi_ = (dofs[p], dofs[q]) if dofs[p] <= dofs[q] else (dofs[q], dofs[p])
                tot += N[p] * N[q] * Zb[hi_ - lo_, lo_]
        out[j] = tot
    return out


def flexibility_lu(cat, xs) -> np.ndarray:
    """:func:`flexibility` by one sparse-LU solve per position (in blocks of ``FLEX_BLOCK``):
    the reference the banded selected inversion is tested against."""
    xs = np.atleast_1d(np.asarray(xs, dtype=float))
    shapes = [cat.shape_at(float(x)) for x in xs]
    lu = spla.splu(sp.csc_matrix(cat.K))  # one factorisation; the right-hand sides in blocks (dense n x block)
    out = np.empty(len(xs))
    for b0 in range(0, len(xs), FLEX_BLOCK):
        blk = shapes[b0:b0 + FLEX_BLOCK]
        F = np.zeros((cat.n_dof, len(blk)))
        for j, (dofs, N) in enumerate(blk):
            F[dofs, j] += N
        F[cat.fixed_dofs] = 0.0
        U = lu.solve(F)
        U[cat.fixed_dofs] = 0.0
        out[b0:b0 + len(blk)] = [N @ U[dofs, j] for j, (dofs, N) in enumerate(blk)]
    return out


def catenary_elasticity(cat, points: int = 121, name: str | None = None) -> dict:
    """The :func:`elasticity` result of an assembled :class:`~cpvt_env.catenary.Catenary`."""
    n_span = cat.n_span
    first = max(1, n_span // 2)
    xa, xb = cat.span_bounds(first, first)
    xs = np.linspace(xa, xb, int(points))
    e = flexibility(cat, xs) * 1e3  # mm/N
    lo, hi = float(e.min()), float(e.max())
    return {"catenary": name or cat.layout.name, "span_m": [float(xa), float(xb)],
            "x_m": xs.tolist(), "elasticity_mm_per_N": e.tolist(), "min_mm_per_N": lo, "max_mm_per_N": hi,
            "mean_mm_per_N": float(e.mean()), "nonuniformity_pct": 100.0 * (hi - lo) / (hi + lo)}


def elasticity(catenary="en50318", points: int = 121, simulation="default", without_stitch: bool = False) -> dict:
    """``{"catenary", "span_m": [start, end], "x_m", "elasticity_mm_per_N", "min_mm_per_N",
    "max_mm_per_N", "mean_mm_per_N", "nonuniformity_pct"}`` along the span (``points`` >= 3 positions,
    supports included). ``catenary`` is a config NAME, PATH or dict (meshed with the
    simulation config's ``element_length_m``) or an assembled Catenary; ``without_stitch``
    removes the stitch wires first (their droppers then hang from the messenger)."""
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or not 3 <= points <= 10_000:
        raise InputError(f"points must be a whole number in 3..10000, got {points!r}")
    from .catenary import Catenary, build_catenary_layout, layout_from_config
    from .catenary import without_stitch as drop_stitch

    if isinstance(catenary, Catenary):
        if without_stitch and catenary.layout.stitches:
            raise InputError("without_stitch needs a catenary config, not an assembled stitched catenary")
        return catenary_elasticity(catenary, points)
    from .config import load_config, validate_config

    def get(kind, spec):
        if isinstance(spec, dict):
            return validate_config(kind, spec, spec.get("_source") or f"{kind}=<dict>")
        return load_config(kind, spec)

    cat_cfg, sim_cfg = get("catenary", catenary), get("simulation", simulation)
    layout = layout_from_config(cat_cfg)
    if without_stitch:
        layout = drop_stitch(layout)
    cat = build_catenary_layout(layout, sim_cfg["element_length_m"])
    return catenary_elasticity(cat, points, name=layout.name)


def plot_elasticity(res: dict, path):
    """PNG of the elasticity along the span."""
    from matplotlib.figure import Figure

    from .io import savefig

    fig = Figure(figsize=(6, 3))
    ax = fig.subplots()
    x = np.asarray(res["x_m"]) - res["span_m"][0]
    ax.plot(x, res["elasticity_mm_per_N"], lw=1.2)
    ax.set_xlabel("position in the span (m)")
    ax.set_ylabel("elasticity (mm/N)")
    ax.set_title(f"{res['catenary']}: non-uniformity {res['nonuniformity_pct']:.1f} %")
    fig.tight_layout()
    savefig(fig, path, dpi=100)
    return path
