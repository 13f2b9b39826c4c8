"""CraneModel at numpy states, checked against independent computations: M symmetric positive definite,
T = 1/2 qdot' M qdot, the Euler-Lagrange equations rebuilt from the energies by finite differences, Mdot
and the payload velocity by finite differences, the hanging equilibrium at rest, and the energy rate
along a run (dE/dt = input power - dissipation)."""

import numpy as np
import pytest

import cranelab

SEED = 20240611
# Central differences with step H (relative to the coordinate's scale) have error ~ H^2 |f'''| plus
# rounding ~ eps |f| / H; with H = 1e-5 both are below 1e-8 of the terms compared.
H = 1e-5
FD_RTOL = 1e-6


def random_state(model, rng):
    """A state inside the model's range: l in (0.2 L, 0.9 L), |theta| < 0.6, small axial stretch."""
    p = model.params
    l = rng.uniform(0.2, 0.9) * p.nominal_length
    q = np.zeros(model.dof)
    q[0] = rng.uniform(-2.0, 2.0)
    q[1] = (p.nominal_length - l) / p.winch_radius
    q[2] = rng.uniform(-0.6, 0.6)
    q[3:] = rng.uniform(-1e-3, 1e-3, model.modes)
    qdot = np.concatenate([rng.uniform(-1.0, 1.0, 3), rng.uniform(-0.05, 0.05, model.modes)])
    u = rng.uniform(-50.0, 50.0, 2) + np.array([0.0, 400.0])
    return q, qdot, u


@pytest.fixture(params=[0, 2], ids=["rigid", "N2"])
def model(request):
    return cranelab.CraneModel({"modes": request.param, "cable_damping_ratio": 0.02} if request.param
                               else {"modes": 0, "sway_damping": 0.3})


def test_sizes(model):
    assert model.dof == 3 + model.modes and model.state_size == 2 * model.dof
    assert model.damping_matrix.shape == (model.dof, model.dof)
    assert model.mass_per_length == pytest.approx(model.params.cable_mass_per_length())


def test_mass_matrix_spd_and_kinetic_energy(model):
    rng = np.random.default_rng(SEED)
    print("seed", SEED)
    for _ in range(20):
        q, qdot, _ = random_state(model, rng)
        m = model.mass_matrix(q)
        assert m.shape == (model.dof, model.dof)
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12 * np.abs(m).max())
        assert np.linalg.eigvalsh(m).min() > 0.0
        assert model.kinetic_energy(q, qdot) == pytest.approx(0.5 * qdot @ m @ qdot, rel=1e-12)
        assert model.total_energy(q, qdot) == pytest.approx(
            model.kinetic_energy(q, qdot) + model.elastic_energy(q) + model.gravity_energy(q), rel=1e-12)


def gradient(f, x, scale):
    g = np.zeros_like(x)
    for i in range(x.size):
        h = H * scale[i]
        e = np.zeros_like(x)
        e[i] = h
        g[i] = (f(x + e) - f(x - e)) / (2 * h)
    return g


def test_euler_lagrange_from_energies(model):
    """M qddot + Mdot qdot - dT/dq + dV/dq + D qdot = B u, with dT/dq, dV/dq from finite differences of
    kinetic_energy and potential_energy and qddot from forward_dynamics."""
    rng = np.random.default_rng(SEED + 1)
    scale = np.array([1.0, 10.0, 1.0] + [1e-3] * model.modes)
    for _ in range(10):
        q, qdot, u = random_state(model, rng)
        qddot = model.forward_dynamics(q, qdot, u)
        dT = gradient(lambda x: model.kinetic_energy(x, qdot), q, scale)
        dV = gradient(model.potential_energy, q, scale)
        lhs = (model.mass_matrix(q) @ qddot + model.mass_matrix_rate(q, qdot) @ qdot - dT + dV
               + model.damping_matrix @ qdot)
        rhs = np.zeros(model.dof)
        rhs[:2] = u
        terms = np.abs(model.mass_matrix(q) @ qddot).max() + np.abs(dV).max() + np.abs(u).max()
        np.testing.assert_allclose(lhs, rhs, rtol=0, atol=FD_RTOL * terms)
        # and (2.6) as the model writes it
        res = (model.mass_matrix(q) @ qddot + model.damping_matrix @ qdot + model.stiffness_matrix(q) @ q
               - rhs - model.nonlinear_forces(q, qdot))
        np.testing.assert_allclose(res, 0.0, atol=1e-9 * terms)


