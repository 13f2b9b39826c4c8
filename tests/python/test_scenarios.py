"""Scenarios from files, text and dicts: the same reader (scenario_from_table) as the CLI, so the same
numbers and the same messages; every error a Python exception."""

import re
import tomllib

import numpy as np
import pytest

import cranelab
from conftest import ASMC, SOURCE_DIR

HOISTING = SOURCE_DIR / "scenarios" / "hoisting.toml"


def strip_source(message: str) -> str:
    """The message without its 'SOURCE[:LINE]: ' prefix."""
    return re.sub(r"^[^:]*(:\d+)?: ", "", message, count=1)


# ---- reading ------------------------------------------------------------------------------------

def test_load_scenario_attributes():
    sc = cranelab.load_scenario(ASMC)
    assert sc.name == "asmc_qa_4_5"
    assert sc.source == str(ASMC)
    assert sc.description.startswith("Thesis Section 4.5")
    assert sc.closed_loop and sc.law == "asmc_qa"
    assert sc.duration == 63.0 and sc.integrator == "cvode"
    assert sc.simulation["rtol"] == 1e-7 and sc.simulation["atol"] == 1e-9
    assert sc.simulation["output_interval"] == 0.01
    assert sc.plant.nominal_length == 5.5 and sc.plant.modes == 0
    assert sc.plant.payload_mass == 500.0  # a default
    assert sc.initial["type"] == "trajectory_start"
    assert sc.trajectory.shape == (9, 6)
    np.testing.assert_array_equal(sc.trajectory[1], [7, 14, 0, 5, 4, 1])
    assert sc.stretch == "none"
    c = sc.controller
    assert c["law"] == "asmc_qa" and c["mode"] == "continuous"
    np.testing.assert_array_equal(c["lambda"], [16.0, 4.0])
    np.testing.assert_array_equal(c["kd"], np.diag([1e5, 1e5]))
    np.testing.assert_array_equal(c["gamma"], np.eye(12))
    assert c["delta_theta"] is None  # computed from the design model
    assert c["design"] == sc.plant
    assert "asmc_qa_4_5" in repr(sc)


def test_open_loop_attributes():
    sc = cranelab.load_scenario(HOISTING)
    assert not sc.closed_loop and sc.law is None and sc.controller is None
    assert sc.trajectory.shape == (0, 6)
    assert sc.plant.modes == 2 and sc.plant.cable_damping_ratio == 0.02
    types = [t["type"] for t in sc.input["tau"]]
    assert "holding" in types
    q0, qdot0 = sc.initial_state()
    assert q0.shape == qdot0.shape == (5,)
    assert cranelab.CraneModel(sc).hoist_length(q0) == pytest.approx(4.5)


def test_to_dict_is_the_document():
    for path in (ASMC, HOISTING):
        with open(path, "rb") as f:
            assert cranelab.load_scenario(path).to_dict() == tomllib.load(f)


def test_parse_scenario_name():
    text = HOISTING.read_text()
    sc = cranelab.parse_scenario(text)
    assert sc.source == "<string>" and sc.name == "scenario"
    sc = cranelab.parse_scenario(text, name="runs/lift.toml")
    assert sc.source == "runs/lift.toml" and sc.name == "lift"


# ---- dicts give the same scenario as TOML --------------------------------------------------------

def same_run(a, b):
    ra, rb = cranelab.simulate(a), cranelab.simulate(b)
    assert ra.names == rb.names and ra.status == rb.status
    np.testing.assert_array_equal(ra.data, rb.data)  # bit for bit
    assert ra.metrics == rb.metrics or np.array_equal(
        np.array(list(ra.metrics.values())), np.array(list(rb.metrics.values())), equal_nan=True)
    return ra


def test_dict_scenario_equals_toml_scenario():
    with open(HOISTING, "rb") as f:
        document = tomllib.load(f)
    from_dict = cranelab.scenario(document, name="hoisting")
    assert from_dict.name == "hoisting" and from_dict.plant == cranelab.load_scenario(HOISTING).plant
    same_run(cranelab.load_scenario(HOISTING), from_dict)


def test_closed_loop_dict_with_numpy_arrays_equals_toml(short_asmc_file):
    with open(short_asmc_file, "rb") as f:
        document = tomllib.load(f)
    # numpy arrays (float rows, int gains) and numpy scalars where the TOML has lists and numbers
    document["trajectory"]["table"] = np.array(document["trajectory"]["table"], dtype=float)
    document["controller"]["kd"] = np.array([100000, 100000], dtype=np.int64)
    document["controller"]["alpha"] = np.float64(4.0)
    document["plant"]["modes"] = np.int64(0)
    r = same_run(cranelab.load_scenario(short_asmc_file), cranelab.scenario(document))
    assert r.finished


