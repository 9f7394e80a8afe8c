"""The paper's claims (Sec. IV), checked end to end through run_comparison (~15 s)."""

import json

import numpy as np
import pytest

from wholebody_cwc.exceptions import InvalidInputError
from wholebody_cwc.experiments import PLANNERS, format_summary, run_comparison
from wholebody_cwc.planning.evaluation import evaluate_plan
from wholebody_cwc.planning.plan import CentroidalPlan

CWC = ("cwc-polytope", "cwc-ellipsoid")
#: Half the distance between Talos' feet centres (0.17 m): a larger CoM distance would put the
#: two plans' CoM over different feet; the observed maximum (0.06 m) is in the weight shift
#: before the first step.
FLAT_DISTANCE_BOUND = 0.085
#: Steady walking (after the first, before the last single support): a quarter of the sole
#: width (0.124 m); observed: 0.02 m.
FLAT_WALKING_DISTANCE_BOUND = 0.031


@pytest.fixture(scope="module")
def tilted(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper-tilted")
    return out, run_comparison("paper-tilted", out, progress=False, repeat=1)


@pytest.fixture(scope="module")
def flat(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper-flat")
    return out, run_comparison("paper-flat", out, progress=False, repeat=1, scaling=(100, 160))


def test_problem_sizes_match_the_paper(tilted, flat):
    for (_, summary), knots, variables in ((tilted, 268, 4556), (flat, 549, 9333)):
        for name in CWC:
            record = summary["planners"][name]
            assert record["knots"] == knots
            assert record["n_paper_variables"] == variables
            assert record["n_variables"] >= variables


def test_tilted_zmp_plan_leaves_the_cone(tilted):
    zmp = tilted[1]["planners"]["zmp"]
    assert zmp["margin_min"] < 0
    assert zmp["n_negative_margin"] > 0
    # the planner's friction model (4-edge inner pyramid): no distribution of the needed wrench
    assert zmp["friction_pyramid"]["n_violations"] > 0
    assert zmp["friction_pyramid"]["worst_excess_N"] > 1.0


@pytest.mark.parametrize("name", CWC)
def test_tilted_cwc_plans_stay_strictly_inside(tilted, name):
    out, summary = tilted
    record = summary["planners"][name]
    lower = summary["settings"]["margin_lower_bound"]
    assert lower > 0
    assert record["margin_min"] >= lower - 1e-5  # uniformly positive (paper Sec. IV-B)
    assert record["n_negative_margin"] == 0
    for model in ("friction_pyramid", "friction_coulomb"):
        assert record[model]["n_violations"] == 0
        assert record[model]["n_not_reproduced"] == 0
    # again from the written plan file, at every knot
    plan = CentroidalPlan.load(out / f"plan_{name}.json")
    evaluation = evaluate_plan(plan, friction="pyramid")
    assert np.all(evaluation.margin > 0)
    assert not evaluation.friction_violation.any()
    assert np.all(evaluation.wrench_reproduced)
    loaded = evaluation.point_contact >= 0
    assert np.all(evaluation.friction_excess[loaded] <= evaluation.tolerance * evaluation.weight)


def test_tilted_fig10_moment(tilted):
    fig10 = tilted[1]["fig10_knot"]
    assert fig10["margin"]["zmp"] < 0
    for name in CWC:
        assert fig10["margin"][name] > 0
        assert fig10["usage"][name] < fig10["usage"]["zmp"]


def test_flat_com_paths_stay_close(flat):
    distances = flat[1]["com_distance"]
    assert set(distances) == set(CWC)
    for distance in distances.values():
        assert distance["max_m"] < FLAT_DISTANCE_BOUND
        assert distance["max_walking_m"] < FLAT_WALKING_DISTANCE_BOUND


@pytest.mark.parametrize("name", PLANNERS)
def test_flat_plans_are_friction_feasible(flat, name):
    record = flat[1]["planners"][name]
    assert record["margin_min"] > 0
    assert record["n_negative_margin"] == 0
    for model in ("friction_pyramid", "friction_coulomb"):
        assert record[model]["n_violations"] == 0
    assert record["zmp_outside"] == 0


def test_run_comparison_writes_its_files(tilted, flat):
    for (out, summary), figures in (
        (tilted, ("fig9", "fig10", "fig11a", "fig11b", "fig12")),
        (flat, ("fig5", "fig6a", "fig6b", "fig7", "fig8")),
    ):
        for name in PLANNERS:
            assert (out / f"plan_{name}.json").stat().st_size > 1000
        assert sorted(summary["files"]["figures"]) == sorted(figures)
        for path in summary["files"]["figures"].values():
            with open(path, "rb") as handle:
                assert handle.read(8) == b"\x89PNG\r\n\x1a\n"
        written = json.loads((out / "summary.json").read_text())
        assert written["planners"].keys() == summary["planners"].keys()
        assert written["table"] == format_summary(written)
    table = tilted[1]["table"]
    assert "4556" in table and "7.5 (Gurobi)" in table and "cwc-ellipsoid" in table
    assert len(flat[1]["scaling"]) == 4


def test_quick_path_and_errors(tmp_path):
    summary = run_comparison(
        "paper-flat", tmp_path, progress=False, planners=("zmp",), figures=False, scaling=()
    )
    assert list(summary["planners"]) == ["zmp"]
    assert summary["com_distance"] == {} and "figures" not in summary["files"]
    assert not (tmp_path / "figures").exists()
    with pytest.raises(InvalidInputError):
        run_comparison("paper-flat", tmp_path, progress=False, planners=("lqr",))
    with pytest.raises(InvalidInputError):
        run_comparison("paper-flat", tmp_path, progress=False, repeat=0)
