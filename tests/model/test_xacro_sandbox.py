"""An untrusted xacro is data: no Python, no environment, no file outside its folders (Robot.from_xacro)."""

from __future__ import annotations

import os
import threading

import pytest
from description_texts import XACRO_ARM

import pvfc
from pvfc.errors import InvalidParameterError, UnsafeDescriptionError, URDFError
from pvfc.model.loaders import expand_xacro

pytest.importorskip("xacro")

ROBOT = """<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r">{body}
<link name="base"/><link name="l1"><inertial><mass value="1"/>
<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""


def write(folder, body, name="robot.urdf.xacro"):
    path = folder / name
    path.write_text(ROBOT.format(body=body))
    return path


@pytest.mark.parametrize(
    ("body", "construct"),
    [
        ("<link name=\"${xacro.load_yaml('/etc/passwd')}\"/>", "xacro.load_yaml()"),
        ("<link name=\"${load_yaml('/etc/passwd')}\"/>", "load_yaml()"),
        ('<link name="$(env HOME)"/>', "$(env ...) reads an environment variable"),
        ('<link name="$(optenv HOME nobody)"/>', "$(optenv ...) reads an environment variable"),
        ('<link name="$(eval 1 + 1)"/>', "$(eval ...) evaluates Python"),
        ('<link name="$(cwd)"/>', "$(cwd ...) reads the working folder"),
        ('<link name="${().__class__.__base__.__subclasses__()}"/>', "the attribute '__base__'"),
        ('<link name="${(1).real}"/>', "the attribute access .real"),
        ('<link name="${(lambda: 1)()}"/>', "a lambda"),
        ('<link name="${[x for x in [1, 2]]}"/>', "a comprehension"),
        ("<link name=\"${f'a'}\"/>", "an f-string"),
        ("<link name=\"${str.upper('a')}\"/>", "the method call .upper() on a type"),
        ("<link name=\"${'%999999999d' % 1}\"/>", "a %-format with a width"),
    ],
)
def test_untrusted_constructs_are_refused_by_name(tmp_path, body, construct):
    path = write(tmp_path, body)
    with pytest.raises(UnsafeDescriptionError) as caught:
        pvfc.Robot.from_xacro(path)
    message = str(caught.value)
    assert str(path) in message and construct in message and "trusted=True" in message


def test_load_yaml_reads_no_file_and_names_it(tmp_path, monkeypatch):
    secret = tmp_path / "secret.yaml"
    secret.write_text("key: value\n")
    opened = []
    real_open = open

    def spy(file, *args, **kwargs):
        opened.append(os.fspath(file))
        return real_open(file, *args, **kwargs)

    path = write(tmp_path, f"<link name=\"${{xacro.load_yaml('{secret}')['key']}}\"/>")
    monkeypatch.setattr("builtins.open", spy)
    with pytest.raises(UnsafeDescriptionError, match=r"xacro\.load_yaml\('.*secret\.yaml'\)"):
        pvfc.Robot.from_xacro(path)
    assert str(secret) not in opened


def test_import_of_os_runs_nothing(tmp_path):
    marker = tmp_path / "X"
    path = write(tmp_path, f"<link name=\"${{__import__('os').system('touch {marker}')}}\"/>")
    with pytest.raises(UnsafeDescriptionError, match="__import__"):
        pvfc.Robot.from_xacro(path)
    assert not marker.exists()
    # the object-graph route, through a property evaluated lazily
    body = (
        '<xacro:property name="p" value="${[c for c in ().__class__.__base__.__subclasses__()]}"/>'
        '<link name="${p}"/>'
    )
    with pytest.raises(UnsafeDescriptionError):
        pvfc.Robot.from_xacro(write(tmp_path, body, "graph.urdf.xacro"))
    assert not marker.exists()


def test_trusted_runs_the_file_as_xacro_does(tmp_path, monkeypatch):
    monkeypatch.setenv("PVFC_PROBE", "from_env")
    path = write(
        tmp_path,
        '<link name="$(env PVFC_PROBE)"/><joint name="e" type="fixed"><parent link="l1"/><child link="$(env PVFC_PROBE)"/></joint>',
    )
    robot = pvfc.Robot.from_xacro(path, trusted=True)
    assert robot.model.existFrame("from_env")
    with pytest.raises(UnsafeDescriptionError):
        pvfc.Robot.from_xacro(path)
    with pytest.raises(InvalidParameterError, match="trusted"):
        pvfc.Robot.from_xacro(path, trusted="yes")


def test_includes_stay_inside_the_folder(tmp_path):
    sub = tmp_path / "sub"
    sub.mkdir()
    (tmp_path / "outside.xacro").write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><link name="evil"/></robot>'
    )
    (sub / "link.xacro").symlink_to("/etc/passwd")
    for spec, real in (
        ("/etc/passwd", "/etc/passwd"),
        ("../outside.xacro", str(tmp_path / "outside.xacro")),
        ("link.xacro", "/etc/passwd"),
        ("../sub/../outside.xacro", str(tmp_path / "outside.xacro")),
    ):
        path = write(sub, f'<xacro:include filename="{spec}"/>')
        with pytest.raises(UnsafeDescriptionError, match=f"includes {real}, outside") as caught:
            pvfc.Robot.from_xacro(path)
        assert "<xacro:include" in str(caught.value)
    # optional="true" does not make a refused include silent
    path = write(sub, '<xacro:include filename="/etc/hostname" optional="true"/>')
    with pytest.raises(UnsafeDescriptionError):
        pvfc.Robot.from_xacro(path)


def test_a_ros_package_parent_and_package_dirs_are_allowed(tmp_path):
    package = tmp_path / "arm_description"
    (package / "urdf").mkdir(parents=True)
    (package / "macros").mkdir()
    (package / "macros" / "m.xacro").write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:property name="w" value="2"/></robot>'
    )
    body = '<xacro:include filename="../macros/m.xacro"/><link name="w${w}"/><joint name="f" type="fixed"><parent link="l1"/><child link="w${w}"/></joint>'
    path = write(package / "urdf", body)
    with pytest.raises(UnsafeDescriptionError, match="outside"):
        pvfc.Robot.from_xacro(path)  # not a ROS package yet: its parent is not trusted
    (package / "package.xml").write_text("<package/>")
    assert pvfc.Robot.from_xacro(path).model.existFrame("w2")
    # $(find pkg) of a package outside the allowed folders is refused; package_dirs= allows it
    other = tmp_path / "other_pkg"
    other.mkdir()
    (other / "m.xacro").write_text((package / "macros" / "m.xacro").read_text())
    body = body.replace("../macros/m.xacro", "$(find other_pkg)/m.xacro")
    path = write(package / "urdf", body, "find.urdf.xacro")
    with pytest.raises(UnsafeDescriptionError, match="package 'other_pkg' resolves to .*outside"):
        pvfc.Robot.from_xacro(path)
    assert pvfc.Robot.from_xacro(path, package_dirs=[str(tmp_path)]).model.existFrame("w2")
    with pytest.raises(UnsafeDescriptionError, match="not a package name"):
        pvfc.Robot.from_xacro(write(package / "urdf", '<link name="$(find ..)"/>', "dots.urdf.xacro"))


def test_self_include_and_runaway_macros_end_in_an_error(tmp_path):
    path = tmp_path / "loop.urdf.xacro"
    path.write_text(ROBOT.format(body='<xacro:include filename="loop.urdf.xacro"/>'))
    with pytest.raises(URDFError, match="already being included"):
        pvfc.Robot.from_xacro(path)
    body = '<xacro:macro name="m"><xacro:m/></xacro:macro><xacro:m/>'
    with pytest.raises(URDFError, match="nest deeper|macro calls"):
        pvfc.Robot.from_xacro(write(tmp_path, body, "recursive.urdf.xacro"))
    doubling = (
        "".join(
            f'<xacro:macro name="m{k}"><xacro:m{k + 1}/><xacro:m{k + 1}/></xacro:macro>' for k in range(30)
        )
        + '<xacro:macro name="m30"><a/></xacro:macro><xacro:m0/>'
    )
    with pytest.raises(URDFError, match="more than 20000 macro calls|copy more than 20000 XML nodes"):
        pvfc.Robot.from_xacro(write(tmp_path, doubling, "doubling.urdf.xacro"))


@pytest.mark.parametrize(
    ("expression", "words"),
    [
        ("'a' * 10**9", "a repetition of 1 × 1000000000 items"),
        ("10**10**10", "exceeds 10000 bits"),
        ("1 &lt;&lt; 10**9", "exceeds 10000 bits"),
        ("list(range(10**9))", "at most 1000000"),
        ("1 / 0", "division by zero"),
        ("undefined_name", "name 'undefined_name' is not defined"),
        ("getattr(1, 'real')", "name 'getattr' is not defined"),
    ],
)
def test_expressions_that_explode_or_fail_are_bounded_errors(tmp_path, expression, words):
    with pytest.raises(URDFError, match="could not be expanded") as caught:
        pvfc.Robot.from_xacro(write(tmp_path, f'<link name="${{{expression}}}"/>'))
    assert words in str(caught.value)


SAFE_FEATURES = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="features">
  <xacro:arg name="prefix" default="left_"/>
  <xacro:arg name="use_tool" default="true"/>
  <xacro:property name="L" value="0.4"/>
  <xacro:property name="pairs" value="${[1, 2, 3]}"/>
  <xacro:property name="table" value="${dict(a=1.5, b=2)}"/>
  <xacro:include filename="parts.xacro" ns="parts"/>
  <xacro:macro name="rod" params="name mass *origin">
    <link name="$(arg prefix)${name}">
      <inertial><xacro:insert_block name="origin"/><mass value="${mass}"/>
        <inertia ixx="${mass*1e-4}" ixy="0" ixz="0" iyy="${mass*L**2/12}" iyz="0" izz="${mass*L*L/12}"/>
      </inertial>
    </link>
  </xacro:macro>
  <link name="$(arg prefix)base"/>
  <xacro:rod name="link1" mass="${table['a'] * parts.scale}"><origin xyz="${L/2} 0 0" rpy="0 ${radians(90)} ${math.pi/4}"/></xacro:rod>
  <xacro:rod name="link2" mass="${max(pairs) / len(pairs) + python.abs(-0.1) + fabs(-0.1)}"><origin xyz="${round(sqrt(2), 3)} 0 0"/></xacro:rod>
  <joint name="$(arg prefix)j1" type="revolute">
    <parent link="$(arg prefix)base"/><child link="$(arg prefix)link1"/><axis xyz="0 1 0"/>
    <limit lower="${-pi/2}" upper="${pi/2 if L &gt; 0.1 else 0.1}" effort="${int('40')}" velocity="${3 if not False and 1 &lt; 2 else 0}"/>
  </joint>
  <joint name="$(arg prefix)j2" type="revolute">
    <parent link="$(arg prefix)link1"/><child link="$(arg prefix)link2"/><origin xyz="${L} 0 0"/><axis xyz="0 1 0"/>
    <limit lower="${-2}" upper="${2}" effort="40" velocity="3"/>
  </joint>
  <xacro:if value="$(arg use_tool)">
    <link name="${xacro.arg('prefix').upper()}tool"/>
    <joint name="tool_joint" type="fixed"><parent link="$(arg prefix)link2"/><child link="${xacro.arg('prefix').upper()}tool"/></joint>
  </xacro:if>
</robot>
"""


