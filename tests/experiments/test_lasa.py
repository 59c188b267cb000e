"""The LASA experiment: one shape on the SCARA reaches its target with k̄ balanced, pushed alike; the rig; the CLI."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import pvfc_command

from pvfc.errors import InvalidParameterError
from pvfc.experiments.lasa import LASA, lasa
from pvfc.experiments.lasa_data import lasa_demonstrations
from pvfc.experiments.lasa_rig import JOINT_TOLERANCE, Placement, rig, shape_demonstrations

BALANCE_TOL = 1e-9  # relative: the target for k̄ − k̄(0) − ∫τ_eᵀq̇ in every run
MAP_TOL = 1e-12  # mm: an affine map and its inverse
IK_TOL = 1e-9  # m: the inverse kinematics' fit
PUSH_TOL = 1e-9  # the push's acceleration, from ABA

SHAPE = "Line"  # the shortest demonstrations (2.8 s): the quickest run that reaches its target


@pytest.fixture(scope="module")
def line():
    """One short run: the shape fitted with 3 Gaussians, 7 closed loops, one pushed start."""
    return lasa(
        shape=SHAPE, setting=replace(LASA, components=3, pushed=1, duration_factor=1.5), progress=False
    )


def test_every_closed_loop_reaches_the_target(line):
    assert line.metrics["closed_reached"] == 7 and line.metrics["closed_all_reached"] == 1.0
    # within 1e-3 rad at the end, told in the data's mm (the placement's scale: 2 rad per the shape's extent)
    assert line.metrics["closed_final_distance_max"] <= line.metrics["reach_tolerance"]
    np.testing.assert_allclose(
        line.metrics["reach_tolerance"] * line.metrics["placement_scale"], JOINT_TOLERANCE
    )
    assert math.isfinite(line.metrics["closed_reach_time"])
    assert line.metrics["rollout_reached"] == 7


def test_every_run_keeps_the_energy_balance(line):
    """Eq. (25): k̄ changes only by the external work, in the closed loops and the pushed PVFC run."""
    assert line.metrics["energy_balance_relative"] <= BALANCE_TOL
    assert line.metrics["pvfc_pushed_energy_balance_relative"] <= BALANCE_TOL
    # the robot starts at rest: the flywheel holds all of k̄ = Ē then, and never less than some of it
    np.testing.assert_allclose(line.result.energy[0], line.metrics["energy"], rtol=1e-12)
    assert 0.0 < line.metrics["flywheel_share_min"] < 1.0


def test_the_push_changes_pvfcs_energy_by_its_work_alone(line):
    t, energy, work = (line.extras[f"pushed_pvfc_{name}"] for name in ("t", "energy", "external_work"))
    start, end = line.extras["push_window"]
    assert abs(work[-1]) > 1e-3 * energy[0]  # the push did work
    np.testing.assert_allclose(energy - energy[0], work, atol=BALANCE_TOL * energy.max())
    before, after = t < start, t >= end + 0.01
    np.testing.assert_allclose(work[before], 0.0, atol=0.0)
    np.testing.assert_allclose(work[after], work[-1], rtol=1e-12)  # no work outside the window


def test_each_pushed_controller_still_reaches_the_target_and_the_scores_are_consistent(line):
    m = line.metrics
    for name in ("pvfc", "tracker", "dccl"):
        assert m[f"{name}_pushed_reached"] == 1.0, name
        assert m[f"{name}_pushed_deviation"] > 0.0
    np.testing.assert_allclose(m["dtw_ratio"], m["closed_dtw"] / m["rollout_dtw"], rtol=1e-12)
    # the three controllers felt the same force window
    for name in ("pvfc", "tracker", "dccl"):
        tau_e = line.extras[f"pushed_{name}_tau_e"]
        t = line.extras[f"pushed_{name}_t"]
        inside = (t >= line.extras["push_window"][0]) & (t < line.extras["push_window"][1])
        np.testing.assert_array_equal(
            tau_e[inside], np.broadcast_to(line.extras["push_torque"], tau_e[inside].shape)
        )


def test_the_output_writes_its_arrays_and_figures(line, tmp_path):
    path = line.save(tmp_path / "lasa.npz")
    with np.load(path, allow_pickle=False) as saved:
        assert saved["demonstration_x"].shape == (7, 1000, 2)
        assert saved["closed_x"].shape[1:] == (7, 2) and saved["rollout_x"].shape[1:] == (7, 2)
    figures = line.plot(tmp_path / "figures")
    assert [p.name for p in figures] == [f"lasa_{SHAPE}_scara.png", f"lasa_{SHAPE}_scara_energy.png"]
    assert all(p.stat().st_size > 10_000 for p in figures)


def test_a_placement_maps_back_exactly():
    points = lasa_demonstrations("GShape")[0][1]
    placement = Placement.filling(points, (0.3, -0.1), 0.2)
    mapped = placement.to_robot(points)
    np.testing.assert_allclose(np.ptp(mapped, axis=0).max(), 0.2, rtol=1e-12)
    np.testing.assert_allclose(placement.to_data(mapped), points, atol=MAP_TOL)


@pytest.fixture(scope="module")
def panda():
    return rig("panda", np.vstack([x for _, x in lasa_demonstrations("Angle")]))


def test_the_pandas_hand_is_placed_on_the_square_with_its_orientation_held(panda):
    corners = np.array([[-0.1, -0.1], [0.1, 0.1]]) + np.asarray(panda.placement.centre)
    Q = panda.configurations(corners)
    for q, p in zip(Q, corners, strict=True):
        pose = panda.robot.frame_pose(q, panda.frame)
        np.testing.assert_allclose(pose.translation, [p[0], p[1], panda.height], atol=IK_TOL)
        np.testing.assert_allclose(pose.rotation, panda.orientation, atol=IK_TOL)
    np.testing.assert_allclose(panda.plane(Q), corners, atol=IK_TOL)


def test_a_push_gives_the_free_hand_the_acceleration_asked_along_its_direction(panda):
    """τ_e = Jᵀf, f ∥ n: ABA at rest (gravity compensated) gives the hand J q̈ with nᵀ J q̈ = a."""
    q = panda.configurations(np.asarray(panda.placement.centre)[None])[0]
    n, a = np.array([0.6, -0.8, 0.0]), 2.5
    tau_e = panda.push_torque(q, n[:2], a)
    qdd = panda.robot.forward_dynamics(q, np.zeros(7), tau_e + panda.robot.gravity(q))
    hand = panda.robot.frame_jacobian(q, panda.frame) @ qdd
    np.testing.assert_allclose(n @ hand, a, rtol=PUSH_TOL)
    force = np.linalg.lstsq(panda.robot.frame_jacobian(q, panda.frame).T, tau_e, rcond=None)[0]
    np.testing.assert_allclose(np.cross(force, n), 0.0, atol=PUSH_TOL * np.linalg.norm(force))


def test_a_push_across_the_scaras_motion_does_no_work_as_it_starts():
    scara = rig("scara", np.vstack([x for _, x in lasa_demonstrations("Angle")]))
    q, v, a = np.array([0.3, 1.2]), np.array([1.5, -0.5]), 4.0
    across = np.array([-v[1], v[0]])
    tau_e = scara.push_torque(q, across, a)
    np.testing.assert_allclose(tau_e @ v, 0.0, atol=PUSH_TOL)
    np.testing.assert_allclose(
        across @ np.linalg.solve(scara.robot.mass_matrix(q), tau_e), a * np.linalg.norm(across), rtol=PUSH_TOL
    )


def test_shapes_and_robots_are_refused_by_name():
    with pytest.raises(InvalidParameterError, match="did you mean 'Sshape'"):
        shape_demonstrations("Sshap")
    with pytest.raises(InvalidParameterError, match="robot = 'ur5'"):
        rig("ur5", np.zeros((2, 2)))


def test_the_command_line_runs_a_short_lasa_run(tmp_path):
    out = tmp_path / "lasa.npz"
    result = pvfc_command(
        "run", "lasa", "--shape", SHAPE, "--duration", "0.3", "--no-plot", "--no-progress", "--out", str(out)
    )
    assert result.returncode == 0, result.stderr
    assert "lasa: Line on the scara" in result.stdout and "pushed" in result.stdout
    with np.load(out, allow_pickle=False) as saved:
        np.testing.assert_allclose(saved["t"][-1], 0.3)


def test_the_command_line_refuses_an_unknown_shape_by_name():
    result = pvfc_command("run", "lasa", "--shape", "Angel", "--no-plot")
    assert result.returncode == 2
    assert "shape = 'Angel' (did you mean 'Angle'?)" in result.stderr


def test_a_shape_in_the_wrong_case_is_matched_and_every_shape_listed():
    """The set writes GShape beside Sshape: 'Gshape' was answered 'did you mean Zshape?', without the list."""
    from pvfc.experiments.lasa_data import lasa_names

    with pytest.raises(
        InvalidParameterError, match=r"shape = 'Gshape' \(did you mean 'GShape'\?\); the shapes: "
    ) as refused:
        shape_demonstrations("Gshape")
    assert all(name in str(refused.value) for name in lasa_names())


def test_the_sweeps_settings_are_checked_by_name_before_any_case_runs():
    from pvfc.experiments.sweepable import sweepable

    study = sweepable("lasa")
    complete = study.complete({"shape": "GShape", "push.direction": "against"}, "lasa")
    assert complete["robot"] == "scara" and complete["push.starts"] == LASA.pushed
    with pytest.raises(InvalidParameterError, match="shape = 'Gshape'.*'GShape'"):
        study.complete({"shape": "Gshape"}, "lasa")
    with pytest.raises(InvalidParameterError, match="push.direction"):
        study.complete({"push.direction": "sideways"}, "lasa")
