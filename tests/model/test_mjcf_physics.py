"""MJCF physics settings: pvfc's M(q), g(q) and forward dynamics against MuJoCo's own compilation of the same file.

MuJoCo is an independent computation: ``mj_fullM`` gives its mass matrix, ``qfrc_bias`` at
q̇ = 0 its gravity, and ``qacc`` at zero applied force the whole of what it would simulate
(bias, springs, dampers, friction, gravity compensation). A setting pvfc honours must agree to
1e-12; one it refuses is shown to change MuJoCo's dynamics, so a silent load would be wrong.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from pvfc import Robot
from pvfc.errors import URDFError, URDFWarning
from pvfc.model.mjcf_physics import euler_quaternion

mujoco = pytest.importorskip("mujoco")

ATOL = 1e-12
INERTIAL_2 = '<inertial pos="0.5 0.1 0" mass="1" diaginertia="0.1 0.2 0.3" quat="0.9 0.1 0.2 0.3"/>'


def arm(
    joint1: str = "",
    joint2: str = "",
    compiler: str = '<compiler angle="radian"/>',
    option: str = "",
    default: str = "",
    body1: str = "",
    inertial1: str = 'pos="0.5 0 0" mass="1" diaginertia="0.1 0.2 0.3"',
    body2: str = INERTIAL_2,
) -> str:
    """A two-link arm whose links swing in the vertical x–z plane (gravity does work on both)."""
    return f"""<mujoco model="arm">{compiler}{option}{default}
  <worldbody>
    <body name="l1" pos="0 0 0" {body1}>
      <joint name="j1" type="hinge" axis="0 1 0" {joint1}/>
      <inertial {inertial1}/>
      <body name="l2" pos="1 0 0" euler="0.3 0.2 0.1">
        <joint name="j2" type="hinge" axis="0 1 0" {joint2}/>
        {body2}
      </body>
    </body>
  </worldbody>
</mujoco>"""


CONFIGURATIONS = np.random.default_rng(0).uniform(-2.0, 2.0, (5, 2))
VELOCITIES = np.random.default_rng(1).uniform(-1.0, 1.0, (5, 2))


def mujoco_dynamics(xml: str, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MuJoCo's M(q), g(q) (bias at q̇ = 0) and q̈ at (q, v) with no applied force."""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q, 0.0
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    g = data.qfrc_bias.copy()
    data.qvel[:] = v
    mujoco.mj_forward(model, data)
    return M, g, data.qacc.copy()


def assert_agrees(robot: Robot, xml: str, dynamics: bool = True) -> None:
    for q, v in zip(CONFIGURATIONS, VELOCITIES, strict=True):
        M, g, qacc = mujoco_dynamics(xml, q, v)
        np.testing.assert_allclose(robot.mass_matrix(q), M, atol=ATOL, rtol=0)
        np.testing.assert_allclose(robot.gravity(q), g, atol=ATOL, rtol=0)
        if dynamics:
            np.testing.assert_allclose(robot.forward_dynamics(q, v, np.zeros(2)), qacc, atol=1e-10, rtol=0)


