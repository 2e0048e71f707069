"""Runs along whole lines: tension sections streamed through the compiled driver."""

import dataclasses

import numpy as np
import pytest

from cpvt_env.errors import InputError
from cpvt_env.line import generate_line, load_line
from cpvt_env.line_sim import OVERLAP_WINDOW_M, LineSimulation
from cpvt_env.simulation import resolve_configs, simulate


@pytest.fixture(scope="module")
def configs():
    _, pan, sim = resolve_configs("en50318", "en50318", "default")
    return pan, sim


@pytest.fixture(scope="module")
def ideal3():
    """Three 10-span EN 50318 sections with two 3-span overlaps (1260 m)."""
    return generate_line(load_line("ideal"), seed=0, length_m=1200.0)


def test_ideal_10_span_line_is_the_en50318_run_bit_for_bit(configs):
    pan, sim = configs
    line = generate_line(load_line("ideal"), seed=0, length_m=600.0)
    ls = LineSimulation(line, pan, sim, 300.0, start_m=0.0)
    ls.run()
    ref = simulate("en50318", "en50318", 300.0).histories["contact_force_N"]
    F = ls.force(0)
    m = min(len(F), len(ref))
    assert m > 7000
    assert np.array_equal(F[:m], ref[:m])


def test_streamed_sections_equal_all_sections_simulated_throughout(configs, ideal3):
    """Joining a section just before it can be touched and dropping it once it cannot be
    reached again is exact: the run equals one that simulates every section all along."""
    pan, sim = configs
    a = LineSimulation(ideal3, pan, sim, 300.0)
    assert a.run().info["section_builds"] == len(ideal3.sections)  # each built once, when first needed
    b = LineSimulation(ideal3, pan, sim, 300.0, streaming=False)
    b.run()
    assert len(a.stack_log) > 2 and a.n_slots < b.n_slots == 3
    assert len(a._systems) <= a.n_slots < len(b._systems)  # the streamed run released the sections behind
    assert np.array_equal(a.force(0), b.force(0))
    assert np.array_equal(a.wire_forces(0), b.wire_forces(0))


def test_a_section_alone_equals_the_section_inside_the_line(configs, ideal3):
    """Section 0 simulated on its own gives the line run's force until the pantograph
    reaches the overlap, where the next section's wire can first touch it."""
    pan, sim = configs
    sec0 = ideal3.sections[0]
    alone = dataclasses.replace(ideal3, sections=[sec0], overlaps=[], overlap_spans=[],
                                masts_m=ideal3.masts_m[ideal3.masts_m <= sec0.end_m + 1e-9],
                                section_masts=ideal3.section_masts[:1], deviations=ideal3.deviations[:1],
                                design=ideal3.design[:1])
    a = LineSimulation(alone, pan, sim, 250.0)
    a.run()
    b = LineSimulation(ideal3, pan, sim, 250.0)
    b.run()
    x = a.hist.x[:a.steps_done]
    first_touch = np.nonzero(b.wire_forces(0)[:, 1] > 0.0)[0][0]
    assert b.hist.x[first_touch] > ideal3.overlaps[0][0]  # the second wire is touched inside the overlap
    before = x < b.hist.x[first_touch]
    assert before.sum() > 5000
    assert np.array_equal(a.force(0)[before], b.force(0)[:len(x)][before])


@pytest.fixture(scope="module")
def nominal2():
    """A nominal Re330-like line (no tolerances): two stitched tension sections, one overlap."""
    line = generate_line(load_line("re330_nominal"), seed=3, length_m=2400.0)
    assert len(line.sections) == 2
    return line


@pytest.mark.parametrize("speed", [250.0, 300.0])
def test_overlap_passage_on_a_nominal_line(configs, nominal2, speed):
    """Contact is kept through the overlap; the head touches both wires only inside it and
    passes to the in-running wire for good (``handover_m``: from there on that wire carries
    more) within a span of the crossing point, where the head has reached the in-running
    wire's static height."""
    pan, sim = configs
    res = LineSimulation(nominal2, pan, sim, speed).run()
    (s_m, e_m, mid_m), = nominal2.overlaps
    o = res.overlaps[0]["pantographs"][0]
    assert o["loss_steps"] == 0
    assert s_m < o["in_running_first_touch_m"] <= o["handover_m"] <= o["out_of_running_last_touch_m"] < e_m
    assert 0.0 < o["both_wires_length_m"] < e_m - s_m
    span = float(np.max(nominal2.spans_m))
    # measured on this line: 28 m after the crossing point at 250 km/h, 51 m at 300 km/h (the uplifted
    # out-of-running wire keeps the head longer at speed; its rise past the crossing is only 0.05 m)
    assert mid_m - span < o["handover_m"] < mid_m + span
    # the head has risen to the in-running wire's static height (that wire then deflects a few cm)
    assert -0.005 < o["handover_head_height_m"] - o["handover_wire_height_m"] < 0.05
    assert 0.0 < o["min_N"] < o["max_N"]
    met = res.pantographs[0]["metrics"]
    assert met["loss_pct"] == 0.0 and 80.0 < met["mean_N"] < 160.0
    assert res.info["analysis_m"][0] >= nominal2.sections[0].start_m + 2 * 45.0


