"""Catenary assembly over element DOF maps (cpvt_env.catenary.build_catenary_layout), stitch
wires, and the static elasticity computed from K alone (cpvt_env.elasticity)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from cpvt_env.catenary import (build_catenary, build_catenary_layout, layout_from_config, static_check,
                               without_stitch)
from cpvt_env.config import load_config, validate_config
from cpvt_env.elasticity import elasticity, flexibility, flexibility_lu
from cpvt_env.errors import ConfigError
from cpvt_env.fem import banded_inverse_band, bandwidth
from cpvt_env.layout import CatenaryLayout

from conftest import modified


def _raw(name):
    return {k: v for k, v in load_config("catenary", name).items() if k != "_source"}


def _irregular():
    cfg = _raw("en50318")
    rng = np.random.default_rng(3)
    n, nd = 10, len(cfg["droppers"]["positions_m"])
    cfg["irregular_spans"] = {"span_lengths_m": (60 * (1 + rng.uniform(-1, 1, n) * 0.03)).tolist(),
                              "dropper_shifts_m": (rng.uniform(-1, 1, n * nd) * 0.2).tolist(),
                              "steady_arm_scales": (1 + rng.uniform(-1, 1, n + 1) * 0.2).tolist()}
    return validate_config("catenary", cfg, "irregular")


@pytest.fixture(scope="module")
def re330():
    return build_catenary(load_config("catenary", "re330_like"), 0.5)


# ----------------------------------------------------------------------------- classic layout
@pytest.mark.parametrize("which", ["en50318", "re250_like", "irregular"])
def test_classic_layout_keeps_the_interleaved_numbering(which):
    """Without stitch wires the node-by-node numbering is exactly the classic
    [w_c, theta_c, w_m, theta_m] at DOFs 4k..4k+3 (band 5), bars between the two w's."""
    cfg = _irregular() if which == "irregular" else load_config("catenary", which)
    cat = build_catenary(cfg, 0.5)
    k = np.arange(cat.n_node)
    assert cat.n_dof == 4 * cat.n_node
    assert np.array_equal(cat.line_dofs, np.column_stack([4 * k, 4 * k + 1]))
    assert np.array_equal(cat.messenger_dofs, np.column_stack([4 * k + 2, 4 * k + 3]))
    assert np.array_equal(cat.bar_dofs, np.column_stack([4 * cat.dropper_nodes, 4 * cat.dropper_nodes + 2]))
    assert np.array_equal(cat.rec_dofs, 4 * cat.support_nodes)
    assert bandwidth(cat.K) == cat.info["bandwidth"] == 5
    assert cat.info["n_stitch"] == 0 and np.all(cat.bar_wire == 0)
    # equilibrium of the dynamic model under gravity alone reproduces the static state everywhere
    assert np.abs(static_check(cat, full=True) - cat.z_static).max() < 1e-9
    assert np.array_equal(cat.z_contact, cat.z_static[cat.line_dofs])


def test_config_layout_carries_the_config():
    cfg = _irregular()
    lay = layout_from_config(cfg)
    assert lay.source == "irregular" and lay.stitches == []
    assert len(lay.supports_m) == 11 and len(lay.droppers_m) == 90
    assert np.allclose(lay.steady_arm_scale, cfg["irregular_spans"]["steady_arm_scales"])
    assert np.all(lay.support_height_m == 0.0)


# ----------------------------------------------------------------------------- stitched catenary
def test_stitched_catenary_meets_its_design(re330):
    cat = re330
    lay = cat.layout
    assert cat.info["n_stitch"] == 9 and cat.info["n_stitch_dropper"] == 18
    # every bar (messenger and stitch droppers) holds the contact wire at its design height
    design = np.concatenate([lay.droppers_m] + [s.droppers_m for s in lay.stitches])
    heights = np.concatenate([lay.dropper_height_m] + [s.dropper_height_m for s in lay.stitches])
    order = np.argsort(design)
    assert np.allclose(cat.x[cat.dropper_nodes], design[order], atol=1e-9)
    assert np.abs(cat.z_contact[cat.dropper_nodes, 0] - heights[order]).max() < 1e-9
    assert np.abs(cat.z_contact[cat.support_nodes, 0]).max() < 1e-9  # steady arms carried
    assert np.all(cat.dropper_tension0 > 0) and np.all(cat.dropper_length > 0)
    # stitch droppers hang from their stitch wire; its clamps are pinned to the messenger (shared w)
    for k, (nodes, dofs) in enumerate(zip(cat.stitch_nodes, cat.stitch_dofs)):
        assert dofs[0, 0] == cat.messenger_dofs[nodes[0], 0] and dofs[-1, 0] == cat.messenger_dofs[nodes[-1], 0]
        assert len(np.unique(dofs[1:-1])) == 2 * (len(nodes) - 2)
        bars = np.flatnonzero(cat.bar_wire == k + 1)
        assert len(bars) == 2 and set(cat.bar_dofs[bars, 1]) <= set(dofs[:, 0])
        # the stitch wire hangs below the messenger and its clamps' heights are the messenger's
        zs = cat.z_stitch[k][:, 0]
        assert zs[0] == cat.z_messenger[nodes[0], 0] and np.all(zs[1:-1] < cat.z_messenger[nodes[1:-1], 0])
    # the whole static state is an equilibrium of the dynamic model (stitch wires included)
    assert np.abs(static_check(cat, full=True) - cat.z_static).max() < 1e-9


