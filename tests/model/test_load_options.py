"""Loading through one function: ``LoadOptions`` as one frozen value, the descriptions, and the visuals apart."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_robot

import pvfc
from pvfc.model.loading import LoadOptions, MJCFDescription, PinocchioDescription, URDFDescription
from pvfc.robots import urdf_path

ARM = str(urdf_path("rrpc_arm"))
MJCF = """<mujoco model="slider"><worldbody><body name="b"><joint name="j" type="hinge" axis="0 0 1"/>
<inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.01 0.01"/></body></worldbody></mujoco>"""


def test_options_are_frozen_and_copy_what_they_are_given():
    locked = {"telescope": 0.1}
    options = LoadOptions(locked_joints=locked, package_dirs=["/a"])
    locked["telescope"] = 0.5  # the caller's dict changes; the options do not
    assert options.locked_joints == {"telescope": 0.1}
    assert options.package_dirs == ("/a",)
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.fixed_base = True  # type: ignore[misc]
    with pytest.raises(TypeError):
        options.locked_joints["telescope"] = 0.2  # type: ignore[index]


def test_options_load_the_robot_the_keywords_load():
    by_keywords = pvfc.Robot.from_urdf(ARM, locked_joints={"telescope": 0.1}, name="arm")
    by_options = pvfc.Robot.from_urdf(ARM, options=LoadOptions(locked_joints={"telescope": 0.1}, name="arm"))
    by_load = pvfc.Robot.load(URDFDescription(ARM), LoadOptions(locked_joints={"telescope": 0.1}, name="arm"))
    q = np.array([0.3, -0.2, 1.1])
    for robot in (by_options, by_load):
        assert robot.name == by_keywords.name == "arm"
        assert robot.joint_names == by_keywords.joint_names == ("waist", "shoulder", "wrist_roll")
        np.testing.assert_array_equal(robot.mass_matrix(q), by_keywords.mass_matrix(q))
        np.testing.assert_array_equal(robot.locked_configuration, by_keywords.locked_configuration)


def test_options_and_keywords_together_are_refused_by_name():
    with pytest.raises(
        pvfc.InvalidParameterError, match=r"from_urdf: options= and the keywords \['fixed_base'\]"
    ):
        pvfc.Robot.from_urdf(ARM, fixed_base=True, options=LoadOptions())
    with pytest.raises(pvfc.InvalidParameterError, match="expected a pvfc.model.LoadOptions"):
        pvfc.Robot.from_urdf(ARM, options={"fixed_base": True})  # type: ignore[arg-type]
    # a keyword at its default beside options is no conflict
    assert pvfc.Robot.from_urdf(ARM, validation="strict", options=LoadOptions(name="x")).name == "x"


def test_mesh_options_for_a_description_without_meshes_are_refused():
    with pytest.raises(pvfc.InvalidParameterError, match="from_mjcf takes no package_dirs"):
        pvfc.Robot.load(MJCFDescription(MJCF), LoadOptions(package_dirs=["/a"]))
    robot = pvfc.Robot.from_urdf(ARM)
    with pytest.raises(pvfc.InvalidParameterError, match="from_pinocchio takes no allowed_mesh_dirs"):
        pvfc.Robot.load(PinocchioDescription(robot.model), LoadOptions(allowed_mesh_dirs=["/a"]))
    assert pvfc.Robot.load(MJCFDescription(MJCF)).joint_names == ("j",)


def test_visuals_are_the_robots_meshes_apart_from_its_dynamics():
    robot = pvfc.Robot.from_urdf(ARM, locked_joints=["telescope"])
    assert robot.visuals.mesh_dirs == robot.mesh_dirs
    assert robot.visuals.locked_joint_ids == robot.locked_joint_ids
    assert (
        robot.visuals.visual_model().ngeoms == 0
    )  # the arm has no <visual>: an empty geometry model, not an error
    assert not any(hasattr(robot, name) for name in ("visual_model", "resolve_mesh", "mesh_folders"))
    derived = robot.with_payload(1.0)
    assert derived.visuals.mesh_dirs == robot.visuals.mesh_dirs
    with pytest.raises(pvfc.InvalidParameterError, match="was not built from a URDF"):
        pvfc.Robot.load(MJCFDescription(MJCF)).visuals.visual_model()


@pytest.mark.parametrize(
    ("locked", "match"),
    [
        ({"telescope": 5.0}, r"locked_joints\['telescope'\] = 5 is outside the joint's limits \[0, 0.3\]"),
        ({"telescope": float("nan")}, r"locked_joints\['telescope'\] = nan; expected a finite position"),
        ("telescope", r"locked_joints = 'telescope'; expected joint names \(a list\) or a mapping"),
        ([2], r"locked_joints: 2 is not a joint name"),
    ],
)
def test_locked_joints_that_could_not_hold_are_named(locked, match):
    """Once loaded the arm with its telescope at 5 m of 0.3, split a lone name into letters, or blamed the URDF."""
    with pytest.raises(pvfc.InvalidParameterError, match=match):
        pvfc.Robot.from_urdf(ARM, locked_joints=locked)
    assert (
        pvfc.Robot.from_urdf(ARM, locked_joints={"telescope": np.float64(0.1)}).nv == 3
    )  # numpy numbers too


@pytest.mark.parametrize(
    ("mass", "offset", "match"),
    [
        (1.0, (0.1, 0.0), r"payload offset = \(0.1, 0.0\); expected 3 finite coordinates \[m\]"),
        (1.0, "tip", r"payload offset = 'tip'; expected 3 finite coordinates"),
        (1.0, (0.0, np.nan, 0.0), r"payload offset = \(0.0, nan, 0.0\); expected 3 finite"),
        (np.inf, (0.0, 0.0, 0.0), r"payload mass = inf; expected a finite number \[kg\]"),
        ("1 kg", (0.0, 0.0, 0.0), r"payload mass = '1 kg'; expected a real number \[kg\]"),
    ],
)
def test_a_payload_that_is_not_a_mass_at_a_point_is_refused(mass, offset, match):
    """A 2-entry offset reached Pinocchio's Inertia as a raw Boost error; a NaN one made M(q) NaN."""
    with pytest.raises(pvfc.InvalidParameterError, match=match):
        load_robot("scara").with_payload(mass, offset)


def test_a_payload_adds_its_point_mass_to_the_inertia_matrix():
    """Independent check: m at offset r on the last body adds m J_pᵀJ_p to M(q), J_p the point's Jacobian."""
    robot = load_robot("scara")
    mass, offset = 0.7, np.array([0.15, 0.02, 0.0])
    heavier = robot.with_payload(mass, offset)
    q = np.array([0.3, -0.8])
    model, data = robot.model, robot.model.createData()
    q_pin = robot.to_pinocchio(q)
    pin.computeJointJacobians(model, data, q_pin)
    pin.framesForwardKinematics(model, data, q_pin)
    last = model.njoints - 1
    J = pin.getJointJacobian(model, data, last, pin.LOCAL)  # the body's twist, in its joint frame
    J_point = J[:3] - pin.skew(offset) @ J[3:]  # v_p = v + ω × r = v − [r]× ω
    np.testing.assert_allclose(
        heavier.mass_matrix(q) - robot.mass_matrix(q), mass * J_point.T @ J_point, atol=1e-12
    )