def test_two_pantographs_on_a_line(configs, ideal3):
    pan, sim = configs
    ls = LineSimulation(ideal3, pan, sim, 250.0, pantographs=2, spacing_m=200.0)
    res = ls.run()
    lead, trail = res.pantographs
    assert trail["offset_m"] == 200.0 and lead["analysis_m"] == trail["analysis_m"]
    assert trail["metrics"]["std_N"] > 0.0 and lead["metrics"]["std_N"] > 0.0
    assert len(res.sections) == 3 and all(p is not None for p in res.sections[1]["pantographs"])


@pytest.mark.parametrize("kw, match", [
    ({"speed_kmh": -1.0}, "speed_kmh"),
    ({"speed_kmh": 300.0, "pantographs": 0}, "pantographs"),
    ({"speed_kmh": 300.0, "pantographs": 2, "spacing_m": 0.0}, "spacing_m"),
    ({"speed_kmh": 300.0, "start_m": -5.0}, "start_m"),
    ({"speed_kmh": 300.0, "pantographs": 2, "spacing_m": 2000.0}, "too short"),
])
def test_bad_line_run_inputs(configs, ideal3, kw, match):
    pan, sim = configs
    with pytest.raises(InputError, match=match):
        LineSimulation(ideal3, pan, sim, **kw).check_analysable()


@pytest.mark.parametrize("catenary", ["en50318", "re330_like"])
def test_inverse_windows_by_selected_inversion_equal_triangular_solves(catenary):
    """The inverse-column windows the systems use (the band of the inverse by selected
    inversion) are those of triangular solves, whole-structure and on patches: the same half
    width and window starts; values to rounding (measured: 4.6e-16 of a column's peak at
    most), checked against the windows' own truncation level, 1e-14 of the peak."""
    from cpvt_env.simulation import get_system
    from cpvt_env.system import WINDOW_TOL

    cat, pan, sim = resolve_configs(catenary, "en50318", "default")
    local = get_system(cat, pan, sim)
    import scipy.linalg as sla

    from cpvt_env.fem import to_banded
    st, ga, dt = local.structure, local.ga, local.dt
    bwk = local.data.Lrow.shape[0] - 1
    Mb, Kb = to_banded(st.M, bwk), to_banded(st.K, bwk)
    a, b = st.rayleigh
    Ab = ga.effective(Mb, a * Mb + b * Kb, Kb, dt)
    Ab[0, st.fixed_dofs] = 1.0
    Lb = sla.cholesky_banded(Ab, lower=True)
    whole = local._inverse_windows_by_solves(Lb, None)
    patches = local._inverse_windows_by_solves(Lb, Ab)
    for ref in (whole, patches):
        Zc_start, Zc, Zd_start, Zd, half = ref
        assert half == local.window_half_width
        assert np.array_equal(local.data.Zc_start, Zc_start) and np.array_equal(local.data.Zd_start, Zd_start)
        for mine, r in ((local.data.Zc, Zc), (local.data.Zd, Zd)):
            peak = np.abs(r).reshape(len(r), -1).max(axis=1)
            err = np.abs(mine - r).reshape(len(r), -1).max(axis=1)
            assert np.all(err <= WINDOW_TOL * peak)
    for x, y in zip(whole[:4], patches[:4]):  # the patches give the whole solves' bits
        assert np.array_equal(x, y)