def test_ordinary_xacros_expand_identically_trusted_or_not(tmp_path):
    (tmp_path / "parts.xacro").write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:property name="scale" value="2"/></robot>'
    )
    for name, text, args in (
        ("features.urdf.xacro", SAFE_FEATURES, {"prefix": "r_", "use_tool": True}),
        ("features2.urdf.xacro", SAFE_FEATURES, None),
        ("arm.urdf.xacro", XACRO_ARM, {"length": 0.55}),
    ):
        path = tmp_path / name
        path.write_text(text)
        safe = expand_xacro(path, args)
        trusted = expand_xacro(path, args, trusted=True)
        assert safe.xml == trusted.xml
        robot = pvfc.Robot.from_xacro(path, args)
        assert robot.nv == 2
    assert "R_tool" in expand_xacro(tmp_path / "features.urdf.xacro", {"prefix": "r_"}).xml


def test_the_shipped_xacro_expands_identically():
    pytest.importorskip("example_robot_data")
    from pvfc.model.loaders import example_robot

    share = example_robot("ur5").package_dirs[0]  # example-robot-data's share folder
    folder = os.path.join(share, "example-robot-data", "robots", "hector_description", "robots")
    if not os.path.isdir(folder):
        folder = os.path.join(share, "robots", "hector_description", "robots")
    candidates = [
        os.path.join(folder, name) for name in sorted(os.listdir(folder)) if name.endswith(".xacro")
    ]
    assert candidates, f"example-robot-data's hector ships its xacro in {folder}"
    expanded = 0
    for path in candidates:
        try:
            trusted = expand_xacro(path, trusted=True).xml
        except URDFError:  # one includes a package:// path, which xacro cannot open either
            with pytest.raises(URDFError, match="does not exist"):
                expand_xacro(path)
            continue
        assert expand_xacro(path).xml == trusted
        expanded += 1
    assert expanded >= 1


