"""The JSON of the synthesis's small results is pinned: ``SolverInfo.to_dict`` and
``Relaxation.to_dict`` are ``dataclasses.asdict`` (issue 14), which must give the keys, their order
and the values that the hand-written dicts gave, so that the ``rbfanalysis design`` payload does
not change. The expected texts are literals, not computed by the code under test."""

import math

import rbfanalysis as rbf
from rbfanalysis.cli._common import json_text


def test_solver_info_json_is_the_contracts():
    info = rbf.SolverInfo(status="Solve_Succeeded", success=True, iterations=12, time=0.5,
                          solves=3)
    assert list(info.to_dict()) == ["status", "success", "iterations", "time", "solves"]
    assert json_text(info.to_dict()) == (
        '{\n  "status": "Solve_Succeeded",\n  "success": true,\n  "iterations": 12,\n'
        '  "time": 0.5,\n  "solves": 3\n}')


def test_relaxation_json_is_the_contracts():
    relax = rbf.Relaxation("command noise", math.nan, "raise command_noise_limit")
    assert list(relax.to_dict()) == ["condition", "by", "advice"]
    # NaN stays a float in the dict; the CLI's strict JSON writes it as null
    assert math.isnan(relax.to_dict()["by"])
    assert json_text(relax.to_dict()) == (
        '{\n  "condition": "command noise",\n  "by": null,\n'
        '  "advice": "raise command_noise_limit"\n}')


def test_infeasible_design_json_nests_them_unchanged():
    result = rbf.InfeasibleDesign(rbf.DEFAULT_SPEC,
                                  (rbf.Relaxation("position ultimate bound", 0.25, "raise it"),),
                                  rbf.SolverInfo("Infeasible_Problem_Detected", False, 40, 1.5, 2))
    payload = result.to_dict()
    assert math.isnan(payload.pop("approx_error_bound"))  # u_bar: NaN without a certificate
    assert payload == {
        "feasible": False, "gains": None, "eta": None, "certificate": [],
        "relax": [{"condition": "position ultimate bound", "by": 0.25, "advice": "raise it"}],
        "solver": {"status": "Infeasible_Problem_Detected", "success": False, "iterations": 40,
                   "time": 1.5, "solves": 2}}
