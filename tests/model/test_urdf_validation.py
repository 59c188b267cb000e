"""Every bad URDF raises pvfc's URDFError naming the file, the element and the value."""

from __future__ import annotations

import pytest

import pvfc
import pvfc.robots

SCARA = pvfc.robots.urdf_path("scara").read_text()

LINK1_INERTIA = '<inertia ixx="0.02" ixy="0" ixz="0" iyy="0.60" iyz="0" izz="0.60"/>'

BAD_CASES = {
    # name: (edited URDF text, words the message must contain)
    "malformed XML": (SCARA.replace("</robot>", ""), ["<URDF string>", "malformed XML", "line"]),
    "missing link": (
        SCARA.replace('<child link="link2"/>', '<child link="link_two"/>'),
        ["joint 'joint2'", "child link 'link_two' is not declared"],
    ),
    "floating joint": (
        SCARA.replace('name="joint1" type="continuous"', 'name="joint1" type="floating"'),
        ["joint 'joint1'", "'floating' is not supported"],
    ),
    "planar joint": (
        SCARA.replace('name="joint2" type="continuous"', 'name="joint2" type="planar"'),
        ["joint 'joint2'", "'planar' is not supported"],
    ),
    "spherical joint": (
        SCARA.replace('name="joint2" type="continuous"', 'name="joint2" type="spherical"'),
        ["joint 'joint2'", "unknown type 'spherical'"],
    ),
    "negative mass": (
        SCARA.replace('<mass value="12.0"/>', '<mass value="-12.0"/>'),
        ["link 'link1'", "mass = -12.0", "mass > 0"],
    ),
    "zero mass with inertia": (
        SCARA.replace('<mass value="3.0"/>', '<mass value="0"/>'),
        ["link 'link2'", "mass = 0.0"],
    ),
    "indefinite inertia": (
        SCARA.replace(LINK1_INERTIA, '<inertia ixx="0.02" ixy="0" ixz="0" iyy="-0.60" iyz="0" izz="0.60"/>'),
        ["link 'link1'", "iyy=-0.6", "positive definite"],
    ),
    "triangle inequality": (
        SCARA.replace(LINK1_INERTIA, '<inertia ixx="0.02" ixy="0" ixz="0" iyy="0.10" iyz="0" izz="0.60"/>'),
        ["link 'link1'", "triangle inequality", "izz=0.6"],
    ),
    "zero axis": (
        SCARA.replace(
            '<axis xyz="0 0 1"/>\n    <limit effort="50"', '<axis xyz="0 0 0"/>\n    <limit effort="50"'
        ),
        ["joint 'joint2'", "axis [0.0, 0.0, 0.0] is zero"],
    ),
    "two roots": (
        SCARA.replace('<link name="tool"/>', '<link name="tool"/>\n  <link name="stray"/>'),
        ["2 root links", "stray"],
    ),
    "duplicate link": (
        SCARA.replace('<link name="tool"/>', '<link name="tool"/><link name="tool"/>'),
        ["link 'tool'", "declared twice"],
    ),
    "not a robot": ("<robt></robt>", ["<robt>", "expected <robot>"]),
    "limits reversed": (
        SCARA.replace('name="joint1" type="continuous"', 'name="joint1" type="revolute"').replace(
            '<limit effort="200"', '<limit lower="1" upper="-1" effort="200"'
        ),
        ["joint 'joint1'", "lower = 1.0 > upper = -1.0"],
    ),
    "massless moving joint": (
        SCARA.replace(
            SCARA[SCARA.index('<link name="link2">') : SCARA.index('<joint name="tool_joint"')],
            '<link name="link2"/>\n',
        ),
        ["joint 'joint2'", "M(q) is singular", "moves no mass"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_urdf_raises_a_message_that_names_the_problem(case):
    text, words = BAD_CASES[case]
    with pytest.raises(pvfc.URDFError) as info:
        pvfc.Robot.from_urdf(text)
    message = str(info.value)
    for word in words:
        assert word in message, f"{case}: {word!r} not in {message!r}"


def test_bad_file_is_named_in_the_message(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(SCARA.replace('<mass value="12.0"/>', '<mass value="-1"/>'))
    with pytest.raises(pvfc.URDFError, match=f"{path}: link 'link1': mass = -1.0"):
        pvfc.Robot.from_urdf(path)
    with pytest.raises(pvfc.URDFError, match="does not exist"):
        pvfc.Robot.from_urdf(tmp_path / "missing.urdf")


def test_massless_frames_are_accepted():
    text = SCARA.replace(
        '<link name="tool"/>',
        '<link name="tool"><inertial><mass value="0"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>',
    )
    assert pvfc.Robot.from_urdf(text).nv == 2
