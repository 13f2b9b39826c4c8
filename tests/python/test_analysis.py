"""The analyses from Python give the numbers of `cranelab analyze ... --json` (printed with 17 significant
digits, so compared exactly), and agree with independent checks (finite differences, the rigid
reduction, the pendulum)."""

import json

import numpy as np
import pytest

import cranelab
from conftest import ASMC, SOURCE_DIR, run_cli

HOISTING = SOURCE_DIR / "scenarios" / "hoisting.toml"


def cli_json(cli, tmp_path, *args):
    proc = run_cli(cli, "analyze", *args, "--json", "--no-plots", "-o", tmp_path / args[0])
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_mass_bounds_equal_cli(cli, tmp_path):
    sc = cranelab.load_scenario(ASMC)
    b = cranelab.mass_bounds(sc)
    j = cli_json(cli, tmp_path, "mass-bounds", ASMC)
    for key in ("delta_theta", "delta_phi", "delta_theta_rho", "delta_phi_rho", "evaluations"):
        assert b[key] == j[key], key
    assert b["min_eig_mbar"]["value"] == j["min_eig_Mbar"]
    for ours, theirs in [("dmbar_dtheta", "dMbar_dtheta"), ("dmbar_dphi", "dMbar_dphi"),
                         ("dmrho_dtheta", "dMrho_dtheta"), ("dmrho_dphi", "dMrho_dphi")]:
        for side in ("max", "min"):
            e = b[f"{side}_eig_{ours}"]
            assert (e["value"], e["theta"], e["phi"]) == (
                j[theirs][side]["value"], j[theirs][side]["theta_rad"], j[theirs][side]["phi_rad"])
    # docs/analysis.md, Section 4.5 table (L = 5.5 m): delta_theta 502.54, delta_phi_rho = r rho_c A
    assert b["delta_theta"] == pytest.approx(502.54, rel=1e-4)
    assert b["delta_phi_rho"] == pytest.approx(0.1 * 1000.0 * np.pi * 0.002 ** 2, rel=1e-9)


def test_mass_bounds_options_and_grids():
    p = cranelab.CraneParams({"modes": 0})
    coarse = cranelab.mass_bounds(p, theta_points=21, phi_points=11, refine=False)
    refined = cranelab.mass_bounds(p, theta_points=21, phi_points=11)
    assert coarse["evaluations"] < refined["evaluations"]
    assert refined["delta_theta"] >= coarse["delta_theta"]  # refinement only moves outwards
    th = cranelab.mass_bounds_theta_grid(21)
    assert th.shape == (21,) and th[0] == pytest.approx(-np.pi / 2 + np.pi / 22)
    ph = cranelab.mass_bounds_phi_grid(p, 11)
    assert ph[-1] == pytest.approx(50.0 * 11 / 12)
    worst = min(cranelab.mass_bounds_at(p, f, t)["min_eig_mbar"] for t in th for f in ph)
    assert coarse["min_eig_mbar"]["value"] == worst
    with pytest.raises(ValueError, match="theta_points"):
        cranelab.mass_bounds(p, theta_points=2)


