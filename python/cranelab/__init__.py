"""cranelab: a tower crane with a flexible hoist cable, from Python (docs/python.md).

The C++ library (the extension cranelab._cranelab) with numpy in and out: scenarios from TOML files,
TOML text or dicts; the model at numpy states; simulation with the GIL released; trajectories,
controllers and the thesis' analyses. The docstrings are the C++ header comments, plus notes where
the binding differs (numpy shapes, defaults).
"""

from __future__ import annotations

import copy
import json
from collections.abc import Mapping

from . import _cranelab
from ._cranelab import (
    CableTension,
    Controller,
    CraneModel,
    CraneParams,
    HangingEquilibrium,
    LinearModel,
    QuinticTrajectory,
    Result,
    Scenario,
    ScenarioError,
    StateSpace,
    TrajectoryError,
    TrajectoryPoint,
    __version__,
    analyze_mu,
    axial_continuum_frequencies,
    check_positive_real,
    linearize,
    linearize_second_order,
    load_scenario,
    make_controller,
    mass_bounds,
    mass_bounds_at,
    mass_bounds_phi_grid,
    mass_bounds_theta_grid,
    mass_matrix_derivatives,
    modal_analysis,
    mu_tip_linear_map,
    parse_scenario,
    potential_hessian,
    rigid_reduction,
    simulate,
    to_rho_coordinates,
    SweepError,
    SweepPlan,
    SweepWriter,
    load_sweep,
    parse_sweep,
)
from .sweeps import SweepResult, sweep

__all__ = [
    "CableTension", "Controller", "CraneModel", "CraneParams", "HangingEquilibrium", "LinearModel",
    "QuinticTrajectory", "Result", "Scenario", "ScenarioError", "StateSpace", "TrajectoryError",
    "TrajectoryPoint", "__version__", "analyze_mu", "axial_continuum_frequencies", "check_positive_real",
    "linearize", "linearize_second_order", "load_scenario", "make_controller", "mass_bounds",
    "mass_bounds_at", "mass_bounds_phi_grid", "mass_bounds_theta_grid", "mass_matrix_derivatives",
    "modal_analysis", "mu_tip_linear_map", "parse_scenario", "potential_hessian", "rigid_reduction",
    "scenario", "simulate", "to_rho_coordinates", "SweepError", "SweepPlan", "SweepResult", "SweepWriter", "load_sweep",
    "parse_sweep", "sweep",
]


def scenario(document: Scenario | Mapping | None = None, /, *, name: str | None = None,
             **sections) -> Scenario:
    """A scenario from a dict of sections and/or keyword sections.

    document is a dict shaped like a scenario file ({"plant": {...}, "simulation": {...}, ...}), a
    Scenario (its to_dict(), to derive a modified copy) or None. Each keyword argument is a section
    (plant=..., initial=..., input=..., simulation=..., output=..., trajectory=..., controller=...,
    sensing=..., actuator=..., description="...") merged into the document one level deep: its keys
    replace the document's keys of that section; a value None removes the key or section. name
    stands for the file in error messages and gives Scenario.name (default: the Scenario's name, else
    "<dict>").

    Python ints become TOML integers, floats floats, bools booleans, strs strings, lists, tuples and
    numpy arrays arrays (nested for tables of rows), dicts tables. The document is read by the C++
    scenario_from_table, with the same validation and messages as the CLI (ScenarioError, a
    ValueError; no line numbers for values that did not come from a file).

        s = cranelab.scenario(plant={"modes": 0}, simulation={"duration": 2.0})
        t = cranelab.scenario(s, simulation={"integrator": "rk4"})
    """
    if isinstance(document, Scenario):
        base = document.to_dict()
        if name is None:
            name = document.name
    elif document is None:
        base = {}
    elif isinstance(document, Mapping):
        base = copy.deepcopy(dict(document))
    else:
        raise TypeError(f"scenario(): expected a dict or a Scenario, got {type(document).__name__}")
    for key, value in sections.items():
        if value is None:
            base.pop(key, None)
        elif isinstance(value, Mapping) and isinstance(base.get(key), Mapping):
            merged = dict(base[key])
            for k, v in value.items():
                if v is None:
                    merged.pop(k, None)
                else:
                    merged[k] = v
            base[key] = merged
        else:
            base[key] = value
    return _cranelab._scenario_from_dict(base, "<dict>" if name is None else name)

# Classes print as cranelab.X, where users find them.
for _name in __all__:
    _obj = globals()[_name]
    if isinstance(_obj, type):
        _obj.__module__ = __name__
del _name, _obj


def _summary(self: Result) -> dict:
    """summary.json of this run as a dict (json.loads of summary_json())."""
    return json.loads(self.summary_json())


Result.summary = _summary
