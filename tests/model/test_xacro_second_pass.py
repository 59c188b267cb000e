"""A second, adversarial pass over the xacro sandbox: values that grow when walked, functions and iterators as data, work in all, copied nodes, and every file opened."""

from __future__ import annotations

import builtins
import os
import time

import pytest

import pvfc
from pvfc.errors import UnsafeDescriptionError, URDFError
from pvfc.model import xacro_sandbox

pytest.importorskip("xacro")

ROBOT = """<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r">{body}
<link name="base"/><link name="{name}"><inertial><mass value="1"/>
<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
<joint name="j1" type="revolute"><parent link="base"/><child link="{name}"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""


def write(folder, name="l1", body="", file="robot.urdf.xacro"):
    path = folder / file
    path.write_text(ROBOT.format(body=body, name=name))
    return path


def child_link(robot: pvfc.Robot) -> str:
    return [frame.name for frame in robot.model.frames][3]


@pytest.mark.parametrize(
    "expression",
    [
        "${len(str([[1] * 999999] * 999999))}",  # a cheap list whose text is 10^12 characters
        "${[[1] * 999999] * 999999 == [[1] * 999999] * 999999}",  # a comparison walking 10^12 items
        "${len(sum([[1] * 999999] * 999999, []))}",
        "${len(list(map(str, [[[1] * 999999] * 999999])))}",  # str reached through map
        "${len(list(zip(range(999999), range(999999))))}",
        "${','.join([[[1] * 999999] * 999999])}",
        "${'%s' % ([[1] * 999999] * 999999,)}",
        "${[[1] * 999999] * 999999 in [[1] * 2]}",
    ],
)
def test_values_that_grow_when_walked_are_bounded(tmp_path, expression):
    path = write(tmp_path, expression)
    start = time.perf_counter()
    with pytest.raises(URDFError, match="items") as caught:
        pvfc.Robot.from_xacro(path)
    assert str(path) in str(caught.value)
    assert time.perf_counter() - start < 20.0


@pytest.mark.parametrize(
    ("expression", "what"),
    [
        ("${str(len)}", "builtin_function_or_method used as data"),
        ("${str(str)}", "type used as data"),
        ("${reversed([1])}", "list_reverseiterator used as data"),
        ("${map(str, [1])}", "map used as data"),
        ("${'%s' % (reversed([1]),)}", "list_reverseiterator used as data"),
        ("${[len]}", "builtin_function_or_method used as data"),
        ("${len}", "builtin_function_or_method used as data"),
        ("${'{0.__class__}'.format(1)}", "is not a valid expression"),  # xacro ends ${ at the first }
        ("${'x'.format(1)}", "the method call .format()"),
        ("${'x'.__class__}", "the attribute '__class__'"),
        ("${python.list.__class__}", "the attribute '__class__'"),
        ("${xacro.tokenize}", "of xacro's functions only xacro.arg"),
    ],
)
def test_no_python_object_reaches_the_robot(tmp_path, expression, what):
    """A function or an iterator as a name would write Python's text of it, a memory address among others."""
    path = write(tmp_path, expression)
    with pytest.raises(URDFError) as caught:
        pvfc.Robot.from_xacro(path)
    assert what in str(caught.value)
    assert " at 0x" not in str(caught.value)


@pytest.mark.parametrize(
    ("expression", "name"),
    [
        ("l${' '.join(map(str, [1, 2]))}", "l1 2"),
        ("l${sorted(['bb', 'a'], key=len)[0]}", "la"),
        ("l${max(['bb', 'a'], key=len)}", "lbb"),
        ("l${list(enumerate('a'))[0][0]}", "l0"),
        ("l${len(str([[1] * 10] * 10))}", "l320"),
        ("l${[1, 2] == [1, 2]}", "lTrue"),
        ("l${'%s-%d' % ('a', 3)}", "la-3"),
    ],
)
def test_ordinary_uses_of_those_functions_still_expand(tmp_path, expression, name):
    assert child_link(pvfc.Robot.from_xacro(write(tmp_path, expression))) == name


