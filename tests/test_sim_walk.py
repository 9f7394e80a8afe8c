"""Short walks executed in MuJoCo: they stay up, the files are written, a slippery floor is seen."""

import json

import numpy as np
import pytest

from wholebody_cwc.cli import main
from wholebody_cwc.fileio import verify_manifest
from wholebody_cwc.sim import SimulationSettings, simulate
from wholebody_cwc.sim.folder import load_walk_folder
from wholebody_cwc.walk import run_walk


@pytest.fixture(scope="module")
def talos_folder(tmp_path_factory):
    """A 2-step Talos walk's output folder (no simulation yet)."""
    out = tmp_path_factory.mktemp("talos_walk")
    run_walk("talos", "flat", steps=2, out=out, html=False, progress=False)
    return out


def test_simulate_command_walks_talos_and_writes_its_files(talos_folder, capsys):
    assert not (talos_folder / "sim.json").exists()
    assert main(["simulate", str(talos_folder)]) == 0
    verdict = capsys.readouterr().out
    assert "walked" in verdict and "FELL" not in verdict
    report = json.loads((talos_folder / "sim.json").read_text())
    assert report["success"] and not report["fell"]
    assert report["stance_slip_max_m"] <= 0.005
    assert report["com_deviation_max_m"] <= 0.03
    assert report["torque_ratio_max"] <= 1.0 + 1e-9
    assert report["controller"]["solver"].startswith("proxsuite.proxqp.dense")
    with np.load(talos_folder / "sim.npz") as sim, np.load(talos_folder / "motion.npz") as motion:
        for key in ("t", "q", "v", "joint_names", "robot"):  # motion.npz's layout and keys
            assert key in sim.files
        assert sim["q"].shape[1] == motion["q"].shape[1]
        assert str(sim["robot"]) == str(motion["robot"])
        np.testing.assert_array_equal(sim["joint_names"], motion["joint_names"])
        assert sim["t"][-1] == pytest.approx(motion["t"][-1], abs=0.011)
        assert sim["foot_force"].shape == (len(sim["t"]), 2, 3)
        # standing at the end: the feet carry the weight
        assert sim["foot_force"][-1, :, 2].sum() == pytest.approx(90.27 * 9.81, rel=0.05)
    assert verify_manifest(talos_folder) == []  # the manifest lists the new files


def test_a_floor_far_more_slippery_than_planned_is_reported(talos_folder):
    robot, plan, motion, boxes = load_walk_folder(talos_folder)
    result = simulate(robot, plan, motion, boxes,
                      settings=SimulationSettings(friction_scale=0.03, duration=2.4))
    assert not result.success
    assert result.fell or result.metrics["stance_slip_max_m"] > 0.005
    assert "walked" not in result.verdict() or "bars missed" in result.verdict()


def test_g1_walks_two_steps(g1):
    result = run_walk(g1, "flat", steps=2, out=None, html=False, progress=False, simulate=True)
    sim = result.simulation
    assert not sim.fell, sim.verdict()
    assert sim.metrics["stance_slip_max_m"] <= 0.005
    assert sim.metrics["com_deviation_max_m"] <= 0.03
    assert "simulation (g1, MuJoCo): walked" in result.summary()


def test_simulate_refuses_a_folder_that_is_not_a_walk(tmp_path, capsys):
    assert main(["simulate", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert "not a walk's output folder" in error and "wholebody-cwc walk --out" in error
    assert main(["simulate", str(tmp_path / "missing")]) == 2
    assert "is not a folder" in capsys.readouterr().err