def test_xacro_globals_are_restored_and_expansions_serialized(tmp_path):
    import xacro

    before = (
        xacro.safe_eval,
        xacro.eval_extension,
        xacro.get_include_files,
        xacro.parse,
        xacro.handle_macro_call,
    )
    path = write(tmp_path, '<link name="$(env HOME)"/>')
    with pytest.raises(UnsafeDescriptionError):
        pvfc.Robot.from_xacro(path)
    after = (
        xacro.safe_eval,
        xacro.eval_extension,
        xacro.get_include_files,
        xacro.parse,
        xacro.handle_macro_call,
    )
    assert before == after
    (tmp_path / "arm.urdf.xacro").write_text(XACRO_ARM)
    results, errors = [], []

    def load(length):
        try:
            robot = pvfc.Robot.from_xacro(tmp_path / "arm.urdf.xacro", {"length": length})
            results.append((length, robot.model.jointPlacements[2].translation[0]))
        except Exception as err:  # noqa: BLE001  (collected and asserted below)
            errors.append(err)

    # each expansion sets, uses and clears xacro's global arguments under the one lock: a thread that
    # cleared them outside it left another's $(arg length) unset
    threads = [threading.Thread(target=load, args=(0.3 + 0.1 * (k % 4),)) for k in range(16)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors
    assert len(results) == len(threads)
    for length, x in results:
        assert x == pytest.approx(length)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        ({"length": None}, "args['length'] = None (NoneType); expected a string, a number or a bool"),
        ({"length": [0.4]}, "expected a string, a number or a bool"),
        ({"length": object()}, "expected a string, a number or a bool"),
        ({1: "0.4"}, "has the key 1"),
        (["length", "0.4"], "expected a mapping"),
        ({"length": "0.4\x00"}, "NUL"),
    ],
)
def test_args_of_the_wrong_type_are_refused_by_name(tmp_path, args, words):
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(XACRO_ARM)
    with pytest.raises(InvalidParameterError) as caught:
        pvfc.Robot.from_xacro(path, args)
    assert words in str(caught.value)


def test_args_numbers_and_bools_are_written_as_xacro_reads_them(tmp_path):
    import numpy as np

    path = tmp_path / "arm.urdf.xacro"
    path.write_text(XACRO_ARM)
    for value in (0.5, np.float64(0.5), "0.5"):
        robot = pvfc.Robot.from_xacro(path, {"length": value})
        assert robot.model.jointPlacements[2].translation[0] == pytest.approx(0.5)
    with pytest.raises(URDFError, match=r"\$\(arg missing\): argument 'missing' is not set"):
        pvfc.Robot.from_xacro(write(tmp_path, '<link name="$(arg missing)"/>'))