def test_the_work_of_all_expressions_together_is_bounded(tmp_path, monkeypatch):
    """Each expression is small, but a macro calls it thousands of times: the expansion's budget ends it."""
    monkeypatch.setattr(xacro_sandbox, "MAX_WORK", 5_000_000)
    doublings = "".join(
        f'<xacro:macro name="n{i}"><xacro:n{i - 1}/><xacro:n{i - 1}/></xacro:macro>' for i in range(1, 13)
    ).replace("<xacro:n0/><xacro:n0/>", "<xacro:m/><xacro:m/>")
    body = (
        '<xacro:property name="s" value="${\'a\' * 300000}"/>'
        '<xacro:macro name="m"><xacro:property name="t" value="${len(s + s)}" lazy_eval="false"/></xacro:macro>'
        + doublings
        + "<xacro:n12/>"
    )
    with pytest.raises(URDFError, match="more than 5000000 items in all"):
        pvfc.Robot.from_xacro(write(tmp_path, body=body))


def test_copied_nodes_are_bounded_and_elements_are_not_macro_calls(tmp_path):
    wide = '<xacro:macro name="m">' + "<a/>" * 5000 + "</xacro:macro>" + "<xacro:m/>" * 10
    start = time.perf_counter()
    with pytest.raises(URDFError, match="copy more than 20000 XML nodes"):
        pvfc.Robot.from_xacro(write(tmp_path, body=wide))
    assert time.perf_counter() - start < 30.0
    # 25 000 ordinary elements are not 25 000 macro calls (the first pass counted every element)
    plain = "<xacro:property name='p' value='1'/>" * 25000
    assert child_link(pvfc.Robot.from_xacro(write(tmp_path, body=plain, file="plain.urdf.xacro"))) == "l1"


def test_include_by_url_or_symlink_out_is_refused_and_opens_nothing_outside(tmp_path, monkeypatch):
    """Every path the loader opens, recorded in-process: none outside the xacro's folder."""
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.xacro").write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><link name="s"/></robot>'
    )
    folder = tmp_path / "robot"
    folder.mkdir()
    os.symlink(outside / "secret.xacro", folder / "part.xacro")
    os.symlink(outside, folder / "linked")
    (folder / "doctype.xacro").write_text('<!DOCTYPE r [<!ENTITY e SYSTEM "/etc/passwd">]><robot>&e;</robot>')
    opened: list[str] = []
    real_open, real_os_open = builtins.open, os.open

    def record_open(file, *args, **kwargs):
        opened.append(
            os.path.realpath(os.fspath(file)) if isinstance(file, (str, os.PathLike)) else repr(file)
        )
        return real_open(file, *args, **kwargs)

    def record_os_open(path, *args, **kwargs):
        opened.append(os.path.realpath(os.fspath(path)))
        return real_os_open(path, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", record_open)
    monkeypatch.setattr(os, "open", record_os_open)
    cases = {
        '<xacro:include filename="part.xacro"/>': UnsafeDescriptionError,
        '<xacro:include filename="linked/secret.xacro"/>': UnsafeDescriptionError,
        '<xacro:include filename="$(dirname)/linked/secret.xacro"/>': UnsafeDescriptionError,
        '<xacro:include filename="file:///etc/passwd"/>': URDFError,
        '<xacro:include filename="http://127.0.0.1:9/x.xacro"/>': URDFError,
        '<xacro:include filename="/etc/host*"/>': UnsafeDescriptionError,
        '<xacro:include filename="doctype.xacro"/>': URDFError,
    }
    for number, (body, error) in enumerate(cases.items()):
        with pytest.raises(error):
            pvfc.Robot.from_xacro(write(folder, body=body, file=f"r{number}.urdf.xacro"))
    allowed = os.path.realpath(folder)
    outside_opened = [p for p in opened if not p.startswith(allowed + os.sep) and "site-packages" not in p]
    assert not [p for p in outside_opened if p.startswith(("/etc", str(outside)))], outside_opened
