"""Scenario files (``pvfc run custom --config``) that a careless or hostile user writes.

Each bad value ends in an InvalidParameterError (one line at the CLI) that names the file, the
``[table] key``, the value and what was expected, before anything runs.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from conftest import pvfc_command

import pvfc.robots
from pvfc.errors import InvalidParameterError, PVFCError, URDFError
from pvfc.experiments.custom import custom
from pvfc.experiments.scenario_file import read_scenario_file

SCARA = str(pvfc.robots.urdf_path("scara"))
ROBOT = f'[robot]\nurdf = "{SCARA}"\n'
SHORT = '[simulation]\nduration = 0.1\nmode = "sampled"\n'


def assert_refused(path: Path, words: list[str], error: type[Exception] = InvalidParameterError) -> None:
    """custom(path) raises ``error``, its message starting with the file and holding every one of ``words``."""
    with pytest.raises(error) as caught:
        custom(path, progress=False)
    message = str(caught.value)
    assert message.startswith(str(path)), message
    for word in words:
        assert word in message, message


def _write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


#: (probe, the file's text after [robot], words the message must hold): checked from the file alone
FILE_PROBES = [
    ("duration string", '[simulation]\nduration = "ten"\n', ["[simulation] duration", "'ten'", "number"]),
    ("duration boolean", "[simulation]\nduration = true\n", ["[simulation] duration", "True"]),
    ("duration nan", "[simulation]\nduration = nan\n", ["duration", "nan", "finite"]),
    ("duration inf", "[simulation]\nduration = inf\n", ["duration", "inf"]),
    ("duration negative", "[simulation]\nduration = -1.0\n", ["duration", "-1.0", "> 0"]),
    ("duration absurd", "[simulation]\nduration = 1e300\n", ["duration", "3600"]),
    ("duration date", "[simulation]\nduration = 1979-05-27\n", ["duration", "datetime"]),
    ("duration array", "[simulation]\nduration = [1.0]\n", ["duration", "[1.0]"]),
    ("mode case", '[simulation]\nmode = "Sampled"\n', ["mode", "'Sampled'", "did you mean 'sampled'"]),
    ("mode number", "[simulation]\nmode = 3\n", ["mode", "'adaptive', 'sampled'"]),
    ("rate string", '[simulation]\nmode = "sampled"\ncontrol_rate = "fast"\n', ["control_rate", "'fast'"]),
    ("rate zero", '[simulation]\nmode = "sampled"\ncontrol_rate = 0\n', ["control_rate", "> 0"]),
    ("rate absurd", '[simulation]\nmode = "sampled"\ncontrol_rate = 1e15\n', ["control_rate", "100000"]),
    (
        "rate in adaptive mode",
        "[simulation]\ncontrol_rate = 500\n",
        ["control_rate", "sampled", "'adaptive'"],
    ),
    ("steps", '[simulation]\nmode = "sampled"\nduration = 3600\ncontrol_rate = 1e5\n', ["controller steps"]),
    ("q strings", '[initial]\nq = ["a", 0]\n', ["[initial] q", "['a', 0]", "finite numbers"]),
    ("q nan", "[initial]\nq = [nan, 0]\n", ["[initial] q", "nan"]),
    ("q number", "[initial]\nq = 0.5\n", ["[initial] q", "array"]),
    ("q nested", "[initial]\nq = [[0.5], [0]]\n", ["[initial] q"]),
    ("q boolean", "[initial]\nq = [true, 0]\n", ["[initial] q", "True"]),
    ("flywheel string", '[initial]\nflywheel_velocity = "x"\n', ["flywheel_velocity", "'x'"]),
    ("energy AUTO", '[controller]\nenergy = "AUTO"\n', ["energy", "'AUTO'", "did you mean 'auto'"]),
    ("energy negative", "[controller]\nenergy = -5\n", ["energy", "-5", "> 0"]),
    ("energy boolean", "[controller]\nenergy = true\n", ["energy", "True"]),
    ("energy array", "[controller]\nenergy = [5]\n", ["energy", "[5]"]),
    ("gamma string", '[controller]\ngamma = "1"\n', ["gamma", "'1'"]),
    ("gamma boolean", "[controller]\ngamma = false\n", ["gamma", "False"]),
    ("flywheel inertia zero", "[controller]\nflywheel_inertia = 0\n", ["flywheel_inertia", "> 0"]),
    ("speed gain negative", "[controller]\nspeed_gain = -1\n", ["speed_gain", "≥ 0"]),
    (
        "gravity integer",
        "[controller]\ngravity_compensation = 1\n",
        ["gravity_compensation", "true or false"],
    ),
    ("gravity string", '[controller]\ngravity_compensation = "yes"\n', ["gravity_compensation"]),
    ("kind typo", '[field]\nkind = "circl"\n', ["kind", "did you mean 'circle'"]),
    ("joints floats", "[field]\njoints = [0.0, 1.0]\n", ["joints", "whole numbers"]),
    ("joints same", "[field]\njoints = [1, 1]\n", ["joints", "different"]),
    ("joints booleans", "[field]\njoints = [false, true]\n", ["joints"]),
    ("center strings", '[field]\ncenter = ["a", 0]\n', ["[field] center"]),
    ("center short", "[field]\ncenter = [0]\n", ["[field] center", "2 finite numbers"]),
    ("center and centre", "[field]\ncenter = [0, 0]\ncentre = [1, 1]\n", ["center and centre"]),
    ("radius negative", "[field]\nradius = -0.5\n", ["radius", "> 0"]),
    ("radius string", '[field]\nradius = "big"\n', ["radius", "'big'"]),
    ("speed nan", "[field]\nspeed = nan\n", ["[field] speed", "nan"]),
    ("normal gain negative", "[field]\nnormal_gain = -1\n", ["normal_gain", "≥ 0"]),
    ("regulation gain negative", '[field]\nkind = "regulation"\ngain = -1\n', ["gain", "> 0"]),
    ("target string", '[field]\nkind = "regulation"\ntarget = "home"\n', ["target", "'home'"]),
    ("circle key on regulation", '[field]\nkind = "regulation"\nradius = 0.3\n', ["radius", "'circle' only"]),
    ("regulation key on circle", "[field]\ntarget = [0, 0]\n", ["target", "'regulation' only"]),
    (
        "force start string",
        '[[force]]\nstart = "a"\nend = 1\ntorque = [1, 0]\n',
        ["[[force]] #1 start", "'a'"],
    ),
    (
        "force reversed",
        "[[force]]\nstart = 1\nend = 0.5\ntorque = [1, 0]\n",
        ["[[force]] #1 end", "after start"],
    ),
    ("force negative start", "[[force]]\nstart = -1\nend = 0.05\ntorque = [1, 0]\n", ["start", "≥ 0"]),
    ("force torque strings", '[[force]]\nstart = 0\nend = 1\ntorque = ["x", 0]\n', ["torque", "['x', 0]"]),
    ("force missing key", "[[force]]\nstart = 0\nend = 1\n", ["[[force]] #1 lacks 'torque'"]),
    ("force as a table", "[force]\nstart = 0\nend = 1\ntorque = [1, 0]\n", ["[[force]]"]),
    ("outage infinite", "[[outage]]\nstart = 0\nend = inf\n", ["[[outage]] #1 end", "inf"]),
    ("outage string", '[[outage]]\nstart = "x"\nend = 1\n', ["[[outage]] #1 start"]),
    ("unknown key", "[controller]\ngama = 1\n", ["unknown key 'gama'", "did you mean 'gamma'"]),
    ("unknown table", "[controler]\ngamma = 1\n", ["unknown table [controler]", "did you mean 'controller'"]),
    ("initial as array", "[[initial]]\nq = [0, 0]\n", ["[initial]"]),
]


@pytest.mark.parametrize(("probe", "text", "words"), FILE_PROBES, ids=[p[0] for p in FILE_PROBES])
def test_a_bad_value_is_refused_naming_the_table_key_value_and_expectation(tmp_path, probe, text, words):
    path = _write(tmp_path, ROBOT + text)
    with pytest.raises(InvalidParameterError) as caught:
        read_scenario_file(path)
    message = str(caught.value)
    assert message.startswith(str(path)), message
    for word in words:
        assert word in message, message


@pytest.mark.parametrize("top", ["force = [1, 2]", "outage = 3", "field = 5", "simulation = [1]"])
def test_a_table_written_as_a_value_is_refused(tmp_path, top):
    with pytest.raises(InvalidParameterError, match=top.split()[0]):
        read_scenario_file(_write(tmp_path, top + "\n" + ROBOT))


ROBOT_PROBES = [
    ("q too short", "[initial]\nq = [0.1]\n", ["[initial] q", "2 numbers", "joint1, joint2"]),
    ("q empty", "[initial]\nq = []\n", ["[initial] q", "2 numbers"]),
    ("v too long", "[initial]\nv = [0, 0, 0]\n", ["[initial] v", "2 numbers"]),
    ("target too short", '[field]\nkind = "regulation"\ntarget = [0]\n', ["[field] target", "2 numbers"]),
    ("rest on a two-joint arm", "[field]\nrest = [1, 2, 3]\n", ["[field] rest", "on the circle"]),
    (
        "force torque short",
        "[[force]]\nstart = 0\nend = 0.05\ntorque = [1]\n",
        ["[[force]] #1 torque", "2 numbers"],
    ),
    ("joint out of range", "[field]\njoints = [0, 5]\n", ["joints", "[0, 5]"]),
]


@pytest.mark.parametrize(("probe", "text", "words"), ROBOT_PROBES, ids=[p[0] for p in ROBOT_PROBES])
def test_a_length_the_robot_fixes_is_checked_once_it_is_loaded(tmp_path, probe, text, words):
    path = _write(tmp_path, ROBOT + SHORT + text)
    assert_refused(path, words, InvalidParameterError)


@pytest.mark.parametrize(
    ("robot", "words"),
    [
        ('urdf = "/dev/zero"', ["[robot] urdf = '/dev/zero'", "regular file"]),
        ('urdf = "/tmp"', ["[robot] urdf = '/tmp'", "directory"]),
        ('urdf = "missing.urdf"', ["[robot] urdf", "missing.urdf", "does not exist"]),
        ("urdf = 5", ["[robot] urdf = 5", "string"]),
        ('urdf = ""', ["[robot] urdf = ''", "non-empty"]),
        ('urdf = "x.urdf"\nexample_robot_data = "panda"', ["both urdf and example_robot_data"]),
        ("example_robot_data = 3", ["example_robot_data = 3"]),
        ('mjcf = "a.xml"\nxacro = "a.xacro"', ["both xacro and mjcf", "expected one of urdf, xacro, mjcf"]),
        (f'urdf = "{SCARA}"\nfixed_base = 1', ["[robot] fixed_base = 1", "true or false"]),
        (
            f'urdf = "{SCARA}"\npackage_dirs = "meshes"',
            ["[robot] package_dirs = 'meshes'", "array of folder"],
        ),
        (f'urdf = "{SCARA}"\nlocked_joints = "joint1"', ["locked_joints = 'joint1'"]),
        (f'urdf = "{SCARA}"\nlocked_joints = [1.5]', ["locked_joints = [1.5]"]),
        (f'urdf = "{SCARA}"\nlocked_joints = ["joint1", "joint1"]', ["locked_joints", "once"]),
        (f'urdf = "{SCARA}"\nlocked_joints = {{joint1 = nan}}', ["locked_joints", "finite"]),
        (f'urdf = "{SCARA}"\nlocked_joints = ["nope"]', ["[robot] urdf", "'nope'"]),
    ],
)
def test_a_robot_that_cannot_be_loaded_is_reported_with_its_key(tmp_path, robot, words):
    path = _write(tmp_path, f"[robot]\n{robot}\n" + SHORT)
    assert_refused(path, words, PVFCError)


def test_a_fifo_as_the_urdf_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "robot.urdf"
    os.mkfifo(fifo)
    path = _write(tmp_path, f'[robot]\nurdf = "{fifo}"\n' + SHORT)
    with pytest.raises(URDFError, match=r"\[robot\] urdf"):
        custom(path, progress=False)


def test_energy_auto_in_lower_case_is_the_suggested_energy(tmp_path):
    path = _write(tmp_path, ROBOT + SHORT + '[controller]\nenergy = "auto"\n')
    assert custom(path, progress=False).metrics["energy"] > 0


def test_a_sweep_setting_of_the_wrong_type_is_refused_like_the_files(tmp_path):
    path = _write(tmp_path, ROBOT + SHORT)
    with pytest.raises(InvalidParameterError, match=r"\[controller\] gamma = 'x'"):
        custom(path, settings={"controller.gamma": "x"}, progress=False)
    with pytest.raises(InvalidParameterError, match="'table.key'"):
        custom(path, settings={"gamma": 1.0}, progress=False)
    with pytest.raises(InvalidParameterError, match="'table.key'"):
        custom(path, settings={"force.start": 1.0}, progress=False)


def test_an_option_custom_does_not_take_is_refused_not_ignored(tmp_path):
    path = _write(tmp_path, ROBOT + SHORT)
    with pytest.raises(InvalidParameterError, match="'gamma'"):
        custom(path, gamma=2.0, progress=False)
    with pytest.raises(InvalidParameterError, match=r"duration = -1"):
        custom(path, duration=-1.0, progress=False)


def test_the_cli_prints_one_line_for_a_string_where_a_number_belongs(tmp_path):
    path = _write(tmp_path, ROBOT + '[simulation]\nduration = "ten"\n')
    result = pvfc_command("run", "custom", "--config", str(path), "--no-plot", cwd=tmp_path, timeout=120)
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert lines == [
        f"pvfc: error: {path}: [simulation] duration = 'ten'; expected a finite number > 0 and ≤ 3600 [s]"
    ]


@pytest.mark.parametrize("kind", ["device", "fifo", "folder", "too large"])
def test_a_scenario_file_that_is_not_a_small_regular_file_is_refused_before_it_is_read(tmp_path, kind):
    """/dev/zero would fill memory and a FIFO would block forever: both refused from stat alone."""
    if kind == "device":
        path = Path("/dev/zero")
    elif kind == "fifo":
        path = tmp_path / "scenario.toml"
        os.mkfifo(path)
    elif kind == "folder":
        path = tmp_path
    else:
        path = _write(tmp_path, "#" * (2 << 20))
    with pytest.raises(InvalidParameterError, match=r"scenario file .*(regular file|folder|bytes)"):
        read_scenario_file(path)


@pytest.mark.parametrize("config", [5, b"scenario.toml", ["a.toml"]])
def test_a_scenario_file_argument_that_is_not_a_path_is_refused(config):
    with pytest.raises(InvalidParameterError, match="expected a path"):
        custom(config, progress=False)
    with pytest.raises(InvalidParameterError, match="expected a path"):
        custom(urdf=config, progress=False)


def test_the_cli_refuses_dev_zero_as_a_scenario_file_at_once():
    result = pvfc_command("run", "custom", "--config", "/dev/zero", "--no-plot", timeout=60)
    assert result.returncode == 2 and "not a regular file" in result.stderr, result.stderr


RRPC = f'[robot]\nurdf = "{Path(__file__).resolve().parents[2] / "robots" / "rrpc_arm.urdf"}"\n'
REACH_PROBES = [
    (
        "start beyond a joint's limit",
        "[initial]\nq = [0.0, 0.5, 5.0, 0.0]\n",
        ["[initial] q = [0.0, 0.5, 5.0, 0.0]", "joint 'telescope' at 5 is outside its limits [0, 0.3]"],
    ),
    (
        "target beyond a joint's limit",
        '[field]\nkind = "regulation"\ntarget = [0.0, 2.5, 0.1, 0.0]\n',
        ["[field] target", "joint 'shoulder' at 2.5 is outside its limits [-2, 2]"],
    ),
    (
        "a push after the run's end",
        "[[force]]\nstart = 5.0\nend = 5.1\ntorque = [1.0, 0.0, 0.0, 0.0]\n",
        ["[[force]] #1 start = 5 s is not before the run's end (0.1 s)"],
    ),
]


@pytest.mark.parametrize(("probe", "text", "words"), REACH_PROBES, ids=[p[0] for p in REACH_PROBES])
def test_what_the_run_could_never_do_is_refused_naming_the_key(tmp_path, probe, text, words):
    """Once ran on (a telescope at 5 m of 0.3, a push the run never reached) or blamed the energy."""
    path = _write(tmp_path, RRPC + SHORT + text)
    assert_refused(path, words, InvalidParameterError)


def test_a_joint_whose_limits_are_unset_is_unbounded(tmp_path):
    """A URDF revolute joint with no lower or upper reads as [0, 0]: unbounded, as the safety layer takes it."""
    urdf = tmp_path / "free.urdf"
    urdf.write_text(
        '<robot name="free"><link name="base"/><link name="arm"><inertial><mass value="1"/>'
        '<origin xyz="0.5 0 0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<link name="tip"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>'
        '<limit effort="10" velocity="5"/></joint>'
        '<joint name="j2" type="revolute"><parent link="arm"/><child link="tip"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/>'
        '<limit effort="10" velocity="5"/></joint></robot>'
    )
    path = _write(
        tmp_path, f'[robot]\nurdf = "{urdf}"\n' + SHORT + "[initial]\nq = [0.5, -0.4]\n", "free.toml"
    )
    assert custom(path, progress=False).result.q[0].tolist() == [0.5, -0.4]


LIGHT_ARM = """<robot name="light_arm"><link name="base"/>
  <link name="l1"><inertial><origin xyz="0.25 0 0"/><mass value="1.0"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="0.5"/>
    <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.007" iyz="0" izz="0.007"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="30" velocity="5"/></joint>
