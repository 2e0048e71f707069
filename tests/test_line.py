"""Line configs and the line generator: tension sections, overlaps, stitch wires, tolerances."""

import copy
import json

import numpy as np
import pytest
import yaml

from cpvt_env import ConfigError, InputError
from cpvt_env.catenary import span_layout
from cpvt_env.cli import main
from cpvt_env.config import config_root, load_config
from cpvt_env.line import generate_line, load_line

LINE_DIR = config_root() / "line"
HAS_RE330 = (config_root() / "catenary" / "re330_like.yaml").is_file()


@pytest.fixture(scope="module")
def re_cat():
    """en50318 with a stitch wire: stands in for re330_like (the line rules need a stitch wire)."""
    cat = copy.deepcopy(load_config("catenary", "en50318"))
    cat["stitch_wire"] = {"mass_per_length_kg_per_m": 0.31, "tension_N": 3500.0, "bending_stiffness_Nm2": 1.0,
                          "length_m": 18.0, "dropper_offsets_m": [5.0]}
    return cat


@pytest.fixture(scope="module")
def realistic(re_cat):
    return load_line("realistic", catenary=re_cat)


def raw(name):
    return yaml.safe_load((LINE_DIR / f"{name}.yaml").read_text())


def write(tmp_path, data, name="bad.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return str(p)


def with_tolerances(cfg, **tol):
    out = dict(cfg)
    out["tolerances"] = {k: tol.get(k) for k in cfg["tolerances"]}
    return out


# ----------------------------------------------------------------------------- determinism
def test_same_seed_same_line_bit_identical(realistic):
    a, b = generate_line(realistic, 7), generate_line(realistic, 7)
    assert json.dumps(a.to_json()) == json.dumps(b.to_json())
    for sa, sb in zip(a.sections, b.sections):
        assert np.array_equal(sa.supports_m, sb.supports_m)
        assert np.array_equal(sa.droppers_m, sb.droppers_m)
        assert np.array_equal(sa.dropper_height_m, sb.dropper_height_m)
        assert np.array_equal(sa.steady_arm_scale, sb.steady_arm_scale)


def test_different_seeds_differ(realistic):
    a, b = generate_line(realistic, 1), generate_line(realistic, 2)
    assert not np.array_equal(a.design_spans_m[:20], b.design_spans_m[:20])
    assert json.dumps(a.to_json()) != json.dumps(b.to_json())


# ----------------------------------------------------------------------------- design rules
@pytest.mark.parametrize("seed", [0, 1, 5])
def test_spans_in_design_range_and_neighbour_rule(realistic, seed):
    line = generate_line(realistic, seed, 20_000.0)
    d = line.design_spans_m
    assert d.min() >= 45.0 and d.max() <= 65.0
    assert set(d.tolist()) <= {45.0, 50.0, 55.0, 60.0, 65.0}
    ratio = np.maximum(d[1:], d[:-1]) / np.minimum(d[1:], d[:-1])
    assert ratio.max() <= 1.25 + 1e-12
    dev = line.spans_m - d
    assert dev.min() >= -2.0 - 1e-9 and dev.max() <= 1.0 + 1e-9
    for k, (a, b) in enumerate(line.section_masts[:-1]):
        assert 1200.0 <= d[a:b].sum() <= 1600.0, k
    assert line.length_m >= 20_000.0


def test_uniform_grid_distribution(realistic):
    cfg = copy.deepcopy(realistic)
    cfg["spans"].update(distribution="uniform_grid", grid_m=1.0, values_m=None, probabilities=None,
                        repeat_probability=0.0)
    line = generate_line(cfg, 3, 10_000.0)
    d = line.design_spans_m
    assert np.all(d == np.round(d)) and d.min() >= 45 and d.max() <= 65 and len(set(d.tolist())) > 5
    assert (np.maximum(d[1:], d[:-1]) / np.minimum(d[1:], d[:-1])).max() <= 1.25 + 1e-12


def test_dropper_counts_and_stitch_rules(realistic):
    cfg = with_tolerances(realistic)  # nominal: design positions
    line = generate_line(cfg, 4, 10_000.0)
    for k, sec in enumerate(line.sections):
        a, b = line.section_masts[k]
        design = line.design_spans_m[a:b]
        X = sec.supports_m
        by_support = {s.support: s for s in sec.stitches}
        for i in range(1, len(X) - 1):  # stitch at a support by the shorter span either side; none at anchors
            short = min(design[i - 1], design[i])
            if short >= 55.0:
                assert by_support[i].end_m - by_support[i].start_m == pytest.approx(18.0)
                assert np.allclose(by_support[i].droppers_m - X[i], [-5.0, 5.0])
            elif short >= 44.0:
                assert by_support[i].end_m - by_support[i].start_m == pytest.approx(14.0)
                assert np.allclose(by_support[i].droppers_m - X[i], [-4.0, 4.0])
            else:
                assert i not in by_support
        assert 0 not in by_support and len(X) - 1 not in by_support
        for s in range(len(X) - 1):
            inner = 3 if design[s] <= 44 else 4 if design[s] <= 58 else 5
            mess = sec.droppers_m[(sec.droppers_m > X[s]) & (sec.droppers_m < X[s + 1])]
            stitch = [x for st in sec.stitches for x in st.droppers_m if X[s] < x < X[s + 1]]
            assert len(mess) + len(stitch) == inner + 2
            pts = np.sort(np.concatenate([mess, stitch]))
            assert np.allclose(np.diff(pts)[1:-1], np.diff(pts)[1])  # evenly spaced between the end droppers
            if s == 0:
                assert pts[0] - X[0] == pytest.approx(5.0)  # first dropper at an anchor: first_dropper_m


def test_presag_definitions(realistic):
    cfg = with_tolerances(copy.deepcopy(realistic))
    cfg["overlaps"] = dict(cfg["overlaps"])
    line = generate_line(cfg, 2, 600.0)  # one section: no overlap rise
    sec = line.sections[0]
    assert np.all(sec.support_height_m == 0.0)
    X = sec.supports_m
    for s in range(len(X) - 1):
        pts = sorted([(x, h) for x, h in zip(sec.droppers_m, sec.dropper_height_m) if X[s] < x < X[s + 1]]
                     + [(x, h) for st in sec.stitches for x, h in zip(st.droppers_m, st.dropper_height_m)
                        if X[s] < x < X[s + 1]])
        assert pts[0][1] == pytest.approx(0.0, abs=1e-12) and pts[-1][1] == pytest.approx(0.0, abs=1e-12)
        assert min(h for _, h in pts) < 0
    cfg["presag"] = {"mm": 30.0, "fraction_of_span": None, "definition": "parabola"}
    sec = generate_line(cfg, 2, 600.0).sections[0]
    X = sec.supports_m
    for x, h in zip(sec.droppers_m, sec.dropper_height_m):
        s = np.searchsorted(X, x) - 1
        xi = (x - X[s]) / (X[s + 1] - X[s])
        assert h == pytest.approx(-0.03 * 4 * xi * (1 - xi))


def test_ideal_10_span_line_is_exactly_en50318():
    cfg = load_line("ideal")
    line = generate_line(cfg, 0)
    assert len(line.sections) == 1 and not line.overlaps
    sec = line.sections[0]
    en = load_config("catenary", "en50318")
    starts, drops = span_layout(en)
    assert np.array_equal(sec.supports_m, starts) and np.array_equal(sec.supports_m, np.arange(11) * 60.0)
    assert np.array_equal(sec.droppers_m, drops.ravel())
    assert np.all(sec.dropper_height_m == 0.0) and np.all(sec.support_height_m == 0.0)
    assert np.all(sec.steady_arm_scale == 1.0) and sec.stitches == []
    assert sec.contact_tension_N == en["contact_wire"]["tension_N"]
    assert sec.messenger_tension_N == en["messenger_wire"]["tension_N"]
    for key in ("contact_wire", "messenger_wire", "droppers", "steady_arm", "messenger_support", "damping"):
        assert sec.params[key] == en[key]
    assert sec.params["encumbrance_m"] == en["encumbrance_m"]
    other = generate_line(cfg, 99).to_json()
    assert dict(other, seed=0) == line.to_json()  # nothing random in it


def test_ideal_fe_model_equals_en50318():
    import cpvt_env.catenary as catenary

    if not hasattr(catenary, "build_catenary_layout"):
        pytest.skip("build_catenary_layout not there yet")
    sec = generate_line(load_line("ideal"), 0).sections[0]
    a = catenary.build_catenary(load_config("catenary", "en50318"), 0.5)
    b = catenary.build_catenary_layout(sec, 0.5)
    assert np.array_equal(a.x, b.x)
    assert abs(a.K - b.K).max() <= 1e-9 * abs(a.K).max()
    assert abs(a.M - b.M).max() <= 1e-9 * abs(a.M).max()


@pytest.mark.skipif(not HAS_RE330, reason="configs/catenary/re330_like.yaml not there yet")
@pytest.mark.parametrize("name", ["realistic", "re330_nominal", "re330_regular"])
def test_bundled_lines_shape_find(name):
    """Every section of the bundled lines can be held by droppers in tension (the FE shape finding)."""
    import cpvt_env.catenary as catenary

    if not hasattr(catenary, "build_catenary_layout"):
        pytest.skip("build_catenary_layout not there yet")
    line = generate_line(load_line(name), 1, 3_000.0)
    for sec in line.sections:
        cat = catenary.build_catenary_layout(sec, 1.0)
        assert cat.dropper_tension0.min() > 0


@pytest.mark.skipif(not HAS_RE330, reason="configs/catenary/re330_like.yaml not there yet")
def test_regular_line_spans_are_the_re330_like_catenary_spans():
    """re330_regular: inside a section its spans are re330_like.yaml's (supports, droppers,
    stitch wires and tensions), so the line env and the catenary env run one span design."""
    from cpvt_env.catenary import layout_from_config

    line = generate_line(load_line("re330_regular"), 0, 3_000.0)
    cat = layout_from_config(load_config("catenary", "re330_like"))
    sec = line.sections[0]
    assert np.array_equal(sec.supports_m, np.arange(11) * 60.0) and np.array_equal(sec.supports_m, cat.supports_m)
    inner = lambda x: x[(x > 60.0) & (x < 540.0)]  # noqa: E731  (away from the anchors)
    assert np.allclose(inner(sec.droppers_m), inner(cat.droppers_m), rtol=0, atol=1e-9)
    a = {st.support: st for st in sec.stitches}
    assert len([st for st in cat.stitches if 1 <= st.support <= 8]) == 8  # a stitch wire at every inner support
    for st in cat.stitches:
        if 1 <= st.support <= 8:
            b = a[st.support]
            assert (b.start_m, b.end_m, b.tension_N) == (st.start_m, st.end_m, st.tension_N)
            assert np.array_equal(b.droppers_m, st.droppers_m)
    assert sec.contact_tension_N == cat.contact_tension_N and sec.messenger_tension_N == cat.messenger_tension_N
    assert all(len(s.supports_m) == 11 for s in line.sections[:-1]) and len(line.overlaps) == len(line.sections) - 1
    assert dict(generate_line(load_line("re330_regular"), 99, 3_000.0).to_json(), seed=0) == line.to_json()


# ----------------------------------------------------------------------------- overlaps
@pytest.mark.parametrize("seed", [0, 3])
def test_overlaps_meet_and_cover_the_line(realistic, seed):
    line = generate_line(realistic, seed, 8_000.0)
    assert len(line.sections) >= 5 and len(line.overlaps) == len(line.sections) - 1
    assert line.sections[0].start_m == 0.0 and line.sections[-1].end_m == line.length_m
    ov = realistic["overlaps"]
    for k, (A, B) in enumerate(zip(line.sections, line.sections[1:])):
        n = line.overlap_spans[k]
        assert 3 <= n <= 5
        assert np.array_equal(A.supports_m[-(n + 1):], B.supports_m[:n + 1])  # shared masts
        start, end, mid = line.overlaps[k]
        assert (start, end) == (B.start_m, A.end_m) and start < mid < end
        assert np.all(np.isin(A.supports_m[:-(n + 1)], line.masts_m))
        # at the anchors the out-of-running wire is raised to raise_at_anchor_m (+ height error)
        dza, dzb = line.deviations[k]["support_dz_m"][-1], line.deviations[k + 1]["support_dz_m"][0]
        assert A.support_height_m[-1] == pytest.approx(ov["raise_at_anchor_m"] + dza)
        assert B.support_height_m[0] == pytest.approx(ov["raise_at_anchor_m"] + dzb)
        # both sections have droppers in every overlap span
        for s in range(n):
            x0, x1 = B.supports_m[s], B.supports_m[s + 1]
            assert np.any((A.droppers_m > x0) & (A.droppers_m < x1))
            assert np.any((B.droppers_m > x0) & (B.droppers_m < x1))
    cover = sorted((s.start_m, s.end_m) for s in line.sections)
    for (a0, a1), (b0, b1) in zip(cover, cover[1:]):
        assert b0 < a1  # no gaps


def test_overlap_geometry_nominal(realistic):
    cfg = with_tolerances(realistic)
    cfg["presag"] = {"mm": 0.0, "fraction_of_span": None, "definition": "parabola"}
    line = generate_line(cfg, 11, 6_000.0)
    rs, ra = cfg["overlaps"]["raise_at_support_m"], cfg["overlaps"]["raise_at_anchor_m"]
    for k, (A, B) in enumerate(zip(line.sections, line.sections[1:])):
        start, end, mid = line.overlaps[k]
        after = A.supports_m[A.supports_m > mid]
        assert A.support_height_m[np.searchsorted(A.supports_m, after[0])] == pytest.approx(rs)
        before = B.supports_m[B.supports_m < mid]
        assert B.support_height_m[np.searchsorted(B.supports_m, before[-1])] == pytest.approx(rs)
        # in running before (A) / after (B) the crossing, raised beyond it
        prev = line.overlaps[k - 1][2] if k > 0 else -np.inf
        assert np.all(A.dropper_height_m[(A.droppers_m <= mid) & (A.droppers_m >= prev)] == 0.0)
        assert np.all(A.dropper_height_m[A.droppers_m > mid] > 0.0)
        nxt = line.overlaps[k + 1][2] if k + 1 < len(line.overlaps) else np.inf
        assert np.all(B.dropper_height_m[(B.droppers_m >= mid) & (B.droppers_m <= nxt)] == 0.0)
        assert np.all(B.dropper_height_m[B.droppers_m < mid] > 0.0)
        assert np.all(np.diff(A.support_height_m[A.supports_m > mid]) > 0)
        assert max(A.support_height_m.max(), B.support_height_m.max()) == pytest.approx(ra)


def test_last_section_complete_and_length_range(realistic):
    for want in (600.0, 1_000.0, 4_321.0):
        line = generate_line(realistic, 5, want)
        assert line.length_m >= want
        a, b = line.section_masts[-1]
        assert b - a >= 2 * max(realistic["overlaps"]["spans"]) + 1
        assert line.masts_m[-2] < want or b - a == 2 * max(realistic["overlaps"]["spans"]) + 1
    for bad in (599.0, 60_001.0, float("nan")):
        with pytest.raises(InputError, match="line length"):
            generate_line(realistic, 0, bad)
    with pytest.raises(InputError, match="seed"):
        generate_line(realistic, -1)


def test_long_line(realistic):
    line = generate_line(realistic, 0, 60_000.0)
    assert 60_000.0 <= line.length_m < 61_600.0 and len(line.sections) > 35


# ----------------------------------------------------------------------------- tolerances
def test_tolerances_off_zero_deviations(realistic):
    cfg = with_tolerances(realistic)
    line = generate_line(cfg, 8, 5_000.0)
    assert np.array_equal(line.spans_m, line.design_spans_m)
    cat = cfg["_catenary"]
    for sec, dev, des in zip(line.sections, line.deviations, line.design):
        for key in ("span_deviation_m", "dropper_dx_m", "dropper_dz_m", "support_dz_m"):
            assert np.all(dev[key] == 0.0), key
        assert np.all(sec.steady_arm_scale == 1.0)
        assert np.array_equal(sec.droppers_m, des["droppers_m"])
        assert np.array_equal(sec.dropper_height_m, des["dropper_height_m"])
        assert sec.contact_tension_N == cat["contact_wire"]["tension_N"]
        assert sec.messenger_tension_N == cat["messenger_wire"]["tension_N"]
        assert all(st.tension_N == cat["stitch_wire"]["tension_N"] for st in sec.stitches)
        assert all(np.all(sd["dx_m"] == 0) and np.all(sd["dz_m"] == 0) for sd in dev["stitches"])


def test_tolerances_on_are_within_their_bounds(realistic):
    line = generate_line(realistic, 8, 5_000.0)
    tol = realistic["tolerances"]
    dz = np.concatenate([d["dropper_dz_m"] for d in line.deviations])
    dx = np.concatenate([d["dropper_dx_m"] for d in line.deviations])
    sig = tol["contact_wire_height"]["sigma_m"]
    assert np.abs(dz).max() <= tol["contact_wire_height"]["limit_m"] and 0.8 * sig < dz.std() < 1.2 * sig
    assert 0.07 < dx.std() < 0.13
    sa = np.concatenate([s.steady_arm_scale[1:-1] for s in line.sections])
    assert sa.min() >= 0.9 and sa.max() <= 1.1 and sa.std() > 0.02
    for sec, dev in zip(line.sections, line.deviations):
        assert sec.steady_arm_scale[0] == sec.steady_arm_scale[-1] == 1.0
        assert abs(dev["contact_tension_factor"] - 1) <= 0.02 and dev["contact_tension_factor"] != 1.0


def test_tolerance_streams_independent(realistic):
    only_dx = with_tolerances(realistic, dropper_position_sigma_m=0.1)
    all_on = realistic
    a, b = generate_line(only_dx, 6, 3_000.0), generate_line(all_on, 6, 3_000.0)
    assert np.array_equal(a.design_spans_m[:len(b.design_spans_m)], b.design_spans_m[:len(a.design_spans_m)])
    n = min(len(a.sections), len(b.sections)) - 1  # the last section may end at another mast
    for k in range(n):
        assert np.array_equal(a.deviations[k]["dropper_dx_m"], b.deviations[k]["dropper_dx_m"])
        assert [s["dx_m"].tolist() for s in a.deviations[k]["stitches"]] == \
            [s["dx_m"].tolist() for s in b.deviations[k]["stitches"]]
    only_h = with_tolerances(realistic, contact_wire_height=realistic["tolerances"]["contact_wire_height"])
    h_and_t = with_tolerances(realistic, contact_wire_height=realistic["tolerances"]["contact_wire_height"],
                              tension_pct=2.0, steady_arm_scale_pct=10.0)
    c, d = generate_line(only_h, 6, 3_000.0), generate_line(h_and_t, 6, 3_000.0)
    for dc, dd in zip(c.deviations, d.deviations):
        assert np.array_equal(dc["dropper_dz_m"], dd["dropper_dz_m"])
        assert np.array_equal(dc["support_dz_m"], dd["support_dz_m"])


# ----------------------------------------------------------------------------- configs
def test_bundled_line_configs_load(re_cat):
    assert load_line("ideal")["_catenary"]["name"] == "en50318"
    for name in ("realistic", "re330_nominal"):
        cfg = load_line(name, catenary=re_cat) if not HAS_RE330 else load_line(name)
        generate_line(cfg, 0, 3_000.0)
    assert all(v is None for v in load_line("re330_nominal", catenary=re_cat)["tolerances"].values())
    d = raw("re330_nominal")
    r = raw("realistic")
    assert {k: v for k, v in d.items() if k not in ("name", "description", "tolerances")} == \
        {k: v for k, v in r.items() if k not in ("name", "description", "tolerances")}


@pytest.mark.parametrize("mutate, fragment", [
    (lambda c: c.update(colour="red"), "colour: unknown key"),
    (lambda c: c.pop("catenary"), "catenary: missing key"),
    (lambda c: c.update(length_m=100.0), "length_m: must be >= 600"),
    (lambda c: c["spans"].update(design_range_m=[65.0, 45.0]), "spans.design_range_m: lower end"),
    (lambda c: c["spans"].update(probabilities=[0.5, 0.5]), "spans.probabilities: needs 5 entries"),
    (lambda c: c["spans"].update(probabilities=[0.1, 0.1, 0.1, 0.1, 0.1]), "spans.probabilities: must sum to 1"),
    (lambda c: c["spans"].update(values_m=[40.0, 50.0, 55.0, 60.0, 65.0]), "spans.values_m[0]: 40 m lies outside"),
    (lambda c: c["spans"].update(distribution="normal"), "spans.distribution: must be one of"),
    (lambda c: c["spans"].update(distribution="uniform_grid"), "spans.grid_m: missing key"),
    (lambda c: c["spans"].update(max_neighbour_ratio=0.8), "spans.max_neighbour_ratio: must be >= 1"),
    (lambda c: c["sections"].update(spans=20), "sections: give exactly one of length_m and spans"),
    (lambda c: c["sections"].update(length_m=[1200.0, 1210.0]), "sections.length_m: range"),
    (lambda c: c["sections"].update(length_m=[500.0, 1600.0]), "sections.length_m: minimum 500 m is too short"),
    (lambda c: c["droppers"].pop("between"), "droppers.between: missing key"),
    (lambda c: c["droppers"]["between"][2].update(up_to_span_m=60.0), "droppers.between: the last up_to_span_m"),
    (lambda c: c["droppers"]["between"][0].update(count=-1), "droppers.between[0].count: must be >= 0"),
    (lambda c: c["droppers"].update(layout="catenary"), "droppers.first_dropper_m: only for layout: rules"),
    (lambda c: c["stitch"]["rules"][1].update(dropper_offsets_m=[9.5]), "stitch.rules[1].dropper_offsets_m"),
    (lambda c: c["stitch"]["rules"][0].update(length_m=50.0), "stitch.rules[0].length_m: 50 m is not shorter"),
    (lambda c: c["stitch"]["rules"].reverse(), "stitch.rules: min_span_m must be strictly increasing"),
    (lambda c: c["presag"].update(mm=20.0), "presag: give exactly one of mm and fraction_of_span"),
    (lambda c: c["presag"].update(definition="sine"), "presag.definition: must be one of"),
    (lambda c: c["overlaps"].update(spans=[2, 3]), "overlaps.spans[0]: must be in 3..5"),
    (lambda c: c["overlaps"].update(spans=6), "overlaps.spans: must be in 3..5"),
    (lambda c: c["overlaps"].update(raise_at_anchor_m=0.01), "overlaps.raise_at_anchor_m: 0.01 m is below"),
    (lambda c: c["tolerances"].update(span_length_m=[1.0, 2.0]), "tolerances.span_length_m: needs [minus <= 0"),
    (lambda c: c["tolerances"].update(dropper_position_sigma_m=-0.1), "tolerances.dropper_position_sigma_m: must be >= 0"),
    (lambda c: c["tolerances"]["contact_wire_height"].update(sigma="1 cm"), "tolerances.contact_wire_height.sigma: unknown key"),
    (lambda c: c["tolerances"].update(tension_pct=50.0), "tolerances.tension_pct: must be <= 20"),
])
def test_bad_line_config_one_line_error(tmp_path, re_cat, mutate, fragment):
    data = raw("realistic")
    mutate(data)
    path = write(tmp_path, data)
    with pytest.raises(ConfigError) as exc:
        load_line(path, catenary=re_cat)
    msg = str(exc.value)
    assert "bad.yaml" in msg and fragment in msg, msg
    assert "\n" not in msg


def test_stitch_needs_a_stitch_wire(tmp_path):
    data = raw("realistic")
    data["catenary"] = "en50318"  # no stitch_wire section
    with pytest.raises(ConfigError, match=r"bad.yaml: stitch: catenary 'en50318' has no stitch_wire"):
        load_line(write(tmp_path, data))
    data["catenary"] = "no_such_catenary"
    with pytest.raises(ConfigError, match=r"bad.yaml: catenary: unknown catenary config 'no_such_catenary'"):
        load_line(write(tmp_path, data))


@pytest.mark.parametrize("mutate, option", [
    (lambda c: c["tolerances"].update(dropper_position_sigma_m=6.0), "tolerances.dropper_position_sigma_m"),
    (lambda c: (c["stitch"]["rules"][0].update(length_m=43.9), c["spans"].update(values_m=[45.0], probabilities=[1.0])),
     "stitch.rules"),  # two 43.9 m stitch wires meet in a 45 m span made shorter by the span tolerance
    (lambda c: c["droppers"]["between"][2].update(count=20), "droppers.between"),
])
def test_bad_result_one_line_error(tmp_path, re_cat, mutate, option):
    data = raw("realistic")
    mutate(data)
    cfg = load_line(write(tmp_path, data), catenary=re_cat)
    with pytest.raises(ConfigError) as exc:
        for seed in range(5):
            generate_line(cfg, seed, 3_000.0)
    msg = str(exc.value)
    assert msg.startswith(str(cfg["_source"])) and option in msg and "\n" not in msg, msg


# ----------------------------------------------------------------------------- JSON and CLI
def test_json_keys(realistic):
    j = generate_line(realistic, 3, 3_000.0).to_json()
    json.dumps(j)
    assert {"length_m", "sections", "overlaps", "seed", "masts_m"} <= set(j)
    s = j["sections"][1]
    assert {"start_m", "end_m", "spans_m", "design_spans_m", "span_deviation_m", "supports", "droppers",
            "stitches", "contact_tension_N", "messenger_tension_N"} <= set(s)
    assert {"x_m", "design_x_m", "dx_m", "height_m", "design_height_m", "dz_m", "span"} <= set(s["droppers"][0])
    assert {"x_m", "height_m", "dz_m", "steady_arm_scale"} <= set(s["supports"][0])
    st = s["stitches"][0]
    assert {"support_m", "start_m", "end_m", "length_m", "tension_N", "droppers"} <= set(st)
    assert {"x_m", "dx_m", "height_m", "dz_m"} <= set(st["droppers"][0])
    assert {"start_m", "end_m", "mid_m", "spans", "sections"} <= set(j["overlaps"][0])
    assert len(s["spans_m"]) == len(s["supports"]) - 1


def test_cli_line_writes_files(tmp_path, capsys):
    out = tmp_path / "line"
    assert main(["line", "--config", "ideal", "--seed", "2", "--length-km", "1.5", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["sections"] >= 2 and summary["length_m"] >= 1500.0
    assert {p.name for p in out.iterdir()} >= {"line.json", "line.png", "summary.json"}
    j = json.loads((out / "line.json").read_text())
    assert j["length_m"] == summary["length_m"] and len(j["overlaps"]) == summary["overlaps"]
    assert main(["line", "--config", "ideal", "--out", str(out)]) == 2  # another run's results
    assert "--overwrite" in capsys.readouterr().err
    assert main(["line", "--config", "ideal", "--out", str(out), "--overwrite"]) == 0


@pytest.mark.parametrize("args, fragment", [
    (["--length-km", "0.5"], "--length-km must be in 0.6..60 km"),
    (["--length-km", "61"], "--length-km must be in 0.6..60 km"),
    (["--length-km", "x"], "--length-km"),
    (["--seed", "-1"], "--seed"),
    (["--config", "no_such_line"], "unknown line config 'no_such_line'"),
    (["--colour", "red"], "unrecognized arguments"),
])
def test_cli_line_bad_args_exit_2(tmp_path, capsys, args, fragment):
    argv = ["line", "--config", "ideal", "--out", str(tmp_path / "o")] + args
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err


# ----------------------------------------------------------------------------- static elasticity
@pytest.mark.skipif(not HAS_RE330, reason="configs/catenary/re330_like.yaml not there yet")
def test_cli_line_elasticity_summary(tmp_path, capsys):
    out = tmp_path / "line"
    assert main(["line", "--config", "realistic", "--seed", "0", "--length-km", "3", "--out", str(out),
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    el = summary["elasticity"]
    assert {"min_mm_per_N", "max_mm_per_N", "nonuniformity_pct", "per_section"} <= set(el)
    assert "profiles" not in el  # the profiles are in elasticity.json
    assert 0 < el["min_mm_per_N"] < el["max_mm_per_N"] and 0 < el["nonuniformity_pct"] < 100
    assert len(el["per_section"]) == summary["sections"]
    line = json.loads((out / "line.json").read_text())
    for p, sec in zip(el["per_section"], line["sections"]):
        assert 0 < p["min_mm_per_N"] <= p["mean_mm_per_N"] <= p["max_mm_per_N"]
        assert el["min_mm_per_N"] <= p["min_mm_per_N"] and p["max_mm_per_N"] <= el["max_mm_per_N"]
        # the anchor spans are skipped: from the second support to the last but one
        assert p["start_m"] == sec["supports"][1]["x_m"] and p["end_m"] == sec["supports"][-2]["x_m"]
        assert p["points"] >= (p["end_m"] - p["start_m"]) / 1.0
        run = p["in_running"]
        assert p["start_m"] <= run["start_m"] < run["end_m"] <= p["end_m"]
    full = json.loads((out / "elasticity.json").read_text())
    assert [len(q["x_m"]) for q in full["profiles"]] == [p["points"] for p in el["per_section"]]
    assert {"elasticity.json", "elasticity.png", "summary.json"} <= {p.name for p in out.iterdir()}


@pytest.mark.skipif(not HAS_RE330, reason="configs/catenary/re330_like.yaml not there yet")
def test_line_elasticity_stitch_wires_make_it_more_uniform_and_it_is_fast():
    import dataclasses
    import time

    from cpvt_env.catenary import without_stitch
    from cpvt_env.line import line_elasticity

    line = generate_line(load_line("realistic"), 0, 3_000.0)
    t0 = time.process_time()  # CPU time: not inflated by other jobs on the machine
    st = line_elasticity(line, 0.5)
    cpu = time.process_time() - t0
    assert cpu < 20.0, f"{cpu:.1f} s CPU for the elasticity of a 3 km line"  # about 3-4 s measured
    bare = dataclasses.replace(line, sections=[without_stitch(s) for s in line.sections[:1]])
    un = line_elasticity(bare, 0.5)
    assert st["per_section"][0]["nonuniformity_pct"] < 0.6 * un["per_section"][0]["nonuniformity_pct"]
    assert st["nonuniformity_pct"] < un["nonuniformity_pct"]
    # the stitch wire softens the wire at the supports: the minimum rises
    assert st["per_section"][0]["min_mm_per_N"] > un["per_section"][0]["min_mm_per_N"]


def test_ideal_line_elasticity_is_en50318s():
    """The ideal line's sections are the EN 50318 catenary: their central spans' elasticity is
    that of `cpvt elasticity` (within the sampling of the two grids)."""
    from cpvt_env.elasticity import elasticity
    from cpvt_env.line import line_elasticity

    ref = elasticity("en50318", points=121)
    el = line_elasticity(generate_line(load_line("ideal"), 0, 600.0), 0.5, step_m=0.5)
    p = el["per_section"][0]
    assert p["min_mm_per_N"] == pytest.approx(ref["min_mm_per_N"], rel=0.01)
    assert p["max_mm_per_N"] == pytest.approx(ref["max_mm_per_N"], rel=0.01)


# ----------------------------------------------------------------------------- correlated contact-wire height
def _height_samples(line):
    """Per section: positions and height deviations of every support and dropper, in x order."""
    out = []
    for sec, dev in zip(line.sections, line.deviations):
        x = np.concatenate([sec.supports_m, sec.droppers_m] + [s.droppers_m for s in sec.stitches])
        dz = np.concatenate([dev["support_dz_m"], dev["dropper_dz_m"]] + [s["dz_m"] for s in dev["stitches"]])
        order = np.argsort(x, kind="stable")
        out.append((x[order], dz[order]))
    return out


def _with_height(cfg, **hz):
    out = copy.deepcopy(cfg)
    out["tolerances"]["contact_wire_height"] = {"model": "independent", "sigma_m": 0.0,
                                                "correlation_length_m": None, "limit_m": 0.03, **hz}
    return out


def test_realistic_uses_the_correlated_height_model(realistic, re_cat):
    from cpvt_env.line import validate_line

    hz = realistic["tolerances"]["contact_wire_height"]
    assert hz["model"] == "psd" and hz["sigma_m"] == 0.01 and hz["correlation_length_m"] == 30.0
    assert hz["limit_m"] == 0.03
    data = raw("realistic")
    data["tolerances"]["contact_wire_height"] = {"sigma_m": 0.002, "limit_m": 0.03}
    assert validate_line(data, "x.yaml", re_cat)["tolerances"]["contact_wire_height"]["model"] == "independent"


def test_correlated_height_rms_and_neighbour_correlation(realistic):
    """RMS: over ~21 km of wire (sections and overlaps) the sample variance of a process with
    covariance exp(-r^2/(2 ell^2)) has a relative std of about sqrt(2 sqrt(pi) ell / L) = 7 %, i.e. 3.5 %
    on the RMS; clipping at 3 sigma removes 0.3 %: +-12 % is over 3 standard errors. Neighbours:
    consecutive points (supports, droppers, stitch droppers) are at most d_max apart; the profile gives
    them the correlation exp(-d^2/(2 ell^2)) >= exp(-d_max^2/(2 ell^2)) (0.94 at 10.5 m, ell 30 m); the
    estimate over thousands of pairs is allowed 0.03 below that. The independent model's neighbours
    are uncorrelated (|r| < 0.1)."""
    hz = realistic["tolerances"]["contact_wire_height"]
    sig, ell = hz["sigma_m"], hz["correlation_length_m"]
    line = generate_line(realistic, 3, 20_000.0)
    samples = _height_samples(line)
    dz = np.concatenate([s[1] for s in samples])
    assert np.abs(dz).max() <= hz["limit_m"]
    assert 0.88 * sig < np.sqrt(np.mean(dz ** 2)) < 1.12 * sig
    a = np.concatenate([s[1][:-1] for s in samples])
    b = np.concatenate([s[1][1:] for s in samples])
    gap = np.concatenate([np.diff(s[0]) for s in samples])
    d_max = gap.max()
    assert 0.0 < gap.min() and d_max < 12.0
    bound = float(np.exp(-d_max ** 2 / (2 * ell ** 2)))
    assert np.corrcoef(a, b)[0, 1] > bound - 0.03
    ind = generate_line(_with_height(realistic, sigma_m=0.01), 3, 20_000.0)
    si = _height_samples(ind)
    ai = np.concatenate([s[1][1:-2] for s in si])  # interior supports and droppers (anchors are zero here)
    bi = np.concatenate([s[1][2:-1] for s in si])
    assert abs(np.corrcoef(ai, bi)[0, 1]) < 0.1


def test_correlated_height_same_seed_same_profile(realistic):
    a, b = generate_line(realistic, 11, 3_000.0), generate_line(realistic, 11, 3_000.0)
    for da, db in zip(_height_samples(a), _height_samples(b)):
        assert np.array_equal(da[1], db[1]) and np.any(da[1] != 0.0)
    c = generate_line(realistic, 12, 3_000.0)
    assert not np.array_equal(a.deviations[0]["dropper_dz_m"][:10], c.deviations[0]["dropper_dz_m"][:10])
    # the profile at a point does not depend on where the line ends: a longer line keeps the first sections
    d = generate_line(realistic, 11, 6_000.0)
    for k in range(len(a.sections) - 1):
        assert np.array_equal(a.deviations[k]["dropper_dz_m"], d.deviations[k]["dropper_dz_m"])
        assert np.array_equal(a.deviations[k]["support_dz_m"], d.deviations[k]["support_dz_m"])


def test_overlap_wires_have_their_own_profiles(realistic):
    line = generate_line(realistic, 4, 3_000.0)
    A, B = line.sections[0], line.sections[1]
    n = line.overlap_spans[0]
    za, zb = line.deviations[0]["support_dz_m"][-(n + 1):], line.deviations[1]["support_dz_m"][:n + 1]
    assert np.array_equal(A.supports_m[-(n + 1):], B.supports_m[:n + 1]) and not np.allclose(za, zb)


def test_height_model_does_not_change_other_draws(realistic):
    ind = _with_height(realistic, sigma_m=0.002)
    a, b = generate_line(ind, 6, 5_000.0), generate_line(realistic, 6, 5_000.0)
    assert np.array_equal(a.masts_m, b.masts_m) and np.array_equal(a.design_spans_m, b.design_spans_m)
    assert len(a.sections) == len(b.sections)
    for sa, sb, da, db in zip(a.sections, b.sections, a.deviations, b.deviations):
        assert np.array_equal(sa.droppers_m, sb.droppers_m)
        assert np.array_equal(sa.steady_arm_scale, sb.steady_arm_scale)
        assert sa.contact_tension_N == sb.contact_tension_N and sa.messenger_tension_N == sb.messenger_tension_N
        assert [s.tension_N for s in sa.stitches] == [s.tension_N for s in sb.stitches]
        assert [s["dx_m"].tolist() for s in da["stitches"]] == [s["dx_m"].tolist() for s in db["stitches"]]
        assert not np.array_equal(da["dropper_dz_m"], db["dropper_dz_m"])
    # and the independent model's draws are what they were before the psd model existed
    c = generate_line(_with_height(realistic, sigma_m=0.002, model="independent"), 6, 5_000.0)
    assert np.array_equal(a.deviations[1]["dropper_dz_m"], c.deviations[1]["dropper_dz_m"])


@pytest.mark.parametrize("hz, fragment", [
    ({"model": "psd", "sigma_m": 0.01}, "contact_wire_height.correlation_length_m: missing key (needed by model: psd)"),
    ({"sigma_m": 0.01, "correlation_length_m": 30.0}, "contact_wire_height.correlation_length_m: only for model: psd"),
    ({"model": "fractal", "sigma_m": 0.01}, "contact_wire_height.model: must be one of independent, psd"),
    ({"model": "psd", "sigma_m": 0.01, "correlation_length_m": 0.0}, "correlation_length_m: must be > 0"),
])
def test_bad_height_model_one_line_error(tmp_path, re_cat, hz, fragment):
    data = raw("realistic")
    data["tolerances"]["contact_wire_height"] = hz
    with pytest.raises(ConfigError) as exc:
        load_line(write(tmp_path, data), catenary=re_cat)
    assert fragment in str(exc.value) and "\n" not in str(exc.value), str(exc.value)


@pytest.mark.skipif(not HAS_RE330, reason="configs/catenary/re330_like.yaml not there yet")
@pytest.mark.parametrize("seeds", [range(0, 5), range(5, 10)])
def test_realistic_correlated_heights_build(seeds):
    """Shape finding holds every section of realistic seeds 0..9 (3 km) in tension with the
    correlated heights (the independent model at sigma 2 mm failed seeds 12, 18, 24, 37 of 0..39)."""
    from cpvt_env.catenary import build_catenary_layout

    cfg = load_line("realistic")
    assert cfg["tolerances"]["contact_wire_height"]["model"] == "psd"
    for seed in seeds:
        for sec in generate_line(cfg, seed, 3_000.0).sections:
            assert build_catenary_layout(sec, 0.5).dropper_tension0.min() > 0, (seed, sec.name)