def test_stitched_band_is_seven(re330):
    """Node by node with the stitch wire's DOFs after the messenger's: half bandwidth 7."""
    cat = re330
    assert bandwidth(cat.K) == cat.info["bandwidth"] == 7
    assert bandwidth(cat.M) == 7 and bandwidth(cat.C) <= 7
    # 6 DOFs at nodes strictly inside a stitch, 5 at its clamps, 4 elsewhere
    n_inner = sum(len(n) - 2 for n in cat.stitch_nodes)
    assert cat.n_dof == 4 * cat.n_node + 2 * n_inner + 2 * len(cat.stitch_nodes)


@pytest.mark.parametrize("load", ["carried", "none"])
def test_support_heights_are_prescribed(load):
    """Non-zero design heights at the supports (an anchor rising, a support out of level):
    the contact wire (carried) and the messenger sit there, every dropper at its design height,
    and the static state is an equilibrium of the dynamic model (anchors off zero)."""
    lay = layout_from_config(modified(load_config("catenary", "re330_like"), **{"steady_arm.static_load": load}))
    hs = np.zeros(len(lay.supports_m))
    hs[0], hs[5], hs[-1] = -0.05, 0.04, 0.3
    def design(x):
        return np.interp(x, lay.supports_m, hs)
    lay.support_height_m = hs
    lay.dropper_height_m = design(lay.droppers_m)
    for s in lay.stitches:
        s.dropper_height_m = design(s.droppers_m)
    cat = build_catenary_layout(lay, 0.5)
    assert np.abs(cat.z_messenger[cat.support_nodes, 0] - hs).max() < 1e-12
    sup = cat.support_nodes if load == "carried" else cat.support_nodes[[0, -1]]
    assert np.abs(cat.z_contact[sup, 0] - design(cat.x[sup])).max() < 1e-12
    assert np.abs(cat.z_contact[cat.dropper_nodes, 0] - design(cat.x[cat.dropper_nodes])).max() < 1e-9
    assert np.abs(static_check(cat, full=True) - cat.z_static).max() < 1e-9


def test_without_stitch_is_the_unstitched_config():
    a = without_stitch(layout_from_config(load_config("catenary", "re330_like")))
    b = layout_from_config(load_config("catenary", "re330_like_unstitched"))
    assert a.stitches == [] and "stitch_wire" not in a.params
    assert np.allclose(a.droppers_m, b.droppers_m, atol=1e-9, rtol=0)
    assert np.array_equal(a.dropper_height_m, b.dropper_height_m)
    assert np.array_equal(a.supports_m, b.supports_m)


