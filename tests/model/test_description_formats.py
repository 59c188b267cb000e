"""Every description format goes through the same validation: URDF, xacro, MJCF, a Pinocchio model."""

from __future__ import annotations

import sys
import warnings

import numpy as np
import pinocchio as pin
import pytest
from description_texts import MJCF_ARM, XACRO_ARM

import pvfc

M_RTOL = 1e-12  # the same model by two routes: equal to rounding

SCARA_PATH = pvfc.robots.urdf_path("scara")

# the SCARA's link 1 and 2 in MJCF (radians), to compare with its URDF
MJCF_SCARA = """<mujoco model="scara">
  <compiler angle="radian"/>
  <worldbody>
    <body name="link1" pos="0 0 0.30">
      <joint name="joint1" type="hinge" axis="0 0 1"/>
      <inertial pos="0.25 0 0" mass="12.0" diaginertia="0.02 0.60 0.60"/>
      <body name="link2" pos="0.40 0 0.08">
        <joint name="joint2" type="hinge" axis="0 0 1"/>
        <inertial pos="0.15 0 0" mass="3.0" diaginertia="0.005 0.05 0.05"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


# ---------------------------------------------------------------------------------- a Pinocchio model
def test_from_pinocchio_takes_a_model_or_a_robot_wrapper_and_leaves_it_alone():
    model = pin.buildModelFromUrdf(str(SCARA_PATH))
    from_model = pvfc.Robot.from_pinocchio(model, name="mine")
    wrapper = pin.RobotWrapper.BuildFromURDF(str(SCARA_PATH))
    from_wrapper = pvfc.Robot.from_pinocchio(wrapper)
    scara = pvfc.robots.scara()
    q = np.array([0.4, -1.3])
    for robot in (from_model, from_wrapper):
        np.testing.assert_allclose(robot.mass_matrix(q), scara.mass_matrix(q), rtol=M_RTOL)
        assert robot.source is None and robot.continuous.all()
    assert from_model.name == "mine" and from_model.description == "model 'mine'"
    assert from_model.model is not model
    with pytest.raises(pvfc.InvalidParameterError, match="got str"):
        pvfc.Robot.from_pinocchio("scara.urdf")


def test_from_pinocchio_welds_a_free_flyer_only_when_asked():
    model = pin.buildModelFromUrdf(str(SCARA_PATH), pin.JointModelFreeFlyer())
    with pytest.raises(pvfc.URDFError, match="JointModelFreeFlyer.*fixed_base=True welds a floating base"):
        pvfc.Robot.from_pinocchio(model)
    robot = pvfc.Robot.from_pinocchio(model, fixed_base=True)
    assert robot.joint_names == ("joint1", "joint2")
    assert model.nq == 11  # the given model is not modified
    np.testing.assert_allclose(
        robot.mass_matrix(np.zeros(2)), pvfc.robots.scara().mass_matrix(np.zeros(2)), rtol=M_RTOL
    )


def test_from_pinocchio_checks_the_bodies_the_dynamics_sees():
    """A body that breaks the triangle inequality: strict refuses it, warn loads it and names the body."""
    model = pin.buildModelFromUrdf(str(SCARA_PATH))
    joint = model.getJointId("joint2")
    body = model.inertias[joint]
    model.inertias[joint] = pin.Inertia(body.mass, body.lever, np.diag([0.01, 0.01, 0.05]))
    with pytest.raises(pvfc.URDFError) as info:
        pvfc.Robot.from_pinocchio(model)
    assert info.value.element == "body of joint 'joint2' (links 'link2', 'tool')"
    assert "triangle inequality" in info.value.problem
    with pytest.warns(pvfc.errors.URDFWarning, match="body of joint 'joint2'.*triangle inequality"):
        assert pvfc.Robot.from_pinocchio(model, validation="warn").nv == 2
    model.inertias[joint] = pin.Inertia(-1.0, body.lever, body.inertia)
    with pytest.raises(pvfc.URDFError, match="mass = -1 kg"):
        pvfc.Robot.from_pinocchio(model, validation="warn")


def test_a_model_with_no_moving_joint_is_refused_clearly():
    with pytest.raises(pvfc.URDFError, match="has no moving joint"):
        pvfc.Robot.from_pinocchio(pin.Model())
    scara = pin.buildModelFromUrdf(str(SCARA_PATH))
    with pytest.raises(pvfc.URDFError, match=r"has no moving joint \(every joint is fixed or locked\)"):
        pvfc.Robot.from_pinocchio(scara, locked_joints=["joint1", "joint2"])


# ---------------------------------------------------------------------------------- MJCF
def test_mjcf_and_urdf_of_the_same_arm_give_the_same_dynamics():
    robot = pvfc.Robot.from_mjcf(MJCF_SCARA)
    scara = pvfc.robots.scara()
    assert robot.joint_names == scara.joint_names and robot.description == "<MJCF string>"
    for q in (np.zeros(2), np.array([0.7, -2.1])):
        np.testing.assert_allclose(robot.mass_matrix(q), scara.mass_matrix(q), rtol=M_RTOL)
    np.testing.assert_allclose(robot.gravity(np.array([0.7, -2.1])), 0.0, atol=1e-12)


def test_mjcf_slide_ranges_are_metres_whatever_the_angle_unit(tmp_path):
    path = tmp_path / "arm.xml"
    path.write_text(MJCF_ARM)
    robot = pvfc.Robot.from_mjcf(path, fixed_base=True)
    np.testing.assert_allclose([robot.lower[2], robot.upper[2]], [-0.05, 0.05], rtol=1e-12)
    np.testing.assert_allclose(robot.upper[:2], np.radians([120.0, 150.0]), rtol=1e-12)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("<robot name='x'/>", ["<MJCF string>", "root element <robot>", "expected <mujoco>"]),
        ('<!DOCTYPE m [<!ENTITY e "x">]><mujoco/>', ["<!DOCTYPE>", "not allowed"]),
        ("<mujoco><worldbody>", ["malformed XML"]),
        (MJCF_ARM.replace('mass="1.2"', 'mass="-1.2"'), ["mass = -1.2 kg"]),
    ],
)
def test_bad_mjcf_is_refused_with_a_urdf_error(text, words):
    with pytest.raises(pvfc.URDFError) as info:
        pvfc.Robot.from_mjcf(text, fixed_base=True)
    for word in words:
        assert word in str(info.value)


# ---------------------------------------------------------------------------------- xacro
def test_xacro_finds_packages_in_package_dirs(tmp_path):
    (tmp_path / "share" / "arm_description").mkdir(parents=True)
    (tmp_path / "share" / "arm_description" / "arm.urdf.xacro").write_text(XACRO_ARM)
    main = tmp_path / "robot.urdf.xacro"
    main.write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="wrapped">'
        '<xacro:include filename="$(find arm_description)/arm.urdf.xacro"/></robot>'
    )
    robot = pvfc.Robot.from_xacro(main, args={"length": 0.5}, package_dirs=[str(tmp_path / "share")])
    assert robot.joint_names == ("joint1", "joint2")
    np.testing.assert_allclose(robot.mass_matrix(np.zeros(2))[1, 1], 0.8 * 0.5**2 / 3, rtol=1e-12)
    with pytest.raises(
        pvfc.URDFError, match=r"\$\(find arm_description\): no package 'arm_description'.*package_dirs"
    ):
        pvfc.Robot.from_xacro(main, package_dirs=[str(tmp_path)])


def test_xacro_errors_and_refusals_name_the_file(tmp_path):
    path = tmp_path / "bad.urdf.xacro"
    path.write_text(XACRO_ARM.replace("${mass*L*L/12}", "${mass*width}"))
    with pytest.raises(pvfc.URDFError) as info:
        pvfc.Robot.from_xacro(path)
    assert info.value.source == str(path)
    assert "name 'width' is not defined" in info.value.problem
    path.write_text(XACRO_ARM.replace('mass="0.8"', 'mass="-0.8"'))
    with pytest.raises(
        pvfc.URDFError, match=r"bad.urdf.xacro \(expanded by xacro\): link 'link2': mass = -0.8"
    ):
        pvfc.Robot.from_xacro(path)
    path.write_text('<!DOCTYPE r [<!ENTITY e SYSTEM "file:///etc/passwd">]>' + XACRO_ARM.split("?>", 1)[1])
    with pytest.raises(pvfc.URDFError, match="<!DOCTYPE>"):
        pvfc.Robot.from_xacro(path)


def test_xacro_missing_is_a_missing_dependency_error(tmp_path, monkeypatch):
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(XACRO_ARM)
    monkeypatch.setitem(sys.modules, "xacro", None)  # import xacro now raises ImportError
    with pytest.raises(pvfc.errors.MissingDependencyError, match=r'pip install "pvfc\[xacro\]"'):
        pvfc.Robot.from_xacro(path)


def test_no_warning_for_a_valid_description(tmp_path):
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(XACRO_ARM)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pvfc.Robot.from_xacro(path)
        pvfc.Robot.from_mjcf(MJCF_SCARA)
