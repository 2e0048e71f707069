"""Static state after shape finding."""

import numpy as np
import pytest

from cpvt_env.catenary import build_catenary, design_presag, static_check

from conftest import modified


@pytest.mark.parametrize("presag_mm, load", [(0.0, "carried"), (55.0, "carried"), (30.0, "none")])
def test_shape_finding_matches_design(en_cat, presag_mm, load):
    cfg = modified(en_cat, presag_mm=presag_mm, **{"steady_arm.static_load": load})
    cat = build_catenary(cfg, 0.5)
    nodes = cat.dropper_nodes
    design = design_presag(cfg, cat.x[nodes])
    assert np.abs(cat.z_contact[nodes, 0] - design).max() < 1e-3
    if load == "carried":
        sup = cat.support_nodes
        assert np.abs(cat.z_contact[sup, 0]).max() < 1e-3
    # independent check: the dynamic model (droppers as springs with their unstretched
    # lengths) under gravity alone reproduces the same contact-wire heights everywhere
    z = static_check(cat)
    assert np.abs(z - cat.z_contact[:, 0]).max() < 1e-3
    assert np.all(cat.dropper_tension0 > 0)
    assert np.all(cat.dropper_length > 0)


def test_weight_is_carried(en_cat):
    """Dropper tensions + steady-arm forces + messenger support reactions carry the whole weight."""
    cat = build_catenary(en_cat, 0.5)
    from cpvt_env.catenary import G
    L = en_cat["spans"]["length_m"] * en_cat["spans"]["number"]
    dr = en_cat["droppers"]
    weight_cw = (en_cat["contact_wire"]["mass_per_length_kg_per_m"] * L
                 + len(cat.dropper_nodes) * (dr["clamp_mass_contact_kg"] + 0.5 * dr["mass_kg"])) * G
    # contact wire: droppers + steady arms + the two anchors carry it
    # (the anchors take only the half element next to them: compare within 2 %)
    carried = cat.dropper_tension0.sum() + cat.steady_arm_force0.sum()
    assert carried == pytest.approx(weight_cw, rel=0.02)


def test_elasticity_is_physical(en_cat, sim_default):
    from cpvt_env.simulation import get_system
    system = get_system(en_cat, __import__("cpvt_env").config.load_config("pantograph", "en50318"), sim_default)
    L = en_cat["spans"]["length_m"]
    x_sup, x_mid = 5 * L, 5.5 * L
    e_sup, e_mid = system.static_flexibility(x_sup), system.static_flexibility(x_mid)
    assert 0 < e_sup < e_mid  # stiffer at the support than at mid-span
    assert 0.1e-3 < e_mid < 2e-3  # 0.1–2 mm/N: the range of real catenaries


def test_elasticity_along_a_span_against_the_taut_string_estimate(tmp_path, capsys):
    """cpvt elasticity on EN 50318: symmetric about mid-span (symmetric droppers, supports and
    steady arms), and at mid-span (a dropper) close to two taut strings in parallel,
    L / (4 (T_c + T_m)), plus the messenger supports' springs (half the force on each):
    0.427 mm/N. The model is softer, not stiffer: the 300 N/m steady arms let the contact
    wire rise at the supports, which the parallel-string picture pins; its bending
    stiffness is small. So the model's value lies above the estimate, within 20 %
    (measured 0.463 mm/N, +8 %)."""
    import json

    import numpy as np

    from cpvt_env.cli import main
    from cpvt_env.elasticity import elasticity

    r = elasticity("en50318", 121)
    e = np.array(r["elasticity_mm_per_N"])
    assert np.abs(e - e[::-1]).max() < 1e-9 * e.max()
    estimate = (60.0 / (4 * (20000.0 + 16000.0)) + 1.0 / (2 * 50000.0)) * 1e3
    assert 1.0 < e[60] / estimate < 1.2
    # softest near mid-span, stiffest near a support (at its first dropper, 5 m in: the contact wire
    # itself rests on a 300 N/m steady arm at the support)
    assert 40 <= e.argmax() <= 80 and min(e.argmin(), 120 - e.argmin()) <= 12
    assert r["nonuniformity_pct"] == pytest.approx(100 * (e.max() - e.min()) / (e.max() + e.min()))
    assert main(["elasticity", "--catenary", "en50318", "--points", "31", "--json", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["x_m"]) == 31 and (tmp_path / "elasticity.png").is_file()
    assert main(["elasticity", "--points", "2", "--out", str(tmp_path / "b")]) == 2