def test_mass_matrix_derivatives_by_finite_differences():
    p = cranelab.CraneParams({"modes": 0})
    h = 1e-6
    for phi, theta in [(3.0, 0.2), (25.0, -0.7), (45.0, 1.2)]:
        d = cranelab.mass_matrix_derivatives(p, phi, theta)
        red = cranelab.rigid_reduction(p, phi, theta, [0.0, 0.0, 0.0])
        np.testing.assert_allclose(d["m_bar"], red["m_bar"], rtol=1e-12, atol=1e-12)  # separate code
        fd_theta = (cranelab.mass_matrix_derivatives(p, phi, theta + h)["m_bar"]
                    - cranelab.mass_matrix_derivatives(p, phi, theta - h)["m_bar"]) / (2 * h)
        # dM_bar/dphi is ~1e-4 against entries ~500: a larger step keeps rounding (eps 500 / h) small
        hp = 1e-3
        fd_phi = (cranelab.mass_matrix_derivatives(p, phi + hp, theta)["m_bar"]
                  - cranelab.mass_matrix_derivatives(p, phi - hp, theta)["m_bar"]) / (2 * hp)
        np.testing.assert_allclose(d["d_theta"], fd_theta, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(d["d_phi"], fd_phi, rtol=1e-5, atol=1e-10)
        np.testing.assert_allclose(cranelab.to_rho_coordinates(d["m_bar"], p.winch_radius),
                                   np.diag([1, -1 / p.winch_radius]) @ d["m_bar"] @ np.diag([1, -1 / p.winch_radius]),
                                   rtol=1e-14)


def test_modes_equal_cli(cli, tmp_path):
    j = cli_json(cli, tmp_path, "modes", HOISTING)
    model = cranelab.CraneModel(cranelab.load_scenario(HOISTING))
    eq = model.hanging_equilibrium(j["phi_rad"])
    assert eq.holding_torque == j["holding_torque"]
    zero = np.zeros(model.dof)
    for bc in ("free", "held", "clamped"):
        lin = cranelab.linearize(model, eq.q, zero, [0.0, eq.holding_torque], trolley=bc, winch=bc)
        assert lin.trolley == bc and lin.states == j[bc]["states"]
        modes = cranelab.modal_analysis(lin)
        np.testing.assert_allclose(modes["frequencies_rad_s"], j[bc]["frequencies_rad_s"], rtol=1e-12)
        np.testing.assert_allclose(modes["damping_ratios"], j[bc]["damping_ratios"], rtol=1e-9, atol=1e-15)
        assert modes["zero_eigenvalues"] == j[bc]["zero_eigenvalues"]
    np.testing.assert_allclose(
        cranelab.axial_continuum_frequencies(model, j["free_length_m"], 2), j["continuum_axial_frequencies_rad_s"],
        rtol=1e-14)


def test_rigid_pendulum_sway_frequency():
    """Trolley and winch clamped, massless rigid cable: the sway is a pendulum, w = sqrt(g / l)."""
    model = cranelab.CraneModel({"modes": 0, "cable_density": 0.0})
    eq = model.hanging_equilibrium(10.0)
    lin = cranelab.linearize(model, eq.q, np.zeros(3), [0.0, eq.holding_torque], "clamped", "clamped")
    assert lin.states == ["theta", "thetadot"]
    w = cranelab.modal_analysis(lin)["frequencies_rad_s"]
    assert w == pytest.approx([np.sqrt(9.81 / 4.0)], rel=1e-9)
    second = cranelab.linearize_second_order(model, eq.q, np.zeros(3), [0.0, eq.holding_torque])
    np.testing.assert_allclose(second["qddot"], 0.0, atol=1e-9)
    np.testing.assert_allclose(second["stiffness"], cranelab.potential_hessian(model, eq.q), atol=1e-9)


def test_mu_equals_cli(cli, tmp_path):
    j = cli_json(cli, tmp_path, "mu", HOISTING, "--mu-points", "5", "--length-points", "2")
    a = cranelab.analyze_mu(cranelab.load_scenario(HOISTING), mu_points=5, length_points=2)
    assert a["mu_max"] == j["mu_max"] and a["mu_recommended"] == j["mu_recommended"]
    np.testing.assert_array_equal(a["phis"], j["hanging_phis_rad"])
    np.testing.assert_array_equal(a["scan"]["mu"], np.linspace(0.0, 1.0, 5))
    assert a["scan"]["positive_real"][0] and a["scan"]["positive_real"].dtype == bool
    # the map at mu = 0 is collocated: positive real at every hanging point
    model = cranelab.CraneModel(cranelab.load_scenario(HOISTING))
    for phi in a["phis"]:
        sys = cranelab.mu_tip_linear_map(model, phi, 0.0, compensate_gravity=True)
        pr = cranelab.check_positive_real(sys)
        assert pr["positive_real"] and not pr["unstable"]
        g = sys.frequency_response(1j)
        assert g.shape == (2, 2) and np.iscomplexobj(g)


def test_analysis_errors():
    model = cranelab.CraneModel({"modes": 2})
    q = model.hanging_equilibrium(5.0).q
    with pytest.raises(ValueError, match="boundary condition 'fixed': allowed are free, held, clamped"):
        cranelab.linearize(model, q, np.zeros(5), trolley="fixed")
    with pytest.raises(ValueError, match=r"q: array of shape \(3,\)"):
        cranelab.linearize(model, q[:3], np.zeros(5))
    with pytest.raises(ValueError, match="margin"):
        cranelab.analyze_mu(model, margin=1.5)
    with pytest.raises(ValueError, match="form = 'bogus'"):
        cranelab.mu_tip_linear_map(model, 5.0, 0.5, form="bogus")
    with pytest.raises(ValueError, match="cable_density"):
        cranelab.axial_continuum_frequencies({"modes": 0, "cable_density": 0.0}, 4.0, 2)
    with pytest.raises(ValueError, match="square"):
        cranelab.check_positive_real(cranelab.StateSpace(np.eye(2), np.ones((2, 1)), np.ones((2, 2))))
    with pytest.raises(ValueError, match=r"b: array of shape \(3, 1\)"):
        cranelab.StateSpace(np.eye(2), np.ones((3, 1)), np.ones((1, 2)))