KEYWORD_TOML = """
[plant]
modes = 2
payload_mass = 250
cable_damping_ratio = 0.05

[initial]
type = "hanging_equilibrium"
phi = 10.0
q_offset = [0.0, 0.0, 0.05, 0.0, 0.0]

[input]
f = { type = "sine", amplitude = 20.0, frequency = 0.5 }
tau = [{ type = "holding" }, { type = "step", before = 0.0, after = 5.0, time = 0.3 }]

[simulation]
duration = 1.5
integrator = "rk4"
fixed_step = 5e-4
"""


def test_keyword_sections_equal_toml_text():
    kw = cranelab.scenario(
        plant={"modes": 2, "payload_mass": 250, "cable_damping_ratio": 0.05},
        initial={"type": "hanging_equilibrium", "phi": 10.0, "q_offset": (0.0, 0.0, 0.05, 0.0, 0.0)},
        input={"f": {"type": "sine", "amplitude": 20.0, "frequency": 0.5},
               "tau": [{"type": "holding"}, {"type": "step", "before": 0.0, "after": 5.0, "time": 0.3}]},
        simulation={"duration": 1.5, "integrator": "rk4", "fixed_step": 5e-4},
    )
    assert kw.source == "<dict>" and kw.integrator == "rk4"
    same_run(cranelab.parse_scenario(KEYWORD_TOML), kw)


def test_derived_scenario_merges_sections():
    base = cranelab.load_scenario(ASMC)
    short = cranelab.scenario(base, simulation={"duration": 2.0})
    assert short.duration == 2.0 and short.name == base.name
    assert short.integrator == "cvode" and short.simulation["rtol"] == 1e-7  # kept
    assert short.to_dict()["trajectory"] == base.to_dict()["trajectory"]
    open_loop = cranelab.scenario(short, controller=None, trajectory=None, initial={"type": None})
    assert not open_loop.closed_loop and open_loop.initial["type"] == "hanging_equilibrium"
    same_run(cranelab.scenario(short.to_dict()), short)


# ---- errors: a ValueError with the CLI's message --------------------------------------------------

BAD = [
    # (TOML text, dict, what the message must say)
    ("[plant]\npayload_mas = 5.0\n[simulation]\nduration = 1.0\n",
     {"plant": {"payload_mas": 5.0}, "simulation": {"duration": 1.0}},
     "unknown key 'plant.payload_mas'; allowed keys: trolley_mass, payload_mass"),
    ("[plant]\npayload_mass = -5\n[simulation]\nduration = 1.0\n",
     {"plant": {"payload_mass": -5}, "simulation": {"duration": 1.0}},
     "plant.payload_mass = -5 [kg] is out of range; allowed: (0, inf)"),
    ("[plant]\nmodes = 2.0\n[simulation]\nduration = 1.0\n",
     {"plant": {"modes": 2.0}, "simulation": {"duration": 1.0}},
     "plant.modes = 2.0: expected an integer"),
    ("[simulation]\nintegrator = \"euler\"\nduration = 1.0\n",
     {"simulation": {"integrator": "euler", "duration": 1.0}},
     "euler"),
    ("[plant]\nmodes = 12\n[simulation]\nduration = 1.0\n",
     {"plant": {"modes": 12}, "simulation": {"duration": 1.0}},
     'plant.modes = 12 is out of range for plant.basis = "sine"; allowed: integer 0..8'),
    ("[plant]\nbasis = \"legendre\"\n[simulation]\nduration = 1.0\n",
     {"plant": {"basis": "legendre"}, "simulation": {"duration": 1.0}},
     'plant.basis = "legendre" is not one of: sine, orthonormal'),
    ("[initial]\ntype = \"state\"\nq = [0, 1]\n[simulation]\nduration = 1.0\n",
     {"initial": {"type": "state", "q": [0, 1]}, "simulation": {"duration": 1.0}},
     "initial.q = [0, 1]: found 2 entries; required: 5"),
]


def test_a_scenario_without_duration_is_read_but_not_simulated():
    sc = cranelab.parse_scenario("[plant]\nmodes = 0\n", name="bare.toml")
    assert sc.duration is None
    assert sc.simulation["duration"] is None
    assert "duration=None" in repr(sc)
    with pytest.raises(cranelab.ScenarioError) as e:
        cranelab.simulate(sc)
    assert "bare.toml: simulation.duration is required to simulate" in str(e.value)
    assert cranelab.parse_scenario("[simulation]\nduration = 2\n").duration == 2.0


@pytest.mark.parametrize("text,document,expected", BAD, ids=[b[2][:30] for b in BAD])
def test_bad_input_same_message_from_text_and_dict(text, document, expected):
    with pytest.raises(cranelab.ScenarioError) as from_text:
        cranelab.parse_scenario(text, name="bad.toml")
    with pytest.raises(ValueError) as from_dict:  # ScenarioError is a ValueError
        cranelab.scenario(document, name="bad")
    assert expected in str(from_text.value), str(from_text.value)
    assert str(from_text.value).startswith("bad.toml:")
    assert str(from_dict.value).startswith("bad: ")  # no line: the values came from a dict
    assert strip_source(str(from_text.value)) == strip_source(str(from_dict.value))


