"""MJCF: includes followed inside the file's folder, what Pinocchio would drop refused, inertias checked."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import pvfc
from pvfc.errors import URDFError, URDFWarning

BODY = (
    '<body name="{name}" pos="{x} 0 0"><joint name="{joint}" type="hinge" axis="0 0 1"/>'
    '<inertial pos="0 0 0" mass="1" diaginertia="{diag}"/>{inner}</body>'
)


def mjcf(inner="", tail="", diag="0.1 0.1 0.1"):
    body = BODY.format(name="b1", x=0, joint="j1", diag=diag, inner=inner)
    return f'<mujoco model="m"><compiler angle="radian"/><worldbody>{body}</worldbody>{tail}</mujoco>'


PART = "<mujoco>" + BODY.format(name="b2", x=1, joint="j2", diag="0.1 0.1 0.1", inner="") + "</mujoco>"


def test_an_include_is_followed_and_gives_the_same_robot(tmp_path):
    (tmp_path / "part.xml").write_text(PART)
    (tmp_path / "main.xml").write_text(mjcf('<include file="part.xml"/>'))
    included = pvfc.Robot.from_mjcf(tmp_path / "main.xml")
    inline = pvfc.Robot.from_mjcf(mjcf(BODY.format(name="b2", x=1, joint="j2", diag="0.1 0.1 0.1", inner="")))
    assert included.joint_names == ("j1", "j2") == inline.joint_names
    q = np.array([0.3, -0.2])
    np.testing.assert_allclose(included.mass_matrix(q), inline.mass_matrix(q), rtol=1e-12)


def test_includes_stay_inside_the_folder_and_end(tmp_path):
    sub = tmp_path / "sub"
    sub.mkdir()
    (tmp_path / "outside.xml").write_text(PART)
    (sub / "link.xml").symlink_to("/etc/passwd")
    (sub / "loop.xml").write_text('<mujoco><include file="loop.xml"/></mujoco>')
    (sub / "robot.xml").write_text("<robot/>")
    cases = {
        "../outside.xml": "outside the MJCF's folder",
        "/etc/passwd": "resolves to /etc/passwd, outside",
        "link.xml": "resolves to /etc/passwd, outside",
        "loop.xml": "already being included (a cycle)",
        "robot.xml": "expected <mujoco> in an included file",
        "missing.xml": "does not exist",
    }
    for spec, words in cases.items():
        path = sub / "main.xml"
        path.write_text(mjcf(f'<include file="{spec}"/>'))
        with pytest.raises(URDFError, match="include|robot.xml|missing.xml") as caught:
            pvfc.Robot.from_mjcf(path)
        assert words in str(caught.value), spec
    with pytest.raises(URDFError, match="given as text has no folder to include from"):
        pvfc.Robot.from_mjcf(mjcf('<include file="part.xml"/>'))


@pytest.mark.parametrize(
    ("inner", "tail", "words"),
    [
        (
            BODY.format(name="b2", x=1, joint="j2", diag="0.1 0.1 0.1", inner=""),
            '<equality><joint joint1="j1" joint2="j2"/></equality>',
            "<equality><joint>: is an equality constraint",
        ),
        (
            "",
            '<tendon><fixed name="t"><joint joint="j1" coef="1"/></fixed></tendon>',
            "<tendon><fixed name='t'>: is a tendon",
        ),
    ],
)
def test_couplings_are_refused_or_loaded_with_a_warning(inner, tail, words):
    text = mjcf(inner, tail)
    with pytest.raises(URDFError, match='validation="warn" loads it') as caught:
        pvfc.Robot.from_mjcf(text)
    assert words in str(caught.value)
    with pytest.warns(URDFWarning) as record:
        robot = pvfc.Robot.from_mjcf(text, validation="warn")
    assert any(words in str(w.message) for w in record) and robot.nv >= 1


@pytest.mark.parametrize("tag", ["frame", "replicate", "composite", "flexcomp", "attach"])
def test_structure_pinocchio_would_drop_is_refused_whatever_the_validation(tag):
    text = mjcf(f'<{tag}><body name="hidden"/></{tag}>')
    for validation in ("strict", "warn"):
        with pytest.raises(URDFError, match=f"<{tag}> is not supported"):
            pvfc.Robot.from_mjcf(text, validation=validation)


def test_ball_and_inner_free_joints_are_refused():
    ball = mjcf(
        '<body name="b2"><joint name="j2" type="ball"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body>'
    )
    with pytest.raises(URDFError, match="joint 'j2': Pinocchio type JointModelSpherical"):
        pvfc.Robot.from_mjcf(ball)
    free = mjcf(
        '<body name="b2"><freejoint name="f"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body>'
    )
    with pytest.raises(URDFError, match="JointModelFreeFlyer"):
        pvfc.Robot.from_mjcf(free, fixed_base=True)


@pytest.mark.parametrize(
    ("attribute", "words"),
    [
        ('diaginertia="-1 1 1"', "one of them negative"),
        ('diaginertia="1 1 5"', "break the triangle inequality"),
        ('fullinertia="1 1 1 2 0 0"', "one of them negative"),
    ],
)
def test_impossible_inertias_are_refused_as_in_urdf(attribute, words):
    text = mjcf().replace('diaginertia="0.1 0.1 0.1"', attribute)
    with pytest.raises(URDFError, match=r"body 'b1' <inertial>") as caught:
        pvfc.Robot.from_mjcf(text)
    assert words in str(caught.value)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        pvfc.Robot.from_mjcf(text, validation="warn")
    assert len([w for w in record if words in str(w.message)]) == 1  # once, not again for the body


def test_huge_inertia_and_zero_width_slide_are_refused():
    with pytest.raises(URDFError, match=r"body 'b1' <inertial>: .*beyond 1e\+30"):
        pvfc.Robot.from_mjcf(mjcf(diag="1e308 1e308 1e308"))
    slide = mjcf(
        '<body name="b2"><joint name="s" type="slide" axis="1 0 0" range="0.2 0.2"/>'
        '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body>'
    )
    with pytest.raises(URDFError, match=r"<joint name='s'>: range = '0.2 0.2' has zero width"):
        pvfc.Robot.from_mjcf(slide)


def test_asset_files_stay_inside_the_folder(tmp_path):
    cases = {
        '<compiler meshdir="/etc"/><asset><mesh name="m" file="passwd"/></asset>': "resolves to /etc/passwd",
        '<compiler assetdir=".."/><asset><mesh name="m" file="x.stl"/></asset>': "outside the MJCF's folder",
        '<asset><mesh name="m" file="../x.stl"/></asset>': "outside the MJCF's folder",
        '<asset><texture name="t" type="cube" fileup="/etc/passwd"/></asset>': "fileup='/etc/passwd'",
        '<asset><hfield name="h" file="/etc/passwd"/></asset>': "<hfield name='h'>",
    }
    for tail, words in cases.items():
        path = tmp_path / "arm.xml"
        path.write_text(mjcf(tail=tail))
        with pytest.raises(URDFError, match="asset files must stay inside it") as caught:
            pvfc.Robot.from_mjcf(path)
        assert words in str(caught.value)
    (tmp_path / "meshes").mkdir()
    path.write_text(mjcf(tail='<compiler meshdir="meshes"/><asset><mesh name="m" file="part.stl"/></asset>'))
    assert pvfc.Robot.from_mjcf(path).nv == 1  # inside: fine (Pinocchio's model does not read meshes)
    with pytest.raises(URDFError, match="given as text may not name files"):
        pvfc.Robot.from_mjcf(mjcf(tail='<asset><mesh name="m" file="../../x.stl"/></asset>'))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            mjcf().replace('axis="0 0 1"/>', 'axis="0 0 1" range="2 -2"/>'),
            r"range = '2 -2' has lower > upper",
        ),
        (
            mjcf('<geom type="sphere" size="0.1" mass="nan"/>'),
            r"<geom>: mass='nan'; expected a finite number",
        ),
        (
            mjcf('<geom type="sphere" size="0.1" density="-5"/>'),
            r"<geom>: density = '-5'; expected a number ≥ 0",
        ),
        (
            '<mujoco model="m"><asset><mesh name="m" vertex="0 0 0 1 0 0 0 1 0 0 0 1"/></asset><worldbody>'
            '<body name="b1"><joint name="j1" type="hinge" axis="0 0 1"/><geom type="mesh" mesh="m" mass="0.1"/>'
            "</body></worldbody></mujoco>",
            r"is a mesh giving body 'b1' its inertia \(the body has no <inertial>\)",
        ),
    ],
    ids=["inverted range", "NaN mass", "negative density", "a mesh's inertia"],
)
def test_what_would_load_as_another_robot_is_refused(text, match):
    """Each once loaded silently: an upper limit below the lower, a made-up mass, a mesh body of 1 kg for 0.1."""
    with pytest.raises(URDFError, match=match):
        pvfc.Robot.from_mjcf(text)