HONOURED = {
    "plain": arm(),
    "armature": arm('armature="0.5"', 'armature="0.25"'),
    "armature from the main default": arm(default='<default><joint armature="0.7"/></default>'),
    "armature from a class": arm(
        'class="a"', default='<default><default class="a"><joint armature="0.7"/></default></default>'
    ),
    "armature from childclass": arm(
        default='<default><default class="c"><joint armature="1.1"/></default></default>',
        body1='childclass="c"',
    ),
    "ref (radian)": arm('ref="0.3"'),
    "ref (degree)": arm('ref="30"', compiler='<compiler angle="degree"/>'),
    "gravity -1": arm(option='<option gravity="0 0 -1"/>'),
    "gravity sideways": arm(option='<option gravity="1 2 -3"/>'),
    "gravity disabled": arm(option='<option><flag gravity="disable"/></option>'),
    "degree euler": arm(compiler='<compiler angle="degree"/>', body1='euler="10 20 30"'),
    "eulerseq zyx": arm(compiler='<compiler angle="radian" eulerseq="zyx"/>', body1='euler="0.1 0.2 0.3"'),
    "axisangle normalized": arm(body1='axisangle="0 0 1 0.5"'),
    "axisangle unnormalized": arm(body1='axisangle="1 1 0 0.5"'),
    "axisangle unnormalized (degree)": arm(
        compiler='<compiler angle="degree"/>', body1='axisangle="0 0 2 30"'
    ),
    "inertial axisangle unnormalized": arm(
        inertial1='pos="0.5 0 0" mass="1" diaginertia="0.1 0.2 0.3" axisangle="1 1 0 0.5"'
    ),
    "damping disabled by flag": arm('damping="2"', option='<option><flag damper="disable"/></option>'),
    "inertia from geoms (no inertial)": arm(
        body2='<geom type="capsule" fromto="0 0 0 0.5 0.1 0" size="0.05"/>'
    ),
}
for _sequence in ("XYZ", "ZYX", "xYz", "ZXZ", "XyZ", "zxz"):
    HONOURED[f"eulerseq {_sequence}"] = arm(
        compiler=f'<compiler angle="radian" eulerseq="{_sequence}"/>', body1='euler="0.1 0.2 0.3"'
    )
HONOURED["eulerseq XYZ (degree, on an inertial)"] = arm(
    compiler='<compiler angle="degree" eulerseq="XYZ"/>',
    inertial1='pos="0.5 0 0" mass="1" diaginertia="0.1 0.2 0.3" euler="10 20 30"',
)


@pytest.mark.parametrize("case", sorted(HONOURED))
def test_honoured_settings_match_mujoco(case: str) -> None:
    xml = HONOURED[case]
    assert_agrees(Robot.from_mjcf(xml), xml)


def test_armature_reaches_every_dynamics_path() -> None:
    """Armature is in M(q), in forward and inverse dynamics and in the kinetic energy (the energy ledger's ½vᵀMv)."""
    xml = HONOURED["armature"]
    robot = Robot.from_mjcf(xml)
    np.testing.assert_array_equal(robot.model.armature, [0.5, 0.25])
    q, v, a = CONFIGURATIONS[0], VELOCITIES[0], np.array([0.3, -0.2])
    M = robot.mass_matrix(q)
    np.testing.assert_allclose(robot.kinetic_energy(q, v), 0.5 * v @ M @ v, rtol=1e-14)
    tau = robot.inverse_dynamics(q, v, a)
    np.testing.assert_allclose(robot.forward_dynamics(q, v, tau), a, atol=1e-12)
    bare = Robot.from_mjcf(HONOURED["plain"])
    np.testing.assert_allclose(M - bare.mass_matrix(q), np.diag([0.5, 0.25]), atol=1e-14)


def test_gravity_survives_locked_joints() -> None:
    xml = HONOURED["gravity sideways"]
    robot = Robot.from_mjcf(xml, locked_joints={"j2": 0.4})
    np.testing.assert_allclose(robot.model.gravity.linear, [1.0, 2.0, -3.0])
    full = Robot.from_mjcf(xml)
    np.testing.assert_allclose(
        robot.gravity(np.array([0.2]))[0], full.gravity(np.array([0.2, 0.4]))[0], atol=1e-12
    )


def test_gravity_disabled_does_no_work() -> None:
    robot = Robot.from_mjcf(HONOURED["gravity disabled"])
    assert not robot.gravity_does_work
    np.testing.assert_array_equal(robot.gravity(CONFIGURATIONS[1]), np.zeros(2))