# ----------------------------------------------------------------------------- elasticity
def test_elasticity_of_a_tensioned_beam_is_the_analytic_one():
    """No droppers, no interior support: the contact wire alone is a simply supported beam
    under tension T; its static flexibility at a is
    (a(L-a)/L - sinh(k a) sinh(k(L-a)) / (k sinh(k L))) / T with k = sqrt(T/EI), the taut
    string's a(L-a)/(T L) less a bending correction of at most 1/(2 k T)."""
    p = _raw("en50318")
    L, T, EI = 60.0, 20000.0, p["contact_wire"]["bending_stiffness_Nm2"]
    lay = CatenaryLayout(name="beam", source="test", params=p, supports_m=np.array([0.0, L]),
                         support_height_m=np.zeros(2), steady_arm_scale=np.ones(2), droppers_m=np.zeros(0),
                         dropper_height_m=np.zeros(0), contact_tension_N=T, messenger_tension_N=16000.0)
    cat = build_catenary_layout(lay, 0.05)  # elements well below the bending length 1/k = 0.1 m
    a = np.array([1.0, 7.0, 15.0, 30.0, 44.5, 7.25, 30.1, 59.02])  # on nodes and between them
    e = flexibility(cat, a)
    k = np.sqrt(T / EI)
    exact = (a * (L - a) / L - np.sinh(k * a) * np.sinh(k * (L - a)) / (k * np.sinh(k * L))) / T
    assert np.abs(e / exact - 1).max() < 1e-4
    string = a * (L - a) / (T * L)
    assert np.all(e < string) and np.all(string - e < 1.0 / (2 * k * T) * 1.001)


def test_band_of_the_inverse_by_selected_inversion_is_the_dense_inverse_s():
    """Takahashi's recurrence on a random symmetric positive definite banded matrix (half
    bandwidth 3, 40 rows) against numpy's dense inverse, on every entry of the band and of
    a wider band (half width 11), as the inverse-column windows use it."""
    import scipy.linalg as sla

    rng = np.random.default_rng(7)
    n, b = 40, 3
    A = np.zeros((n, n))
    for d in range(1, b + 1):
        v = rng.normal(size=n - d)
        A += np.diag(v, d) + np.diag(v, -d)
    A += np.diag(2.0 * b + 1.0 + rng.uniform(size=n))  # diagonally dominant: positive definite
    Ab = np.array([np.concatenate([np.diag(A, -d), np.zeros(d)]) for d in range(b + 1)])
    Z = np.linalg.inv(A)
    for W in (b, 11):
        Zb = banded_inverse_band(sla.cholesky_banded(Ab, lower=True), W)
        assert Zb.shape == (W + 1, n)
        for d in range(W + 1):
            assert np.allclose(Zb[d, :n - d], np.diag(Z, -d), rtol=1e-12, atol=1e-14 * np.abs(Z).max())


@pytest.mark.parametrize("name", ["en50318", "re330_like"])
def test_banded_flexibility_equals_one_sparse_solve_per_position(name):
    """The band of K^-1 (selected inversion) gives the sparse-LU solves' flexibility, at
    nodes, between them and next to the anchors (pinned DOFs), to rounding."""
    cat = build_catenary(load_config("catenary", name), 0.5)
    X = cat.layout.supports_m
    xs = np.concatenate([np.linspace(X[0] + 0.01, X[-1] - 0.01, 301), X[1:-1], [X[0] + 0.26]])
    a, b = flexibility(cat, xs), flexibility_lu(cat, xs)
    assert np.all(b > 0)
    assert np.abs(a / b - 1).max() < 1e-10


def test_elasticity_from_K_alone_is_symmetric_and_physical():
    r = elasticity("en50318", 61)
    e = np.array(r["elasticity_mm_per_N"])
    assert np.abs(e - e[::-1]).max() < 1e-9 * e.max()
    assert set(r) == {"catenary", "span_m", "x_m", "elasticity_mm_per_N", "min_mm_per_N", "max_mm_per_N",
                      "mean_mm_per_N", "nonuniformity_pct"}
    assert r["span_m"] == [240.0, 300.0]


def test_stitch_wire_flattens_the_elasticity():
    """re330_like with and without its stitch wires (the stitch droppers then hang from the
    messenger). Without the stitch the stiff point is the first dropper, 5 m from the support,
    where the messenger next to its support is nearly rigid: e_min about 0.16 mm/N against
    e_max about 0.38 mm/N at mid-span, non-uniformity about 40 %. The stitch wire puts, in
    series with that dropper, its own string compliance a b / (T_s L_s) = 4 x 14 / (3500 x 18)
    = 0.89 mm/N, more than twice the largest elasticity of the unstitched span: the first
    dropper stops being a hard point and the minimum rises towards the mean. A series
    compliance of that size at least halves the spread (max - min), so the non-uniformity
    must fall below half the unstitched one; the stitched span must not become stiffer
    anywhere either (its minimum rises, its mean does not drop)."""
    s = elasticity("re330_like", 121)
    u = elasticity("re330_like", 121, without_stitch=True)
    u2 = elasticity("re330_like_unstitched", 121)
    assert u["nonuniformity_pct"] == pytest.approx(u2["nonuniformity_pct"], rel=1e-9)
    assert u["nonuniformity_pct"] > 30.0  # a simple catenary's hard point at the support
    assert s["nonuniformity_pct"] < 0.5 * u["nonuniformity_pct"]
    assert s["min_mm_per_N"] > u["min_mm_per_N"] and s["mean_mm_per_N"] > u["mean_mm_per_N"]