def test_windowed_mode_against_whole_sections(configs, nominal2):
    """The windowed mode (450 m ahead, 250 m behind, absorbing ends) against whole sections
    at 300 km/h: the mean within 0.1 % and sigma within 1 %. The extremes are NOT within
    1 % (measured on this line: max -0.4 %, min +5.6 % at the overlap; clamped ends: +0.4 %
    and +10.4 %; docs/validation.md): the waves the window drops (those beyond its ends,
    and those an anchor ahead would have sent back) do not come back to the pantograph, so
    the exact mode stays the default."""
    pan, sim = configs
    whole = LineSimulation(nominal2, pan, sim, 300.0)
    exact = whole.run()
    win = LineSimulation(nominal2, pan, sim, 300.0, window=(450.0, 250.0)).run()
    assert win.info["n_dof_max"] < exact.info["n_dof_max"]
    assert win.info["stack_changes"] > exact.info["stack_changes"]
    m, e = win.pantographs[0]["metrics"], exact.pantographs[0]["metrics"]
    assert abs(m["mean_N"] / e["mean_N"] - 1) < 1e-3
    assert abs(m["std_N"] / e["std_N"] - 1) < 0.01


def test_window_option_checked(configs, nominal2):
    pan, sim = configs
    for bad in ("open", None, 1):
        with pytest.raises(InputError, match="window_ends must be one of absorbing, clamped"):
            LineSimulation(nominal2, pan, sim, 300.0, window=(300.0, 300.0), window_ends=bad)
    with pytest.raises(InputError, match="window_ends needs window"):
        LineSimulation(nominal2, pan, sim, 300.0, window_ends="clamped")
    for bad in ((100.0, 300.0), (300.0,), "wide", (float("nan"), 300.0)):
        with pytest.raises(InputError, match="window"):
            LineSimulation(nominal2, pan, sim, 300.0, window=bad)
    with pytest.raises(InputError, match="streaming"):
        LineSimulation(nominal2, pan, sim, 300.0, window=(300.0, 300.0), streaming=False)