def test_euler_quaternion_matches_mujoco_conversion() -> None:
    """The conversion against MuJoCo's own (mju_euler2Quat), every sequence MuJoCo accepts."""
    rng = np.random.default_rng(2)
    for sequence in ("xyz", "XYZ", "zyx", "ZYX", "xYz", "XyZ", "zxz", "ZxZ", "yzy"):
        angles = rng.uniform(-3.0, 3.0, 3)
        expected = np.zeros(4)
        mujoco.mju_euler2Quat(expected, angles, sequence)
        np.testing.assert_allclose(euler_quaternion(list(angles), sequence), expected, atol=1e-14)


REFUSED = {
    "damping": (arm('damping="2"'), "damping='2'"),
    "stiffness": (arm('stiffness="3" springref="0.2"'), "stiffness='3'"),
    "frictionloss": (arm('frictionloss="0.5"'), "frictionloss='0.5'"),
    "damping from a default class": (
        arm('class="d"', default='<default><default class="d"><joint damping="4"/></default></default>'),
        "damping='4'",
    ),
    "stiffness from the main default": (
        arm(default='<default><joint stiffness="5"/></default>'),
        "stiffness='5'",
    ),
    "damping through childclass, inherited": (
        arm(
            default='<default><default class="p"><joint damping="1.5"/><default class="c"/></default></default>',
            body1='childclass="c"',
        ),
        "damping='1.5'",
    ),
    "gravcomp": (arm(body1='gravcomp="1"'), "gravcomp='1'"),
    "fluid viscosity": (arm(option='<option viscosity="0.5"/>'), "viscosity"),
    "wind in air": (arm(option='<option wind="5 0 0" density="1.2"/>'), "density='1.2'"),
}


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_ignored_forces_are_refused_strict_and_warned(case: str) -> None:
    xml, named = REFUSED[case]
    with pytest.raises(URDFError, match=re.escape(named)):
        Robot.from_mjcf(xml)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = Robot.from_mjcf(xml, validation="warn")
    assert any(isinstance(w.message, URDFWarning) and named in str(w.message) for w in caught)
    # the refusal is needed: MuJoCo's simulation of the same file differs from pvfc's dynamics
    differences = []
    for q, v in zip(CONFIGURATIONS, VELOCITIES, strict=True):
        qacc = mujoco_dynamics(xml, q, v)[2]
        differences.append(np.abs(robot.forward_dynamics(q, v, np.zeros(2)) - qacc).max())
    assert max(differences) > 1e-3


def test_settotalmass_is_refused() -> None:
    xml = arm(compiler='<compiler angle="radian" settotalmass="10"/>')
    with pytest.raises(URDFError, match="settotalmass"):
        Robot.from_mjcf(xml)


@pytest.mark.parametrize(
    ("xml", "named"),
    [
        (arm(compiler='<compiler angle="radian" coordinate="global"/>'), "coordinate='global'"),
        (
            arm(
                compiler='<compiler angle="radian" inertiafromgeom="true"/>',
                body2=INERTIAL_2 + '<geom size="0.1"/>',
            ),
            "inertiafromgeom",
        ),
        (arm(body1='axisangle="0 0 0 0.5"'), "zero axis"),
        (arm(compiler='<compiler eulerseq="xyw"/>'), "eulerseq='xyw'"),
        (
            arm(
                compiler='<compiler eulerseq="XYZ"/>',
                default='<default><geom euler="1 2 3"/></default>',
            ),
            "euler in a default class",
        ),
        (arm('class="nope"'), "class 'nope'"),
        (arm(option='<option gravity="0 0 nan"/>'), "gravity='0 0 nan'"),
        (arm('damping="lots"'), "damping='lots'"),
    ],
)
def test_misread_settings_are_refused_whatever_the_validation(xml: str, named: str) -> None:
    for validation in ("strict", "warn"):
        with pytest.raises(URDFError, match=re.escape(named)):
            Robot.from_mjcf(xml, validation=validation)


def test_zero_forces_and_unused_classes_load() -> None:
    xml = arm(
        'damping="0" frictionloss="0"',
        default='<default><default class="unused"><joint damping="9"/></default></default>',
    )
    assert_agrees(Robot.from_mjcf(xml), xml)
