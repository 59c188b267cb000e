"""One scenario registry: ``pvfc list``, ``pvfc run``'s flags, the calls and the sweeps all read it."""

from __future__ import annotations

import inspect
import subprocess
import sys

import pytest
from conftest import pvfc_command

import pvfc.robots
from pvfc.cli import build_parser
from pvfc.errors import InvalidParameterError
from pvfc.experiments import SCENARIOS
from pvfc.experiments.registry import OPTIONS, REGISTRY, swept
from pvfc.experiments.section_vi import SETTINGS
from pvfc.experiments.sweepable import SWEEPABLE, sweepable

#: the flags of ``pvfc run`` that are the command's own, not a scenario's
COMMAND_FLAGS = {"-h", "--help", "--out", "--plot", "--no-plot", "--html", "--no-progress"}


def run_parser(scenario: str | None = None):
    parser = build_parser(scenario)
    commands = next(a for a in parser._actions if a.dest == "command")  # argparse keeps subparsers here
    return commands.choices["run"]


def study(name: str, tmp_path):
    if not REGISTRY[name].study_file:
        return sweepable(name)
    config = tmp_path / "arm.toml"
    config.write_text(f'[robot]\nurdf = "{pvfc.robots.urdf_path("scara")}"\n')
    return sweepable(name, config)


def test_the_run_commands_flags_are_exactly_the_registrys():
    flags = {flag for action in run_parser()._actions for flag in action.option_strings}
    assert flags - COMMAND_FLAGS == {option.flag for option in OPTIONS}
    declared = {option for entry in REGISTRY.values() for option in entry.options}
    assert declared == set(OPTIONS)  # no option that no scenario takes
    assert sorted(run_parser()._actions[1].choices) == sorted(REGISTRY)  # the positional scenario


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_a_scenarios_function_takes_its_options_and_runs_in_its_declared_mode(name):
    entry = REGISTRY[name]
    function = SCENARIOS[name]
    parameters = inspect.signature(function).parameters
    takes_any = any(p.kind is p.VAR_KEYWORD for p in parameters.values())
    for option in entry.options:
        assert option.keyword in parameters or takes_any, (name, option.flag)
    if "mode" in parameters:
        assert entry.mode == parameters["mode"].default
    assert entry.summary == inspect.getdoc(function).splitlines()[0]  # pvfc list's line


@pytest.mark.parametrize("name", swept())
def test_every_option_with_a_sweep_setting_is_a_setting_of_the_scenarios_sweep(name, tmp_path):
    defaults = study(name, tmp_path).defaults
    for option in REGISTRY[name].options:
        if option.setting is not None:
            assert option.setting in defaults, (name, option.flag, option.setting)


def test_sweepable_is_read_from_the_registry():
    assert sorted(SWEEPABLE) == sorted(n for n in swept() if not REGISTRY[n].study_file)
    assert all(SWEEPABLE[name] is REGISTRY[name].sweepable() for name in SWEEPABLE)
    with pytest.raises(InvalidParameterError, match="'figure-eight' cannot be swept"):
        sweepable("figure-eight")
    with pytest.raises(InvalidParameterError, match="did you mean 'two-task'"):
        sweepable("two-tsk")
    with pytest.raises(InvalidParameterError, match="needs its scenario file"):
        sweepable("custom")


def test_the_setting_option_names_section_vis_settings():
    option = next(option for option in OPTIONS if option.flag == "--setting")
    assert option.choices == tuple(SETTINGS)
    assert all(option.argument(name) is SETTINGS[name] for name in SETTINGS)


def test_a_scenarios_help_shows_its_summary_and_only_its_flags():
    text = run_parser("outage").format_help()
    assert REGISTRY["outage"].summary.split(":")[0] in text
    assert "--speed" in text and "--setting" in text
    assert "--desired-speed" not in text and "--urdf" not in text and "--energy" not in text
    result = pvfc_command("run", "outage", "--help")
    assert result.returncode == 0 and "--speed" in result.stdout and "--urdf" not in result.stdout


def test_a_flag_the_scenario_does_not_take_is_refused_by_its_flag():
    result = pvfc_command("run", "two-task", "--speed", "2", "--rate", "5", "--setting", "paper")
    assert result.returncode == 2
    assert "scenario 'two-task' does not take --speed, --setting" in result.stderr
    result = pvfc_command("run", "custom", "--energy", "3", "--urdf", "x.urdf")
    assert result.returncode == 2 and "scenario 'custom' does not take --energy" in result.stderr


def test_importing_the_registry_imports_no_scenario():
    probe = (
        "import sys, pvfc.experiments.registry, pvfc.cli\n"
        "print(sorted(m for m in sys.modules if m.startswith(('matplotlib', 'pvfc.experiments.', "
        "'pvfc.simulation'))))"
    )
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "['pvfc.experiments.registry', 'pvfc.experiments.scenario_file']"
