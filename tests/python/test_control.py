"""Trajectories and controllers from Python: the quintic segments' boundary values and derivatives, and
the scenario's law evaluated at a run's own rows reproduces the run's inputs and controller states."""

import numpy as np
import pytest

import cranelab
from conftest import ASMC

TABLE = [[0, 3, 0, 5, 0, 5], [3, 7, 0, 5, 4, 1], [7, 10, 4, 1, 4, 1]]  # README example


def test_quintic_segments():
    traj = cranelab.QuinticTrajectory(TABLE)
    np.testing.assert_array_equal(traj.table, TABLE)
    assert traj.start_time == 0.0 and traj.end_time == 10.0
    assert traj.breakpoints() == [0.0, 3.0, 7.0, 10.0]
    for t, pos in [(-1.0, [0, 5]), (3.0, [0, 5]), (5.0, [2, 3]), (7.0, [4, 1]), (12.0, [4, 1])]:
        p = traj.evaluate(t)
        np.testing.assert_allclose(p.pos, pos, atol=1e-12)  # s = 1/2 is the midpoint
        if t in (3.0, 7.0):
            np.testing.assert_allclose(p.vel, 0.0, atol=1e-12)
            np.testing.assert_allclose(p.acc, 0.0, atol=1e-12)
    # peak speed of 10 s^3 - 15 s^4 + 6 s^5 is 15/8 (rho_f - rho_i) / T at s = 1/2
    np.testing.assert_allclose(traj.evaluate(5.0).vel, 15 / 8 * np.array([4, -4]) / 4.0, rtol=1e-12)


def test_derivatives_by_finite_differences():
    traj = cranelab.QuinticTrajectory(TABLE)
    t = np.linspace(3.2, 6.8, 37)
    h = 1e-5
    s, sp, sm = traj.sample(t), traj.sample(t + h), traj.sample(t - h)
    assert s["pos"].shape == (37, 2)
    np.testing.assert_allclose(s["vel"], (sp["pos"] - sm["pos"]) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(s["acc"], (sp["vel"] - sm["vel"]) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(s["jerk"], (sp["acc"] - sm["acc"]) / (2 * h), atol=1e-6)
    for k in (0, 18, 36):
        np.testing.assert_array_equal(s["pos"][k], traj.evaluate(t[k]).pos)


def test_bad_tables():
    with pytest.raises(cranelab.TrajectoryError, match="row"):
        cranelab.QuinticTrajectory([[0, 3, 0, 5, 0, 5], [4, 7, 0, 5, 4, 1]])  # gap in time
    with pytest.raises(ValueError, match="row"):
        cranelab.QuinticTrajectory([[0, 3, 0, 5, 0, 5], [3, 7, 1, 5, 4, 1]])  # jump in position
    with pytest.raises(ValueError, match=r"table: array of shape \(1, 5\); required: shape \(n, 6\)"):
        cranelab.QuinticTrajectory([[0, 3, 0, 5, 0]])
    with pytest.raises(ValueError, match="no rows"):
        cranelab.QuinticTrajectory(np.zeros((0, 6)))


@pytest.fixture(scope="module")
def asmc_run():
    sc = cranelab.scenario(cranelab.load_scenario(ASMC), simulation={"duration": 10.0})
    return sc, cranelab.simulate(sc)


def test_trajectory_of_a_scenario_is_the_runs_reference(asmc_run):
    sc, r = asmc_run
    s = cranelab.QuinticTrajectory(sc.trajectory).sample(r.t)
    np.testing.assert_array_equal(s["pos"], r.rho_d)
    np.testing.assert_array_equal(s["vel"], np.column_stack([r["rhodot_d_x"], r["rhodot_d_y"]]))


def test_controller_reproduces_the_run(asmc_run):
    sc, r = asmc_run
    c = cranelab.make_controller(sc)
    assert c.name == "asmc_qa" and c.equation == "(4.21)" and c.has_passivity_theorem
    assert c.state_size == 12 and [n for n, _ in c.state_names] == r.controller_state_names
    q0, qdot0 = r.q[0], r.qdot[0]
    z0 = c.initialize(0.0, q0, qdot0)
    np.testing.assert_array_equal(z0, r.controller_states[0])
    # Continuous mode: the law at every row's (t, q, qdot, z) is the row's input (rows away from the
    # trajectory's knots, where a row shows the left limit).
    for k in (0, 250, 555, 800, 999):
        out = c.evaluate(r.t[k], r.q[k], r.qdot[k], r.controller_states[k])
        np.testing.assert_allclose(out["u"], r.inputs[k], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(out["passive_output"], [r["passive_output_1"][k], r["passive_output_2"][k]],
                                   rtol=1e-12, atol=1e-12)
        assert out["storage"] == pytest.approx(r["storage"][k], rel=1e-12, abs=1e-12)
        assert out["zdot"].shape == (12,) and out["diagnostics"].shape == (len(c.diagnostic_names),)
    # z' is what the simulator integrated: compare with differences of the z columns
    k, h = 800, 0.01
    zd = c.evaluate(r.t[k], r.q[k], r.qdot[k], r.controller_states[k])["zdot"]
    fd = (r.controller_states[k + 1] - r.controller_states[k - 1]) / (2 * h)
    np.testing.assert_allclose(zd, fd, rtol=1e-2, atol=1e-3 * np.abs(fd).max())
    assert c.breakpoints() == [7.0 * k for k in range(10)]  # Table 4.1: 9 rows of 7 s


def test_controller_errors_and_open_loop():
    assert cranelab.make_controller(cranelab.load_scenario(ASMC.parent.parent / "hoisting.toml")) is None
    c = cranelab.make_controller(cranelab.load_scenario(ASMC))
    with pytest.raises(ValueError, match=r"z: array of shape \(3,\); required: shape \(12,\)"):
        c.evaluate(0.0, [0.0, 5.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="qdot"):
        c.initialize(0.0, [0.0, 5.0, 0.0], [0.0, 0.0])
    mu_tip = cranelab.make_controller(cranelab.load_scenario(ASMC.parent / "mu_tip_3_4.toml"))
    assert mu_tip.name == "mu_tip" and mu_tip.state_size == 2
    with pytest.raises(ValueError):
        mu_tip.check_plant(3)  # designed on N = 2: needs the axial coordinates
    with pytest.raises(ValueError):
        mu_tip.initialize(0.0, [0.0, 5.0, 0.0], [0.0, 0.0, 0.0])
