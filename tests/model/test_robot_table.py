"""A representative set of the robot table drives under PVFC: each loads, and its energy balance holds.

One robot per way a description is judged or loaded: a massless frame on a fixed joint (Talos's
arm), a rod-like semidefinite link (finger_edu), a physically impossible link loaded with
``validation="warn"`` (the Allegro hand), a floating base welded in place with the other limbs
locked (Talos's left arm), an MJCF file and a xacro file the tests write. Each run: a regulation
field to mid-range, gravity compensation, Ē from suggest_energy, a push, adaptive integration;
k̄(t) − k̄(0) − W_ext(t) − W_ctrl(t) must stay at rounding level.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from description_texts import MJCF_ARM, XACRO_ARM

import pvfc
from pvfc.fields import RegulationField
from pvfc.model import validate_urdf
from pvfc.simulation import push, simulate

BALANCE_RTOL = 1e-8  # the bound on the energy residual, relative to max k̄
DURATION = 0.6  # [s]
FLYWHEEL_INERTIA = 1.0  # [kg·m²]


def pushed_run(robot: pvfc.Robot):
    """PVFC to mid-range with gravity compensation and a push, integrated adaptively."""
    rng = np.random.default_rng(7)
    lower = np.where(np.isfinite(robot.lower), robot.lower, -math.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, math.pi)
    middle = 0.5 * (lower + upper)
    field = RegulationField(middle, gain=1.0, max_speed=0.5)
    energy = pvfc.suggest_energy(robot, field, samples=100).energy
    controller = pvfc.PVFC(robot, field, flywheel_inertia=FLYWHEEL_INERTIA, energy=energy, gamma=1.0)
    assert controller.gravity_compensation  # every robot here is under gravity
    q0 = middle + 0.25 * (upper - lower) * rng.uniform(-1.0, 1.0, robot.nv)
    impulse = 0.3 * np.diag(robot.mass_matrix(q0)) * rng.choice([-1.0, 1.0], robot.nv)
    return simulate(
        controller,
        q0,
        np.zeros(robot.nv),
        DURATION,
        flywheel_velocity=math.sqrt(2.0 * energy / FLYWHEEL_INERTIA),
        forces=[push(0.2, impulse, duration=0.05)],
        progress=False,
    )


def assert_energy_balance(robot: pvfc.Robot) -> None:
    result = pushed_run(robot)
    balance = result.energy - result.energy[0] - result.external_work - result.control_work
    assert abs(result.external_work[-1]) > 1e-6 * result.energy.max()  # the push did work
    np.testing.assert_allclose(balance, 0.0, rtol=0, atol=BALANCE_RTOL * result.energy.max())


def talos_left_arm() -> pvfc.Robot:
    whole = pvfc.Robot.from_example_robot_data("talos", fixed_base=True)
    others = [name for name in whole.joint_names if not name.startswith("arm_left")]
    return pvfc.Robot.from_example_robot_data("talos", fixed_base=True, locked_joints=others)


def allegro_warned() -> pvfc.Robot:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = pvfc.Robot.from_example_robot_data("allegro_right_hand", validation="warn")
    messages = [str(w.message) for w in caught if issubclass(w.category, pvfc.errors.URDFWarning)]
    # the four fingertip-side links whose moments break the triangle inequality, each named
    assert sorted(m.split(": ")[1] for m in messages) == [
        "link 'link_11.0'",
        "link 'link_15.0'",
        "link 'link_3.0'",
        "link 'link_7.0'",
    ]
    assert all("triangle inequality" in m for m in messages)
    return robot


def mjcf_arm(tmp_path) -> pvfc.Robot:
    path = tmp_path / "arm.xml"
    path.write_text(MJCF_ARM)
    return pvfc.Robot.from_mjcf(path, fixed_base=True)


def xacro_arm(tmp_path) -> pvfc.Robot:
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(XACRO_ARM)
    return pvfc.Robot.from_xacro(path, args={"length": 0.5})


ROBOTS = {
    "massless fixed frame (talos_arm)": lambda tmp_path: pvfc.Robot.from_example_robot_data("talos_arm"),
    "semidefinite link (finger_edu)": lambda tmp_path: pvfc.Robot.from_example_robot_data("finger_edu"),
    "refused, then warned (allegro_right_hand)": lambda tmp_path: allegro_warned(),
    "floating base welded (talos, left arm)": lambda tmp_path: talos_left_arm(),
    "MJCF file": mjcf_arm,
    "xacro file": xacro_arm,
}


@pytest.mark.parametrize("case", list(ROBOTS))
def test_energy_balance_holds_over_a_pushed_run(case, tmp_path):
    assert_energy_balance(ROBOTS[case](tmp_path))


def test_the_massless_frame_and_the_rod_used_to_be_refused_and_now_load():
    """talos_arm's F/T frames: mass 0.1 kg, inertia 0 on fixed joints; finger_edu: (I, I, 0), a rod."""
    arm = pvfc.Robot.from_example_robot_data("talos_arm")
    assert arm.nv == 7
    finger = pvfc.Robot.from_example_robot_data("finger_edu")
    assert finger.nv == 3
    links = {link.name: link for link in validate_urdf(finger.source).robot.links}
    rod = links["finger_lower_link"].inertial
    assert rod.mass > 0
    np.testing.assert_allclose(np.linalg.eigvalsh(rod.inertia), [0.0, 1.2e-4, 1.2e-4], rtol=0, atol=1e-15)


def test_a_physically_impossible_link_is_refused_by_default():
    with pytest.raises(pvfc.URDFError) as info:
        pvfc.Robot.from_example_robot_data("allegro_right_hand")
    message = str(info.value)
    assert "allegro_right_hand.urdf" in message
    assert "link 'link_3.0'" in message
    assert "triangle inequality" in message
    assert 'validation="warn"' in message


def test_talos_left_arm_is_talos_arms_chain():
    """Welded base, everything but the left arm locked: the 7 arm joints, in order."""
    arm = talos_left_arm()
    assert arm.joint_names == tuple(f"arm_left_{k}_joint" for k in range(1, 8))
    with pytest.raises(pvfc.URDFError, match="floating base; pass fixed_base=True"):
        pvfc.Robot.from_example_robot_data("talos")


def test_mjcf_floating_base_is_welded_at_its_pose(tmp_path):
    robot = mjcf_arm(tmp_path)
    assert robot.joint_names == ("shoulder", "elbow", "extend")
    np.testing.assert_allclose(robot.lower, [np.radians(-120), np.radians(-150), -0.05], rtol=1e-12)
    # the body's pos (0, 0, 0.5) plus the shoulder's (0, 0, 0.1): where qpos0 puts it
    np.testing.assert_allclose(robot.joint_origins(np.zeros(3))[1], [0.0, 0.0, 0.6], atol=1e-12)
    path = tmp_path / "arm.xml"
    with pytest.raises(pvfc.URDFError, match="fixed_base=True welds a floating base"):
        pvfc.Robot.from_mjcf(path)


def test_xacro_arguments_reach_the_model(tmp_path):
    short = xacro_arm(tmp_path)
    long = pvfc.Robot.from_xacro(tmp_path / "arm.urdf.xacro", args={"length": 1.0})
    q = np.zeros(2)
    # joint 2's own inertia about its axis: m L²/12 + m (L/2)² = m L²/3 with m = 0.8
    for robot, length in ((short, 0.5), (long, 1.0)):
        np.testing.assert_allclose(robot.mass_matrix(q)[1, 1], 0.8 * length**2 / 3, rtol=1e-12)
    assert "(expanded by xacro)" in short.source.name