</robot>"""


def test_the_default_gamma_converges_a_light_arm_at_the_default_rate(tmp_path):
    """2γĒ sets the rate ē_β decays at (Theorem 1): γ = 1 on an arm whose Ē is a tenth of a joule
    decays at 0.25/s and is still off the circle after 10 s (a new user's arm); the default rate 4/s gets there.
    """
    urdf = tmp_path / "light_arm.urdf"
    urdf.write_text(LIGHT_ARM)
    fixed = _write(tmp_path, f'[robot]\nurdf = "{urdf}"\n[controller]\ngamma = 1.0\n', "gamma.toml")
    slow, default = custom(fixed, progress=False), custom(urdf=str(urdf), progress=False)
    energy = default.metrics["energy"]
    assert energy < 0.5  # a light arm: γ = 1 is a slow rate 2Ē
    assert slow.metrics["final_contour_error"] > 1e-3
    assert default.metrics["final_contour_error"] < 1e-5
    both = _write(tmp_path, f'[robot]\nurdf = "{urdf}"\n[controller]\ngamma = 1.0\nconvergence_rate = 2.0\n')
    assert_refused(both, ["[controller] has both gamma and convergence_rate"])


def test_a_floating_base_and_package_meshes_are_set_in_the_file_which_the_hints_name(tmp_path):
    floating = LIGHT_ARM.replace(
        '<link name="base"/>',
        '<link name="world"/><link name="base"/><joint name="float" type="floating">'
        '<parent link="world"/><child link="base"/></joint>',
    )
    urdf = tmp_path / "floating.urdf"
    urdf.write_text(floating)
    with pytest.raises(URDFError, match=r"\[robot\] fixed_base = true in a scenario file \(--config\)"):
        custom(urdf=str(urdf), progress=False)
    path = _write(tmp_path, '[robot]\nurdf = "floating.urdf"\nfixed_base = true\n' + SHORT)
    assert custom(path, progress=False).result.q.shape[1] == 2


def test_the_flag_reads_a_description_by_its_root_element(tmp_path):
    """A URDF saved as .xml is a URDF (it was read as MJCF by its suffix); an MJCF is read as one."""
    urdf = tmp_path / "light_arm.xml"
    urdf.write_text(LIGHT_ARM)
    assert custom(urdf=str(urdf), duration=0.05, mode="sampled", progress=False).result.q.shape[1] == 2
    mjcf = tmp_path / "slider.xml"
    mjcf.write_text(
        '<mujoco model="slider"><worldbody><body name="b"><joint name="j" type="hinge" axis="0 0 1"/>'
        '<inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>'
        '<body name="c" pos="0.3 0 0"><joint name="k" type="hinge" axis="0 0 1"/>'
        '<inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.01 0.01"/></body></body></worldbody></mujoco>'
    )
    assert (
        custom(urdf=str(mjcf), duration=0.05, mode="sampled", progress=False).result.meta["robot"] == "slider"
    )