def test_rates_by_finite_differences(model):
    rng = np.random.default_rng(SEED + 2)
    h = 1e-6
    for _ in range(10):
        q, qdot, _ = random_state(model, rng)
        m_dot = (model.mass_matrix(q + h * qdot) - model.mass_matrix(q - h * qdot)) / (2 * h)
        np.testing.assert_allclose(model.mass_matrix_rate(q, qdot), m_dot, rtol=0,
                                   atol=FD_RTOL * np.abs(model.mass_matrix(q)).max())
        v = (model.payload_position(q + h * qdot) - model.payload_position(q - h * qdot)) / (2 * h)
        np.testing.assert_allclose(model.payload_velocity(q, qdot), v, rtol=0, atol=1e-7)
        # input power is f xdot_a + tau phidot
        u = np.array([3.0, -7.0])
        assert model.input_power(qdot, u) == pytest.approx(3.0 * qdot[0] - 7.0 * qdot[1], rel=1e-14)
        assert model.dissipation_power(qdot) == pytest.approx(qdot @ model.damping_matrix @ qdot, rel=1e-12)


def test_hanging_equilibrium_is_at_rest(model):
    p = model.params
    eq = model.hanging_equilibrium(10.0)
    assert isinstance(eq, cranelab.HangingEquilibrium)
    assert model.hoist_length(eq.q) == pytest.approx(p.nominal_length - 10.0 * p.winch_radius)
    zero = np.zeros(model.dof)
    qddot = model.forward_dynamics(eq.q, zero, [0.0, eq.holding_torque])
    np.testing.assert_allclose(qddot, 0.0, atol=1e-9)
    t = model.tension(eq.q, zero, qddot)
    assert t.payload == pytest.approx(eq.payload_tension, rel=1e-9)
    assert eq.payload_tension == pytest.approx(p.payload_mass * p.gravity, rel=1e-9)
    if model.modes == 0:  # the rigid cable's winch end also carries the free span's weight (the
        # Ritz strain at the drum of a flexible cable converges slowly with N: not checked here)
        l = model.hoist_length(eq.q)
        assert t.winch == pytest.approx(eq.payload_tension + model.mass_per_length * l * p.gravity, rel=1e-6)


def test_energy_rate_along_a_run():
    """dE/dt = f xdot_a + tau phidot - qdot' D qdot along a damped, driven run (4th-order central
    differences of E at the rows, h = 1 ms; the axial mode of N = 1 is ~11 rad/s, so the truncation
    error (h w)^4 / 30 is ~1e-9 relative)."""
    sc = cranelab.scenario(
        plant={"modes": 1, "cable_damping_ratio": 0.1, "sway_damping": 50.0},
        initial={"type": "hanging_equilibrium", "phi": 10.0, "q_offset": [0.0, 0.0, 0.1, 0.0]},
        input={"f": {"type": "sine", "amplitude": 200.0, "frequency": 0.7},
               "tau": [{"type": "holding"}, {"type": "sine", "amplitude": 30.0, "frequency": 1.3}]},
        simulation={"duration": 2.0, "rtol": 1e-11, "atol": 1e-13},
        output={"interval": 1e-3},
    )
    r = cranelab.simulate(sc)
    assert r.finished
    model = cranelab.CraneModel(sc)
    e = np.array([model.total_energy(q, qd) for q, qd in zip(r.q, r.qdot)])
    np.testing.assert_allclose(e, r.energy, rtol=1e-12, atol=1e-9)  # the energy column is the model's
    power = np.array([model.input_power(qd, u) - model.dissipation_power(qd) for qd, u in zip(r.qdot, r.inputs)])
    h = 1e-3
    de = (-e[4:] + 8 * e[3:-1] - 8 * e[1:-3] + e[:-4]) / (12 * h)
    scale = np.abs(power).max()
    assert scale > 100.0  # the inputs do work
    assert np.abs(de - power[2:-2]).max() < 1e-6 * scale


