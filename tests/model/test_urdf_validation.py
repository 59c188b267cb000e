"""Every bad URDF raises pvfc's URDFError naming the file, the element and the value."""

from __future__ import annotations

import time

import numpy as np
import pytest

import pvfc
import pvfc.robots

SCARA = pvfc.robots.urdf_path("scara").read_text()

LINK1_INERTIA = '<inertia ixx="0.02" ixy="0" ixz="0" iyy="0.60" iyz="0" izz="0.60"/>'

BAD_CASES = {
    # name: (edited URDF text, words the message must contain)
    "malformed XML": (SCARA.replace("</robot>", ""), ["<URDF string>", "malformed XML", "line"]),
    "cylinder radius not a number": (
        SCARA.replace('<cylinder radius="0.08" length="0.30"/>', '<cylinder radius="x" length="0.30"/>'),
        ["link 'base_link'", "<cylinder>", "radius='x'"],
    ),
    "inertia without its off-diagonal entries": (  # urdfdom dropped the <inertial>: a massless link
        SCARA.replace(LINK1_INERTIA, '<inertia ixx="0.02" iyy="0.60" izz="0.60"/>'),
        ["link 'link1'", "<inertial><inertia>", "has no ixy attribute"],
    ),
    "inertial without an inertia": (
        SCARA.replace(LINK1_INERTIA, ""),
        ["link 'link1'", "<inertial>", "has no <inertia>"],
    ),
    "box without size": (
        SCARA.replace('<box size="0.40 0.08 0.06"/>', "<box/>"),
        ["<box>", "has no size attribute"],
    ),
    "colour of three numbers": (
        SCARA.replace('<color rgba="0.5 0.5 0.5 1"/>', '<color rgba="0.5 0.5 0.5"/>'),
        ["<color>", "rgba='0.5 0.5 0.5'", "4 finite numbers"],
    ),
    "a robot-level material's colour": (
        SCARA.replace("</robot>", '<material name="m"><color rgba="a b c d"/></material>\n</robot>'),
        ["material 'm'", "rgba='a b c d'"],
    ),
    "nameless robot": (
        SCARA.replace('<robot name="scara"', "<robot"),
        ["robot", "has no name attribute"],
    ),
    "joint without a parent": (
        SCARA.replace('<parent link="link1"/>', ""),
        ["joint 'joint2'", 'has no <parent link="..."/>'],
    ),
    "nameless link": (
        SCARA.replace('<link name="tool"/>', "<link/>"),
        ["link", "has no name attribute"],
    ),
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
        ["link 'link1'", "iyy=-0.6", "positive semidefinite"],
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
    "NaN in a joint origin": (
        SCARA.replace('<origin xyz="0 0 0.30" rpy="0 0 0"/>', '<origin xyz="0 nan 0.30" rpy="0 0 0"/>'),
        ["joint 'joint1' <origin>", "xyz='0 nan 0.30'", "3 finite numbers"],
    ),
    "inf in an inertial origin": (
        SCARA.replace('<origin xyz="0.25 0 0" rpy="0 0 0"/>', '<origin xyz="0.25 0 0" rpy="0 inf 0"/>'),
        ["link 'link1' <inertial><origin>", "rpy='0 inf 0'"],
    ),
    "origin with two numbers": (
        SCARA.replace('<origin xyz="0 0 0.30" rpy="0 0 0"/>', '<origin xyz="0 0.30" rpy="0 0 0"/>'),
        ["joint 'joint1' <origin>", "xyz='0 0.30'", "3 finite numbers"],
    ),
    "inf effort limit": (
        SCARA.replace('<limit effort="200"', '<limit effort="inf"'),
        ["joint 'joint1' <limit>", "effort='inf'", "a finite number"],
    ),
    # urdfdom's own words were three lines of its C++ source positions, repeated
    "limit without effort": (
        SCARA.replace('<limit effort="200" velocity="30"/>', '<limit velocity="30"/>'),
        ["joint 'joint1' <limit>", "has no effort attribute", 'effort="..." and velocity="..."'],
    ),
    "limit without velocity": (
        SCARA.replace('<limit effort="50" velocity="40"/>', '<limit effort="50"/>'),
        ["joint 'joint2' <limit>", "has no velocity attribute"],
    ),
    "NaN position limit": (
        SCARA.replace('name="joint1" type="continuous"', 'name="joint1" type="revolute"').replace(
            '<limit effort="200"', '<limit lower="nan" upper="1" effort="200"'
        ),
        ["joint 'joint1' <limit>", "lower='nan'"],
    ),
    "non-numeric mass": (
        SCARA.replace('<mass value="12.0"/>', '<mass value="twelve"/>'),
        ["link 'link1' <inertial><mass>", "value='twelve'"],
    ),
    "mimic of a missing joint": (
        SCARA.replace('<limit effort="50"', '<mimic joint="joint_one"/>\n    <limit effort="50"'),
        [
            "joint 'joint2' <mimic>",
            "joint='joint_one' names a joint that does not exist",
            'validation="warn"',
        ],
    ),
    "mimic of itself": (
        SCARA.replace('<limit effort="50"', '<mimic joint="joint2"/>\n    <limit effort="50"'),
        ["joint 'joint2' <mimic>", "names the joint itself"],
    ),
    "no moving joint": (
        SCARA.replace('type="continuous"', 'type="fixed"'),
        ["<URDF string>: robot", "has no moving joint"],
    ),
    "point mass on the joint axis": (
        SCARA.replace('<origin xyz="0.15 0 0" rpy="0 0 0"/>', '<origin xyz="0 0 0" rpy="0 0 0"/>').replace(
            '<inertia ixx="0.005" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>',
            '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>',
        ),
        ["joint 'joint2'", "M(q) is singular", "no inertia about the axis", "locked_joints=['joint2']"],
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


def test_each_link_message_names_the_file_the_element_and_the_condition(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(BAD_CASES["triangle inequality"][0])
    with pytest.raises(pvfc.URDFError) as info:
        pvfc.Robot.from_urdf(path)
    assert (info.value.source, info.value.element) == (str(path), "link 'link1'")
    assert "triangle inequality" in info.value.problem


def test_warn_loads_an_impossible_inertia_and_names_the_link_and_condition():
    text = BAD_CASES["triangle inequality"][0]
    with pytest.warns(pvfc.errors.URDFWarning) as caught:
        robot = pvfc.Robot.from_urdf(text, validation="warn")
    assert robot.nv == 2 and robot.validation == "warn"
    [warning] = caught.list
    assert warning.message.element == "link 'link1'"
    assert "triangle inequality" in warning.message.problem
    assert isinstance(warning.message, pvfc.PVFCError)  # -W error makes it one of the tree's errors


def test_warn_loads_a_dangling_mimic_which_pvfc_ignores_anyway():
    with pytest.warns(pvfc.errors.URDFWarning, match="joint 'joint2' <mimic>: joint='joint_one'"):
        robot = pvfc.Robot.from_urdf(BAD_CASES["mimic of a missing joint"][0], validation="warn")
    assert robot.joint_names == ("joint1", "joint2")


@pytest.mark.parametrize("case", ["massless moving joint", "negative mass", "NaN in a joint origin"])
def test_warn_does_not_load_what_has_no_valid_dynamics(case):
    with pytest.raises(pvfc.URDFError):
        pvfc.Robot.from_urdf(BAD_CASES[case][0], validation="warn")


def test_validation_takes_strict_or_warn():
    with pytest.raises(pvfc.InvalidParameterError, match="validation = 'lenient'"):
        pvfc.Robot.from_urdf(SCARA, validation="lenient")


POINT_MASS_AND_ROD = SCARA.replace(
    '<link name="tool"/>',
    # a point mass (no rotational inertia) on a fixed joint, merged into link2's body
    '<link name="tool"><inertial><mass value="0.5"/>'
    '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>',
).replace(
    '<inertia ixx="0.005" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>',
    '<inertia ixx="0" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>',  # a thin rod: (0, I, I)
)


def test_point_masses_and_rods_are_physical_and_load():
    robot = pvfc.Robot.from_urdf(POINT_MASS_AND_ROD)
    scara = pvfc.robots.scara()
    q = np.array([0.3, 1.1])
    # the 0.5 kg tip adds m r² to M22 (r: its distance from joint 2)
    tip = robot.frame_position(q, "tool") - robot.joint_origins(q)[2]
    added = 0.5 * float(tip[:2] @ tip[:2])
    np.testing.assert_allclose(robot.mass_matrix(q)[1, 1] - scara.mass_matrix(q)[1, 1], added, rtol=1e-12)


FLOATING = (
    '<robot name="floater"><link name="world"/>'
    '<joint name="root" type="floating"><parent link="world"/><child link="base"/>'
    '<origin xyz="0 0 1.0"/></joint>'
    '<link name="base"><inertial><mass value="5"/>'
    '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
    '<joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>'
    '<limit lower="-2" upper="2" effort="10" velocity="2"/></joint>'
    '<link name="arm"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>'
    '<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link></robot>'
)


def test_a_floating_root_joint_is_refused_or_welded():
    with pytest.raises(pvfc.URDFError, match="joint 'root'.*fixed_base=True welds a floating root joint"):
        pvfc.Robot.from_urdf(FLOATING)
    robot = pvfc.Robot.from_urdf(FLOATING, fixed_base=True)
    assert robot.joint_names == ("hinge",)
    np.testing.assert_allclose(robot.joint_origins(np.zeros(1))[1], [0.0, 0.0, 1.0], atol=1e-15)
    # the arm alone about the hinge: I_yy + m c² = 0.01 + 0.04
    np.testing.assert_allclose(robot.mass_matrix(np.zeros(1)), [[0.05]], rtol=1e-12)


# ---------------------------------------------------------------------------------- reading the file
def test_utf16_and_utf32_files_load_like_utf8(tmp_path):
    expected = pvfc.Robot.from_urdf(SCARA).mass_matrix(np.array([0.2, 0.4]))
    for encoding, data in {
        "utf-16 with BOM": SCARA.replace(
            '<?xml version="1.0"?>', '<?xml version="1.0" encoding="UTF-16"?>'
        ).encode("utf-16"),
        "utf-16-be without BOM": SCARA.encode("utf-16-be"),
        "utf-32 with BOM": SCARA.encode("utf-32"),
        "utf-8 with BOM": SCARA.encode("utf-8-sig"),
    }.items():
        path = tmp_path / "arm.urdf"
        path.write_bytes(data)
        robot = pvfc.Robot.from_urdf(path)
        np.testing.assert_allclose(robot.mass_matrix(np.array([0.2, 0.4])), expected, err_msg=encoding)


def test_a_file_not_in_utf8_is_refused_naming_the_line_unless_it_declares_its_encoding(tmp_path):
    text = SCARA.replace('<robot name="scara">', '<robot name="scara">\n  <!-- Bras articulé -->')
    line = text[: text.index("articul")].count("\n") + 1
    path = tmp_path / "latin.urdf"
    path.write_bytes(text.encode("latin-1"))
    with pytest.raises(pvfc.URDFError) as info:
        pvfc.Robot.from_urdf(path)
    assert info.value.source == str(path)
    assert info.value.element == f"line {line}"
    assert "not valid utf-8 text: byte 0xe9" in info.value.problem
    declared = text.replace('<?xml version="1.0"?>', '<?xml version="1.0" encoding="ISO-8859-1"?>')
    path.write_bytes(declared.encode("latin-1"))
    assert pvfc.Robot.from_urdf(path).nv == 2


def test_unreadable_inputs_get_a_urdf_error(tmp_path):
    with pytest.raises(pvfc.URDFError, match="is a directory"):
        pvfc.Robot.from_urdf(tmp_path)
    path = tmp_path / "binary.urdf"
    path.write_bytes(bytes(range(256)))
    with pytest.raises(pvfc.URDFError, match="binary.urdf"):
        pvfc.Robot.from_urdf(path)
    path.write_bytes(b'<?xml version="1.0" encoding="no-such-codec"?><robot/>')
    with pytest.raises(pvfc.URDFError, match="declares encoding 'no-such-codec'"):
        pvfc.Robot.from_urdf(path)


@pytest.mark.parametrize("load", [pvfc.Robot.from_urdf, pvfc.Robot.from_mjcf])
def test_a_description_that_does_not_exist_is_a_file_not_found_error_too(tmp_path, load):
    """The error tree says each error is also the matching built-in: a missing file is a FileNotFoundError."""
    missing = tmp_path / "nope.urdf"
    with pytest.raises(FileNotFoundError, match=r"nope.urdf: file: does not exist") as caught:
        load(missing)
    assert isinstance(caught.value, pvfc.URDFError) and caught.value.source == str(missing)


def test_bytes_are_read_like_a_file():
    robot = pvfc.Robot.from_urdf(SCARA.encode("utf-16"))
    assert robot.source.name == "<URDF string>" and robot.nv == 2


# ---------------------------------------------------------------------------------- hostile XML
def test_an_external_entity_is_refused_and_the_file_is_not_read(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("PLANTED-SECRET-4711")
    xxe = SCARA.replace(
        '<?xml version="1.0"?>',
        f'<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY leak SYSTEM "file://{secret}">]>',
    ).replace('<robot name="scara">', '<robot name="&leak;">')
    path = tmp_path / "xxe.urdf"
    path.write_text(xxe)
    for given in (xxe, path):
        with pytest.raises(pvfc.URDFError) as info:
            pvfc.Robot.from_urdf(given)
        assert "<!DOCTYPE>" in info.value.element
        assert "PLANTED-SECRET" not in str(info.value)


def test_an_entity_bomb_is_refused_at_once():
    entities = "".join(f'<!ENTITY e{k} "{f"&e{k - 1};" * 10}">' for k in range(1, 10))
    bomb = f'<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY e0 "lol">{entities}]><robot name="&e9;"/>'
    started = time.perf_counter()
    with pytest.raises(pvfc.URDFError, match="entities are not allowed"):
        pvfc.Robot.from_urdf(bomb)
    assert time.perf_counter() - started < 1.0


def test_deeply_nested_elements_are_refused_not_recursed():
    depth = 100_000
    nested = SCARA.replace(
        '<link name="tool"/>', '<link name="tool">' + "<a>" * depth + "</a>" * depth + "</link>"
    )
    with pytest.raises(pvfc.URDFError, match="malformed XML: Excessive depth"):
        pvfc.Robot.from_urdf(nested)