def test_cli_elasticity_with_and_without_stitch(tmp_path, capsys):
    from cpvt_env.cli import main

    assert main(["elasticity", "--catenary", "re330_like", "--points", "31", "--json", "--out", str(tmp_path / "a")]) == 0
    a = json.loads(capsys.readouterr().out)
    assert main(["elasticity", "--catenary", "configs/catenary/re330_like.yaml", "--points", "31", "--json",
                 "--without-stitch", "--out", str(tmp_path / "b")]) == 0
    b = json.loads(capsys.readouterr().out)
    assert a["catenary"] == "re330_like" and "without stitch" in b["catenary"]
    assert a["nonuniformity_pct"] < b["nonuniformity_pct"]
    assert (tmp_path / "b" / "elasticity.png").is_file()


# ----------------------------------------------------------------------------- refusals
def _stitched(**changes):
    cfg = _raw("re330_like")
    for k, v in changes.items():
        cfg["stitch_wire"][k] = v
    return cfg


@pytest.mark.parametrize("changes, message", [
    ({"length_m": 60.0}, r"stitch_wire.length_m = 60 m would overlap the stitch at the neighbouring support \(span 2"),
    ({"length_m": 8.0}, r"stitch_wire.dropper_offsets_m\[0\] = 5 m lies outside the stitch wire"),
    ({"dropper_offsets_m": [5.0, 14.0], "length_m": 30.0},
     r"stitch_wire.dropper_offsets_m\[1\] = 14 m reaches the first messenger dropper of span 1"),
    ({"dropper_offsets_m": [5.0, 3.0]}, r"stitch_wire.dropper_offsets_m: must be strictly increasing"),
    ({"tension_N": -1.0}, r"stitch_wire.tension_N: must be > 0"),
    ({"stiffness": 1.0}, r"stitch_wire.stiffness: unknown key"),
])
def test_bad_stitch_configs_are_refused_in_one_line(changes, message):
    with pytest.raises(ConfigError, match=message) as exc:
        validate_config("catenary", _stitched(**changes), "bad.yaml")
    assert "\n" not in str(exc.value) and str(exc.value).startswith("bad.yaml")


def test_bad_stitch_layouts_are_refused_in_one_line():
    cfg = load_config("catenary", "re330_like")
    lay = layout_from_config(cfg)
    s = lay.stitches[3]
    lay.stitches[3] = dataclasses.replace(s, end_m=float(lay.supports_m[5]) + 1.0)
    with pytest.raises(ConfigError, match="re330_like.yaml: stitch 3 .* must lie within the two spans"):
        build_catenary_layout(lay, 0.5)
    lay = layout_from_config(cfg)
    lay.stitches[4].start_m = lay.stitches[3].end_m - 0.5
    with pytest.raises(ConfigError, match="stitch 4 .* overlaps the stitch before it"):
        build_catenary_layout(lay, 0.5)
    lay = layout_from_config(cfg)
    lay.stitches[0].droppers_m = np.array([50.0, 71.0])
    with pytest.raises(ConfigError, match="stitch 0: its droppers must .* lie strictly between its clamps"):
        build_catenary_layout(lay, 0.5)


def test_shape_finding_refusals_name_the_bar():
    lay = layout_from_config(load_config("catenary", "re330_like"))
    lay.stitches[2].dropper_height_m = np.array([0.0, -0.8])  # a stitch dropper would have to push down
    with pytest.raises(ConfigError, match=r"re330_like.yaml: shape finding needs a compressive force in dropper \d+ "
                                          r"\(stitch dropper \(stitch 2\) at x = 185 m\)") as exc:
        build_catenary_layout(lay, 0.5)
    assert "\n" not in str(exc.value)
    # the messenger sags 0.48 m at mid-span, the stitch wire 0.37 m below it at the support
    cfg = modified(load_config("catenary", "re330_like"), encumbrance_m=0.3)
    with pytest.raises(ConfigError, match=r"encumbrance_m = 0.3 m is too small: dropper \d+ \((messenger|stitch) dropper"):
        build_catenary(cfg, 0.5)