def test_bad_arguments_raise():
    m = cranelab.CraneModel({"modes": 2})
    with pytest.raises(ValueError, match=r"q: array of shape \(3,\); required: shape \(5,\) \(dof = 3 \+ modes = 5\)"):
        m.mass_matrix([0.0, 10.0, 0.0])
    with pytest.raises(ValueError, match=r"qdot: array of shape \(2, 5\)"):
        m.forward_dynamics(np.zeros(5), np.zeros((2, 5)))
    with pytest.raises(ValueError, match=r"u: array of shape \(3,\)"):
        m.forward_dynamics(np.zeros(5), np.zeros(5), [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="qddot"):
        m.tension(np.zeros(5), np.zeros(5), np.zeros(4))
    with pytest.raises(TypeError):
        m.mass_matrix(["a", "b", "c", "d", "e"])
    with pytest.raises(ValueError, match="payload_mass"):
        cranelab.CraneModel({"payload_mass": -1.0})
    bad = cranelab.CraneParams()
    bad.winch_radius = 0.0
    with pytest.raises(ValueError, match="winch_radius"):
        cranelab.CraneModel(bad)
    with pytest.raises(cranelab.ScenarioError, match="unknown key 'plant.mass'"):
        cranelab.CraneModel({"mass": 1.0})
    with pytest.raises(TypeError):
        cranelab.CraneModel(42)


def test_model_from_params_dict_and_model_agree():
    p = cranelab.CraneParams({"modes": 2, "payload_mass": 300.0})
    q = np.array([0.1, 12.0, 0.2, 1e-4, -2e-5])
    a = cranelab.CraneModel(p).mass_matrix(q)
    b = cranelab.CraneModel(p.to_dict()).mass_matrix(q)
    c = cranelab.CraneModel(cranelab.CraneModel(p)).mass_matrix(q)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)


def test_rigid_reduction_matches_model():
    """The rigid model's M (rigid_reduction, separate code) equals CraneModel's at N = 0."""
    p = cranelab.CraneParams({"modes": 0})
    m = cranelab.CraneModel(p)
    for phi, theta in [(5.0, 0.0), (20.0, 0.4), (40.0, -1.0)]:
        red = cranelab.rigid_reduction(p, phi, theta, [0.1, 0.2, 0.3])
        np.testing.assert_allclose(red["mass"], m.mass_matrix([0.0, phi, theta]), rtol=1e-12, atol=1e-9)


def test_mass_matrix_second_rate_is_the_derivative_of_the_rate():
    m = cranelab.CraneModel({"modes": 2, "cable_damping_ratio": 0.02})
    q = np.array(m.hanging_equilibrium(12.0).q)
    q[0], q[2] = 0.2, 0.3
    v = np.array([0.4, -0.3, 0.7, 1e-3, -2e-3])
    w = np.array([-0.2, 0.5, 0.1, -1e-3, 1e-3])
    m2 = m.mass_matrix_second_rate(q, v, w)
    np.testing.assert_allclose(m2, m.mass_matrix_second_rate(q, w, v), rtol=1e-12, atol=1e-12)
    h = 1e-5
    fd = (m.mass_matrix_rate(q + h * w, v) - m.mass_matrix_rate(q - h * w, v)) / (2 * h)
    np.testing.assert_allclose(m2, fd, rtol=1e-6, atol=1e-7 * np.abs(fd).max())
