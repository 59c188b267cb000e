"""Description edges as an attacker would try them: odd files, odd text, odd numbers, NaN inputs."""

from __future__ import annotations

import os
import socket

import numpy as np
import pytest

import pvfc
from pvfc.errors import NonFiniteError, URDFError
from pvfc.model.description_text import MAX_DESCRIPTION_BYTES, MAX_JOINTS

URDF = """<robot name="r"><link name="base"/>
<link name="l1"><inertial><mass value="1"/><inertia ixx="{i}" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
<joint name="j1" type="{kind}"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
<limit {limits} effort="1" velocity="1"/></joint></robot>"""


def urdf(i="0.1", kind="revolute", limits='lower="-1" upper="1"'):
    return URDF.format(i=i, kind=kind, limits=limits)


XACRO = '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r"/>'
MJCF = '<mujoco model="m"><worldbody/></mujoco>'
LOADERS = {
    "URDF": pvfc.Robot.from_urdf,
    "xacro": pvfc.Robot.from_xacro,
    "MJCF": pvfc.Robot.from_mjcf,
}


@pytest.fixture
def odd_paths(tmp_path):
    fifo = tmp_path / "fifo.urdf"
    os.mkfifo(fifo)
    sock_path = tmp_path / "s.urdf"
    server = socket.socket(socket.AF_UNIX)
    server.bind(str(sock_path))
    big = tmp_path / "big.urdf"
    with open(big, "wb") as stream:
        stream.truncate(MAX_DESCRIPTION_BYTES + 1)  # sparse: no disk used
    yield {
        "/dev/zero": "is not a regular file (a device)",
        str(fifo): "is not a regular file (a FIFO)",
        str(sock_path): "is not a regular file (a socket)",
        str(tmp_path): "is a directory",
        str(big): f"is {MAX_DESCRIPTION_BYTES + 1} bytes",
    }
    server.close()


@pytest.mark.parametrize("kind", LOADERS)
def test_a_path_that_is_not_a_regular_file_is_refused_before_it_is_read(kind, odd_paths):
    pytest.importorskip("xacro") if kind == "xacro" else None
    for path, words in odd_paths.items():
        with pytest.raises(URDFError) as caught:
            LOADERS[kind](path)
        assert os.path.normpath(path) in str(caught.value) and words in str(caught.value), path


@pytest.mark.parametrize("kind", LOADERS)
def test_empty_undecodable_and_foreign_text_is_refused_naming_the_file(kind, tmp_path):
    pytest.importorskip("xacro") if kind == "xacro" else None
    cases = {
        b"": "is empty",
        b"  \n\t": "is empty",
        b"<robot name='\xff\xfe\xfa'/>": "is not valid utf-8 text",
        b"<html><body/></html>": "root element <html>",
        b"not xml at all": "malformed XML",
    }
    for data, words in cases.items():
        path = tmp_path / f"d.{kind}"
        path.write_bytes(data)
        with pytest.raises(URDFError) as caught:
            LOADERS[kind](path)
        assert str(path) in str(caught.value) and words in str(caught.value), data


@pytest.mark.parametrize("kind", LOADERS)
def test_arguments_that_are_neither_path_nor_text_are_refused(kind):
    pytest.importorskip("xacro") if kind == "xacro" else None
    for value, words in (
        (5, "is a int"),
        (None, "is a NoneType"),
        (["a.urdf"], "is a list"),
        ("robot\x00.urdf", "NUL"),
        ("", "empty path"),
        ("x" * 5000, "cannot be opened"),
    ):
        with pytest.raises(URDFError) as caught:
            LOADERS[kind](value)
        assert words in str(caught.value), value


@pytest.mark.parametrize("kind", LOADERS)
def test_dtds_are_refused_on_every_path(kind, tmp_path):
    pytest.importorskip("xacro") if kind == "xacro" else None
    root = {"URDF": "robot", "xacro": "robot", "MJCF": "mujoco"}[kind]
    text = f'<!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]><{root} name="&x;"/>'
    path = tmp_path / "dtd.xml"
    path.write_text(text)
    for given in (text, path):
        with pytest.raises(URDFError, match=r"<!DOCTYPE>: document type declarations"):
            LOADERS[kind](given)


def test_an_entity_inside_an_included_xacro_is_refused(tmp_path):
    pytest.importorskip("xacro")
    (tmp_path / "part.xacro").write_text(
        '<!DOCTYPE r [<!ENTITY x "y">]><robot xmlns:xacro="http://www.ros.org/wiki/xacro"/>'
    )
    path = tmp_path / "main.urdf.xacro"
    path.write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r"><xacro:include filename="part.xacro"/></robot>'
    )
    with pytest.raises(URDFError, match=r"part.xacro: line 1 <!DOCTYPE>"):
        pvfc.Robot.from_xacro(path)


def test_a_symlink_to_a_system_file_reads_as_what_it_is(tmp_path):
    link = tmp_path / "robot.urdf"
    link.symlink_to("/etc/passwd")
    with pytest.raises(URDFError, match=r"robot.urdf: line 1: malformed XML") as caught:
        pvfc.Robot.from_urdf(link)
    assert "root:" not in str(caught.value)  # no line of the file in the message


def test_a_string_and_a_path_give_the_same_robot(tmp_path):
    path = tmp_path / "r.urdf"
    path.write_text(urdf())
    for given in (urdf(), urdf().encode(), bytearray(urdf().encode()), path, str(path)):
        assert pvfc.Robot.from_urdf(given).joint_names == ("j1",)


