"""Static elasticity of a catenary: the contact wire's uplift per newton of upward force,
along a span, and its non-uniformity ``(max - min) / (max + min)`` in % (EN 50119's
measure of how even a catenary is; a stitch wire exists to lower it).

``elasticity(catenary, points=121)`` evaluates it on the first of the two central spans
(away from the anchors' influence) by unit-load solves on the assembled static
stiffness (:meth:`~cpvt_env.system.CoupledSystem.static_flexibility`).
"""

from __future__ import annotations

import numpy as np

from .simulation import get_system, resolve_configs


def elasticity(catenary="en50318", points: int = 121, simulation="default") -> dict:
    """``{"catenary", "span_m": [start, end], "x_m", "elasticity_mm_per_N", "min_mm_per_N",
    "max_mm_per_N", "mean_mm_per_N", "nonuniformity_pct"}`` along the span (``points`` >= 3 positions,
    supports included)."""
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or not 3 <= points <= 10_000:
        from .errors import InputError

        raise InputError(f"points must be a whole number in 3..10000, got {points!r}")
    system = get_system(*resolve_configs(catenary, "en50318", simulation))
    cat = system.cat
    n_span = cat.config["spans"]["number"]
    first = max(1, n_span // 2)
    xa, xb = cat.span_bounds(first, first)
    xs = np.linspace(xa, xb, int(points))
    e = np.array([system.static_flexibility(float(x)) for x in xs]) * 1e3  # mm/N
    lo, hi = float(e.min()), float(e.max())
    return {"catenary": cat.config.get("name", str(catenary)), "span_m": [float(xa), float(xb)],
            "x_m": xs.tolist(), "elasticity_mm_per_N": e.tolist(), "min_mm_per_N": lo, "max_mm_per_N": hi,
            "mean_mm_per_N": float(e.mean()), "nonuniformity_pct": 100.0 * (hi - lo) / (hi + lo)}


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