def test_unknown_law_names_the_allowed_ones(short_asmc_file):
    with open(short_asmc_file, "rb") as f:
        document = tomllib.load(f)
    document["controller"]["law"] = "lqr"
    with pytest.raises(cranelab.ScenarioError, match=r'controller.law = "lqr": unknown controller; allowed: mu_tip, '
                                                     r"pd1, pd2, pd3, asmc_qa"):
        cranelab.scenario(document)


def test_key_of_another_law_is_rejected(short_asmc_file):
    text = short_asmc_file.read_text().replace('alpha = 4.0', 'alpha = 4.0\nmu = 0.5')
    with pytest.raises(ValueError, match=r"unknown key 'controller.mu' for controller.law = \"asmc_qa\""):
        cranelab.parse_scenario(text)


def test_bad_trajectory_is_a_value_error():
    with pytest.raises(ValueError, match="trajectory.table"):
        cranelab.scenario(cranelab.load_scenario(ASMC), trajectory={"table": [[0, 7, 0, 5, 0, 5], [8, 14, 0, 5, 4, 1]]})


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(cranelab.ScenarioError, match="cannot open the scenario file"):
        cranelab.load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "syntax.toml"
    bad.write_text("[plant\nmodes = 0\n")
    with pytest.raises(cranelab.ScenarioError, match=r"syntax.toml:1: TOML syntax error"):
        cranelab.load_scenario(bad)


def test_unconvertible_python_values():
    with pytest.raises(TypeError, match=r"plant.payload_mass = None"):
        cranelab.scenario(plant={"payload_mass": None}, simulation={"duration": 1.0})
    with pytest.raises(TypeError, match="key 3 is not a string"):
        cranelab.scenario({"plant": {3: 1.0}, "simulation": {"duration": 1.0}})
    with pytest.raises(TypeError, match=r"initial.q_offset\[1\]"):
        cranelab.scenario(initial={"q_offset": [0.0, {1, 2}, 0.0]}, simulation={"duration": 1.0})
    with pytest.raises(ValueError, match="64-bit"):
        cranelab.scenario(simulation={"duration": 1.0, "max_steps": 2 ** 70})
    with pytest.raises(TypeError):
        cranelab.scenario([("simulation", {"duration": 1.0})])


# ---- CraneParams ------------------------------------------------------------------------------------

def test_orthonormal_basis_from_dict_and_as_attribute():
    p = cranelab.CraneParams({"modes": 12, "basis": "orthonormal"})
    assert p.basis == "orthonormal" and p.modes == 12
    assert cranelab.CraneParams(p.to_dict()) == p
    m = cranelab.CraneModel(p)
    assert m.dof == 15
    # The orthonormal basis' mass matrix of the cable is rho A l I + m2 Psi_l' Psi_l: check its
    # cable block against that (Lambda_22 = I) at the hanging equilibrium.
    eq = m.hanging_equilibrium(10.0)
    mm = m.mass_matrix(eq.q)
    l = p.nominal_length - p.winch_radius * 10.0
    mee = mm[3:, 3:] - m.mass_per_length * l * np.eye(12)
    assert np.linalg.matrix_rank(mee, tol=1e-9 * p.payload_mass) == 1  # the payload's rank-one part
    q = cranelab.CraneParams()
    assert q.basis == "sine"  # the thesis' basis is the default
    with pytest.raises(ValueError, match='plant.basis = "legendre" is not one of: sine, orthonormal'):
        q.basis = "legendre"


def test_crane_params_from_dict_and_back():
    p = cranelab.CraneParams({"modes": 2, "payload_mass": 250, "cable_damping": [[1.0, 0.0], [0.0, 2.0]]})
    assert p.payload_mass == 250.0 and p.modes == 2
    np.testing.assert_array_equal(p.cable_damping, [[1.0, 0.0], [0.0, 2.0]])
    assert cranelab.CraneParams(p.to_dict()) == p
    assert cranelab.CraneParams() == cranelab.CraneParams({})
    assert cranelab.CraneParams().nominal_length == 5.0  # Section 3.4 defaults
    with pytest.raises(ValueError, match=r"plant.cable_damping must be an array of 2 arrays of 2 numbers"):
        cranelab.CraneParams({"modes": 2, "cable_damping": [[1.0]]})
    with pytest.raises(ValueError, match=r"plant.gravity = -1"):
        cranelab.CraneParams({"gravity": -1.0})
    q = cranelab.CraneParams()
    q.payload_mass = -1.0  # attributes are plain; validate() checks
    with pytest.raises(ValueError, match="payload_mass"):
        q.validate()