def test_cli_simulate_line_writes_results(tmp_path, capsys):
    import json

    from cpvt_env.cli import main

    out = tmp_path / "run"
    assert main(["simulate", "--line", "ideal", "--length-km", "0.6", "--speed", "250", "--out", str(out),
                 "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert {"pantographs", "sections", "overlaps", "simulated_s", "wall_s", "build_s", "info"} <= set(res)
    met = res["pantographs"][0]["metrics"]
    assert {"mean_N", "std_N", "max_N", "min_N", "loss_pct", "raw_std_N"} <= set(met)
    assert res["wall_s"] >= res["build_s"] > 0 and res["simulated_s"] > 5.0
    assert res["info"]["line"]["sections"] == 1 and res["overlaps"] == []
    for name in ("line_run.json", "line_run.npz", "line_run.csv", "line_run.png"):
        assert (out / name).stat().st_size > 0
    # a second run into the same directory is refused without --overwrite
    assert main(["simulate", "--line", "ideal", "--length-km", "0.6", "--speed", "250", "--out", str(out)]) == 2


@pytest.mark.parametrize("args, fragment", [
    (["--line", "ideal", "--length-km", "0.5"], "--length-km"),
    (["--line", "ideal", "--window", "100,100"], "--window"),
    (["--line", "ideal", "--window", "300"], "--window"),
    (["--line", "nope"], "unknown line config"),
    (["--line", "ideal", "--catenary", "re330_like"], "--catenary does not apply"),
    (["--line", "ideal", "--vehicle", "ave_s103"], "--vehicle does not apply"),
    (["--length-km", "3"], "--length-km needs --line"),
    (["--window", "300,300"], "--window needs --line"),
    (["--window-ends", "clamped"], "--window-ends needs --line"),
    (["--line", "ideal", "--window-ends", "clamped"], "--window-ends needs --window"),
    (["--line", "ideal", "--window", "300,300", "--window-ends", "open"], "--window-ends"),
    (["--line", "ideal", "--pantographs", "3", "--spacing-m", "400"], "too short"),
])
def test_cli_simulate_line_bad_args_exit_2(tmp_path, capsys, args, fragment):
    from cpvt_env.cli import main

    assert main(["simulate", "--speed", "300", "--out", str(tmp_path / "o")] + args) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err


def test_closed_loop_on_a_line_equals_the_simulation_api(configs):
    """A feedback law through advance / measurements / set_command on the 10-span ideal line
    gives exactly what the same law gives through Simulation on the EN 50318 system."""
    from cpvt_env.simulation import ActuatorSpec, Simulation, get_system, resolve_configs as rc

    pan, sim = configs
    spec = ActuatorSpec(dof=0, delay_steps=5, lag_s=0.01)
    line = generate_line(load_line("ideal"), seed=0, length_m=600.0)
    ls = LineSimulation(line, pan, sim, 280.0, start_m=0.0, actuators=[spec])
    ref = Simulation(get_system(*rc("en50318", "en50318", "default")), 280.0, start_m=0.0, actuators=[spec])
    for _ in range(600):
        for run in (ls, ref):
            m = run.measurements(0)
            run.set_command(-0.5 * (m.contact_force_N - 120.0) - 2.0 * m.head_vel_m_s)
            run.advance(5)
        a, b = ls.measurements(0), ref.measurements(0)
        assert (a.contact_force_N, a.head_disp_m, a.frame_vel_m_s, a.x_m) == \
            (b.contact_force_N, b.head_disp_m, b.frame_vel_m_s, b.x_m)
    assert ls.actuator_force(0) == ref.actuator_force(0) != 0.0
    assert np.array_equal(ls.actuators.hist[:3000], ref.actuators.hist[:3000])


def test_line_closed_loop_inputs_checked(configs, ideal3):
    from cpvt_env.simulation import ActuatorSpec

    pan, sim = configs
    with pytest.raises(InputError, match="dof"):
        LineSimulation(ideal3, pan, sim, 300.0, actuators=[ActuatorSpec(dof=7)])
    with pytest.raises(InputError, match="subsystem"):
        LineSimulation(ideal3, pan, sim, 300.0, actuators=[ActuatorSpec(dof=0, subsystem=1)])
    ls = LineSimulation(ideal3, pan, sim, 300.0, actuators=[ActuatorSpec(dof=0)])
    for bad in (float("nan"), "10", None):
        with pytest.raises(InputError, match="command"):
            ls.set_command(bad)
    with pytest.raises(InputError, match="n_steps"):
        ls.advance(-1)
    with pytest.raises(InputError, match="pantograph"):
        ls.measurements(3)


def _free_wave_energy_left(configs, line, ends, x_pulse, direction, t_end, ell=8.0):
    """Free vibration of section 0 of ``line`` cut to supports 4 .. 12 (``ends``): a
    Gaussian pulse of width ``ell`` (m) at ``x_pulse`` (m) on the contact wire and the
    messenger together (the droppers unstrained), travelling ``direction`` (+1 to +x) at
    their common wave speed, no pantograph. Returns the window's energy at ``t_end`` (s)
    over its energy at 0."""
    import scipy.sparse as sp

    from cpvt_env.kernel import BW, Histories, advance_runs, check_run, new_run_list
    from cpvt_env.line_sim import window_piece
    from cpvt_env.simulation import _no_links

    pan, sim = configs
    run = LineSimulation(line, pan, sim, 300.0, window=(150.0, 150.0), window_ends=ends)
    sysk = run.system(0)
    piece = window_piece(sysk, 0, 4, 12, ends)
    D = piece.data._replace(c_opt=np.ones_like(piece.data.c_opt))  # the contact is off this piece: absent
    S = run._blank_state(D)
    st = sysk.structure
    cw, mw = st.wires[0], st.wires[1]
    c = np.sqrt((cw.tension + mw.tension) / (cw.mass_per_length + mw.mass_per_length))  # m/s, both wires as one
    nodes = np.arange(piece.n0, piece.n0 + len(D.xn))
    xs = st.x[nodes]
    f = 1e-4 * np.exp(-0.5 * ((xs - x_pulse) / ell) ** 2)  # m: small enough that no dropper goes slack (linear)
    fp = -f * (xs - x_pulse) / ell ** 2  # slope
    fpp = -fp * (xs - x_pulse) / ell ** 2 - f / ell ** 2
    for wire in (cw, mw):
        w, th = wire.dofs[nodes, 0] - piece.a, wire.dofs[nodes, 1] - piece.a
        S.u[w], S.u[th] = f, fp
        S.v[w], S.v[th] = -direction * c * fp, -direction * c * fpp  # u(x - c t) for +1: v = -c u'
    K = sp.csr_matrix(piece.static_stiffness(st.K))
    n = piece.n
    M = sp.diags([D.MU[0, BW:]], [0], shape=(n, n)).tolil()  # the kernel's own (cut) mass, from its band
    for d in range(1, D.MU.shape[0]):
        M.setdiag(D.MU[d, BW:BW + n - d], d)
        M.setdiag(D.MU[d, BW:BW + n - d], -d)
    M = sp.csr_matrix(M)
    dt, am, af, gm, bt, cM, cK = D.coef
    Cd = np.zeros(piece.n)
    np.add.at(Cd, D.dp_dof, D.dp_c)
    import scipy.sparse.linalg as spla

    S.a[:] = spla.spsolve(sp.csc_matrix(M), -(K @ S.u) - cM * (M @ S.v) - cK * (K @ S.v) - Cd * S.v)
    vt = S.v + (1.0 - af) * dt * (1.0 - gm) * S.a  # the predictor arrays, as the kernel's update leaves them
    S.x1[BW:BW + piece.n] = am * S.a + cM * vt
    S.x2[BW:BW + piece.n] = S.u + (1.0 - af) * (dt * S.v + dt * dt * (0.5 - bt) * S.a) + cK * vt

    def energy():
        return 0.5 * S.v @ (M @ S.v) + 0.5 * S.u @ (K @ S.u)

    e0 = energy()
    steps = int(round(t_end / sim["time_step_s"]))
    m = steps + 1
    H = Histories(t=np.zeros(m), x=np.zeros(m), lam=np.zeros((m, D.c_dof.shape[0])), y=np.zeros((m, run.body.n_dof)),
                  w=np.zeros((m, D.c_dof.shape[0])), rec=np.zeros((m, 0)), slack=np.zeros(m, np.int64),
                  iters=np.zeros(m, np.int64))
    tup = ((D,), (S,), (H,), run._actuators((), m), _no_links())
    check_run(*tup, rows=m)
    ctl = np.zeros((1, 3), np.int64)
    ctl[0, 0] = steps
    advance_runs(new_run_list(tup), ctl)
    assert ctl[0, 2] == steps and np.all(np.isfinite(S.u)) and not np.any(S.slack)
    return energy() / e0, float(xs[0]), float(xs[-1])


@pytest.mark.parametrize("direction", [-1, 1])
def test_absorbing_window_ends_let_a_wave_leave(configs, nominal2, direction):
    """A pulse (both wires, 4 m wide) in mid-span 30 m inside a window's cut, running at the
    cut, clear of the stitch wires at the supports. By 3x the time to reach the cut, the
    clamped ends have sent it back: the window keeps more than 80 % of its energy (damping
    and the scattering at the droppers take the rest). The absorbing ends (dashpots
    sqrt(T m) on each severed wire) let it go: less than half of the clamped window's energy
    is left (measured: 0.27 and 0.88; what stays was scattered back by droppers, stitch
    wire and steady arm before the pulse reached the cut)."""
    pan, sim = configs
    run = LineSimulation(nominal2, pan, sim, 300.0)
    st = run.system(0).structure
    sup = st.x[st.support_nodes]
    x_pulse = sup[4] + 30.0 if direction < 0 else sup[12] - 30.0
    cw, mw = st.wires[0], st.wires[1]
    c = np.sqrt((cw.tension + mw.tension) / (cw.mass_per_length + mw.mass_per_length))
    t_end = 3 * 30.0 / c
    left = {ends: _free_wave_energy_left(configs, nominal2, ends, x_pulse, direction, t_end, ell=4.0)[0]
            for ends in ("absorbing", "clamped")}
    assert left["clamped"] > 0.8, left
    assert left["absorbing"] < 0.5 * left["clamped"], left


def test_line_mesh_converged_at_the_default_element_length(configs):
    """Mesh convergence on a stitched line with tolerances and an overlap (``realistic``
    seed 0, 1.6 km, 300 km/h, whole sections): the default 0.5 m elements against 0.25 m
    give sigma, max and min within 1 % (measured: -0.09, -0.27, -0.83 %). 1 m elements,
    within the EN 50318 study's 1 % on sigma, move the minimum by -2.4 % here
    (docs/validation.md, "Mesh convergence on lines"), so 0.5 m stays the default."""
    pan, sim = configs
    line = generate_line(load_line("realistic"), seed=0, length_m=1600.0)
    assert line.overlaps  # the check covers an overlap passage
    res = {el: LineSimulation(line, pan, dict(sim, element_length_m=el), 300.0).run().pantographs[0]["metrics"]
           for el in (0.25, sim["element_length_m"])}
    fine, default = res[0.25], res[sim["element_length_m"]]
    for k in ("std_N", "max_N", "min_N"):
        assert abs(default[k] / fine[k] - 1) < 0.01, k
