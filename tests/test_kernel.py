"""The compiled kernel against the independent reference integrator, with
contact loss and slack droppers actually occurring."""

from contextlib import nullcontext

import numpy as np
import pytest

from cpvt_env.simulation import Simulation, get_system

from conftest import modified
from reference_stepper import reference_run


def short_system(en_cat, en_pan, sim_default, uplift_N):
    cat = modified(en_cat, **{"spans.number": 3})
    pan = modified(en_pan, static_uplift_N=uplift_N)
    sim = modified(sim_default, element_length_m=1.0)
    return get_system(cat, pan, sim)


@pytest.mark.parametrize(
    "uplift_N, speed_kmh, expect",
    [(120.0, 300.0, "plain"), (40.0, 380.0, "loss"), (400.0, 300.0, "slack")],
)
def test_kernel_matches_reference(en_cat, en_pan, sim_default, uplift_N, speed_kmh, expect):
    system = short_system(en_cat, en_pan, sim_default, uplift_N)
    n_steps = 1200
    with pytest.warns(UserWarning) if speed_kmh > 0.7 * 438.2 else nullcontext():
        sim = Simulation(system, speed_kmh, start_m=10.0)
    sim.advance(n_steps)
    h = sim.histories()
    lam_ref, head_ref = reference_run(system, speed_kmh / 3.6, 10.0, n_steps)
    scale = np.abs(lam_ref).max()
    assert np.abs(h["contact_force_N"] - lam_ref).max() < 1e-7 * scale
    assert np.abs(h["panto_disp_m"][:, 0] - head_ref).max() < 1e-9
    if expect == "loss":
        assert np.count_nonzero(lam_ref == 0.0) > 5
    if expect == "slack":
        assert h["slack_droppers"].max() >= 1
    if expect == "plain":
        assert np.all(lam_ref > 0)


def test_active_set_iterations_converge(en_cat, en_pan, sim_default):
    system = short_system(en_cat, en_pan, sim_default, 400.0)
    sim = Simulation(system, 300.0, start_m=10.0)
    sim.advance(1500)
    it = sim.histories()["iterations"]
    assert it.min() >= 1 and it.max() <= 10
    assert it.mean() < 1.5


@pytest.mark.parametrize("uplift_N, x0", [(120.0, 10.0), (400.0, 65.0), (900.0, 90.0)])
def test_static_start_is_an_equilibrium(en_cat, en_pan, sim_default, uplift_N, x0):
    """The start state balances K u against contact and slack-dropper forces."""
    system = short_system(en_cat, en_pan, sim_default, uplift_N)
    S = system.new_state(300 / 3.6, x0)
    cat, pan = system.cat, system.panto
    dofs, N = cat.shape_at(x0)
    lam = S.c_lam[0]
    f = np.zeros(cat.n_dof)
    f[dofs] += lam * N
    lo, up = 4 * cat.dropper_nodes, 4 * cat.dropper_nodes + 2
    np.add.at(f, lo, S.c_prev)
    np.add.at(f, up, -S.c_prev)
    res_w = cat.K @ S.u - f
    res_w[cat.fixed_dofs] = 0.0
    res_p = pan.K @ S.up - S.fconst + lam * np.eye(pan.n_dof)[0]
    assert np.abs(res_w).max() < 1e-6 * uplift_N
    assert np.abs(res_p).max() < 1e-6 * uplift_N
    eps = S.c_prev  # slack droppers carry a correction; taut ones none
    assert np.all((S.slack == 1) == (eps != 0))
    if uplift_N >= 900:
        assert S.slack.sum() >= 1


def test_check_run_refuses_upper_diagonals_that_reach_past_the_last_row(en_cat, en_pan, sim_default):
    """The matvecs read row i's lower band entries from the upper diagonals (XU[d, BW+i-d]) and
    rely on zero padding columns and XU[d, BW+n-d:] = 0; a run whose storage breaks that is
    refused before the kernel."""
    from cpvt_env.kernel import check_run

    sim = Simulation(short_system(en_cat, en_pan, sim_default, 120.0), 300.0, start_m=10.0)
    Ds, Ss, Hs, A, L = sim.run_tuple()
    check_run(Ds, Ss, Hs, A, L)
    for name in ("MU", "KU"):
        for col in (-1, 0):  # the last column of diagonal 3, a padding column
            bad = getattr(Ds[0], name).copy()
            bad[3, col] = 1.0
            with pytest.raises(ValueError, match=f"{name}: the padding columns and the last d columns"):
                check_run((Ds[0]._replace(**{name: bad}),) + tuple(Ds[1:]), Ss, Hs, A, L)