def test_too_many_joints_are_refused_before_pinocchio_builds_them():
    links = "".join(f'<link name="l{k}"/>' for k in range(MAX_JOINTS + 2))
    joints = "".join(
        f'<joint name="j{k}" type="fixed"><parent link="l{k}"/><child link="l{k + 1}"/></joint>'
        for k in range(MAX_JOINTS + 1)
    )
    with pytest.raises(URDFError, match=f"declares {MAX_JOINTS + 1} joints; pvfc loads at most {MAX_JOINTS}"):
        pvfc.Robot.from_urdf(f'<robot name="r">{links}{joints}</robot>')
    nested = "".join('<body><joint type="hinge"/>' for _ in range(300)) + "</body>" * 300
    with pytest.raises(URDFError, match="malformed XML|nest"):
        pvfc.Robot.from_mjcf(f"<mujoco><worldbody>{nested}</worldbody></mujoco>")


def test_an_inertia_of_1e308_is_a_urdf_error():
    with pytest.raises(URDFError, match=r"link 'l1': mass = 1 kg, largest rotational inertia entry 1e\+308"):
        pvfc.Robot.from_urdf(urdf(i="1e308"))


@pytest.mark.parametrize(
    ("kind", "limits"),
    [
        ("prismatic", 'lower="0.1" upper="0.1"'),
        ("prismatic", 'lower="0" upper="0"'),
        ("prismatic", ""),
        ("revolute", 'lower="0.5" upper="0.5"'),
    ],
)
def test_a_joint_of_zero_range_is_refused_naming_it(kind, limits):
    with pytest.raises(
        URDFError, match=rf"joint 'j1' <limit>: lower = upper = .*a {kind} joint of zero range"
    ):
        pvfc.Robot.from_urdf(urdf(kind=kind, limits=limits))


def test_a_revolute_joint_with_the_unset_zero_range_still_loads():
    robot = pvfc.Robot.from_urdf(urdf(limits='lower="0" upper="0"'))  # the double pendulum's way
    lower, upper = robot.sampling_box()
    assert lower[0] == -np.pi and upper[0] == np.pi


def test_double_pendulum_of_example_robot_data_still_loads():
    pytest.importorskip("example_robot_data")
    assert pvfc.Robot.from_example_robot_data("double_pendulum").nv == 2


@pytest.mark.parametrize(
    "call",
    [
        lambda r, q: r.mass_matrix(q),
        lambda r, q: r.coriolis_matrix(q, np.zeros(2)),
        lambda r, q: r.coriolis_matrix(np.zeros(2), q),
        lambda r, q: r.coriolis_vector(q, np.zeros(2)),
        lambda r, q: r.christoffel_product(q, np.zeros(2), np.zeros(2)),
        lambda r, q: r.gravity(q),
        lambda r, q: r.kinetic_energy(q, np.zeros(2)),
        lambda r, q: r.forward_dynamics(q, np.zeros(2), np.zeros(2)),
        lambda r, q: r.inverse_dynamics(q, np.zeros(2), np.zeros(2)),
        lambda r, q: r.joint_origins(q),
        lambda r, q: r.frame_position(q, "tool"),
        lambda r, q: r.frame_pose(q, "tool"),
        lambda r, q: r.frame_jacobian(q, "tool"),
        lambda r, q: r.integrate(q, np.zeros(2)),
    ],
)
def test_dynamics_with_a_nan_in_q_is_a_non_finite_error(call):
    robot = pvfc.robots.scara()
    for bad in (np.array([np.nan, 0.0]), np.array([0.0, np.inf]), [0.0, float("nan")]):
        with pytest.raises(NonFiniteError, match=r"non-finite entries"):
            call(robot, bad)
    with pytest.raises(pvfc.errors.DimensionError):
        call(robot, np.zeros(3))


def test_integrate_and_frames_refuse_bad_scalars():
    robot = pvfc.robots.scara()
    with pytest.raises(pvfc.errors.InvalidParameterError, match="dt = nan"):
        robot.integrate(np.zeros(2), np.zeros(2), dt=float("nan"))
    with pytest.raises(pvfc.errors.InvalidParameterError, match="has no frame 5"):
        robot.frame_position(np.zeros(2), 5)


# ---------------------------------------------------------------------------------------- second pass
_TWO_LINKS = """<robot name="r"><link name="base"/><link name="{name}"><inertial><mass value="{mass}"/>
<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j" type="revolute"><parent link="base"/><child link="{name}"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""


@pytest.mark.parametrize("mass", ["1_000", "\u0661", "0x10", "1e999", "nan", "1,5", "1.0f"])
def test_numbers_the_cpp_parsers_read_otherwise_are_refused(mass):
    """Python's float() takes "1_000" and an Arabic-Indic digit; urdfdom reads them as a mass of 0."""
    with pytest.raises(pvfc.errors.URDFError, match=r"<mass>: value=.*expected a finite number"):
        pvfc.Robot.from_urdf(_TWO_LINKS.format(name="l", mass=mass))


def test_plain_numbers_still_load():
    robot = pvfc.Robot.from_urdf(_TWO_LINKS.format(name="l", mass="+1.5e0"))
    assert robot.model.inertias[1].mass == 1.5


@pytest.mark.parametrize("name", ["a&#10;b", "a&#9;b", "a&#13;b", "a&#127;b"])
def test_names_with_control_characters_are_refused(name):
    with pytest.raises(pvfc.errors.URDFError, match="control character"):
        pvfc.Robot.from_urdf(_TWO_LINKS.format(name=name, mass="1"))
    mjcf = (
        f'<mujoco><worldbody><body name="{name}"><joint name="j" type="hinge"/>'
        '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody></mujoco>'
    )
    with pytest.raises(pvfc.errors.URDFError, match="control character"):
        pvfc.Robot.from_mjcf(mjcf)
