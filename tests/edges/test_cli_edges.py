"""The ``pvfc`` command on bad input: one line naming what is wrong, a non-zero exit, never a traceback."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from conftest import pvfc_command, pvfc_executable

import pvfc.robots
from pvfc.experiments.two_task import two_task

SCARA = str(pvfc.robots.urdf_path("scara"))

GOOD_SCENARIO = f"""
[robot]
urdf = "{SCARA}"

[controller]
energy = 10.0
gamma = 0.5

[simulation]
duration = 0.2
"""


def assert_one_line_error(result: subprocess.CompletedProcess, *words: str) -> None:
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pvfc: error: "), result.stderr
    for word in words:
        assert word in lines[0], lines[0]


@pytest.mark.parametrize(
    ("options", "words"),
    [
        (["--duration", "inf"], ["duration = inf", "finite"]),
        (["--duration", "-3"], ["duration = -3", "> 0"]),
        (["--mode", "sampled", "--rate", "0"], ["control_rate = 0"]),
        (["--mode", "sampled", "--rate", "-1000"], ["control_rate = -1000"]),
        (["--mode", "sampled", "--rate", "nan"], ["control_rate = nan"]),
        (["--energy", "nan"], ["energy = nan"]),
    ],
)
def test_bad_run_options(tmp_path, options, words):
    result = pvfc_command("run", "two-task", *options, "--no-plot", "--no-progress", cwd=tmp_path)
    assert_one_line_error(result, *words)


@pytest.mark.parametrize(
    ("line", "words"),
    [
        # argparse took the value for the scenario: "unknown scenario '3'"
        (["run", "--durration", "3"], ["unknown option --durration (did you mean --duration?)"]),
        (["run", "two-task", "--durration=3"], ["unknown option --durration (did you mean --duration?)"]),
        (["sweep", "s.toml", "--wrokers", "2"], ["unknown option --wrokers (did you mean --workers?)"]),
        (["hardware", "franka", "--adress", "1"], ["unknown option --adress (did you mean --address?)"]),
        (["run", "--xyzzy"], ["unknown option --xyzzy (pvfc run --help lists them)"]),
    ],
)
def test_a_mistyped_flag_is_named_with_the_nearest_one(tmp_path, line, words):
    assert_one_line_error(pvfc_command(*line, cwd=tmp_path), *words)


def test_an_abbreviated_flag_is_still_argparses():
    """--dur is --duration, as argparse has always read it (a script's abbreviations keep working)."""
    from pvfc.cli import _refuse_unknown_options, build_parser

    parser = build_parser("two-task")
    line = ["run", "two-task", "--dur", "0.1", "--no-prog"]
    _refuse_unknown_options(parser, line)  # not refused
    arguments = parser.parse_args(line)
    assert arguments.duration == 0.1 and arguments.no_progress


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (("gamma = 0.5", "gama = -5"), ["[controller]", "unknown key 'gama'", "did you mean 'gamma'"]),
        (("[controller]", "[controler]"), ["unknown table [controler]", "did you mean 'controller'"]),
        (("duration = 0.2", "duraton = 1"), ["[simulation]", "unknown key 'duraton'", "'duration'"]),
        (
            ("[controller]", '[field]\nkind = "circle"\nradious = 0.9\n\n[controller]'),
            ["'radious'", "'radius'"],
        ),
        (("[controller]", "[field]\njoints = [0, 9]\n\n[controller]"), ["joints = [0, 9]", "0..1"]),
        (("[controller]", "[[force]]\nstart = 1.0\ntorque = [1.0, 0.0]\n\n[controller]"), ["lacks 'end'"]),
        (("energy = 10.0", "energy = 10.0 10"), ["not valid TOML"]),
    ],
)
def test_bad_scenario_files(tmp_path, edit, words):
    config = tmp_path / "scenario.toml"
    config.write_text(GOOD_SCENARIO.replace(*edit))
    result = pvfc_command(
        "run", "custom", "--config", str(config), "--no-plot", "--no-progress", cwd=tmp_path
    )
    assert_one_line_error(result, str(config), *words)


def test_a_config_that_is_a_folder_or_missing(tmp_path):
    result = pvfc_command("run", "custom", "--config", str(tmp_path), "--no-progress", cwd=tmp_path)
    assert_one_line_error(result, str(tmp_path), "is a folder")
    result = pvfc_command(
        "run", "custom", "--config", str(tmp_path / "none.toml"), "--no-progress", cwd=tmp_path
    )
    assert_one_line_error(result, "none.toml", "does not exist")


@pytest.mark.parametrize(
    ("target", "words"),
    [
        ("a_file/x.npz", ["a_file", "is a file, not a folder"]),
        ("run.dat", ["run.dat", "expected a .npz file name"]),
        ("/dev/full", ["/dev/full", "not a regular file"]),
        ("/proc/x.npz", ["/proc/x.npz", "cannot write"]),
    ],
)
def test_bad_output_paths(tmp_path, target, words):
    (tmp_path / "a_file").write_text("not a folder")
    result = pvfc_command(
        "run", "two-task", "--duration", "0.1", "--out", target, "--no-plot", "--no-progress", cwd=tmp_path
    )
    assert_one_line_error(result, *words)
    assert not (tmp_path / "a_file").is_dir()


def test_plot_pointed_at_a_file(tmp_path):
    (tmp_path / "figs").write_text("")
    result = pvfc_command(
        "run", "two-task", "--duration", "0.1", "--plot", "figs", "--no-progress", cwd=tmp_path
    )
    assert_one_line_error(result, "--plot", "figs", "not a folder")


def test_output_paths_mean_what_a_user_expects(tmp_path):
    """A name without a suffix gets .npz (and says so); a folder gets SCENARIO.npz inside it."""
    result = pvfc_command(
        "run", "two-task", "--duration", "0.1", "--out", "noext", "--no-plot", "--no-progress", cwd=tmp_path
    )
    assert result.returncode == 0, result.stderr
    assert "arrays: noext.npz" in result.stdout and (tmp_path / "noext.npz").is_file()
    (tmp_path / "results").mkdir()
    result = pvfc_command(
        "run", "two-task", "--duration", "0.1", "--out", "results", "--no-plot", "--no-progress", cwd=tmp_path
    )
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "results" / "two-task.npz").is_file() and not (tmp_path / "results.npz").exists()
    # --html takes a folder as --out does (its refusal of 'x.htm' said "or a folder", and refused one)
    result = pvfc_command(
        "run", "two-task", "--duration", "0.1", "--out", "results/", "--html", "pages/", "--no-plot",
        "--no-progress", cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "pages" / "two-task.html").stat().st_size > 1000


def test_two_custom_runs_write_two_files(tmp_path):
    config = tmp_path / "arm.toml"
    config.write_text(GOOD_SCENARIO)
    for source in (["--urdf", SCARA], ["--config", str(config)]):
        result = pvfc_command(
            "run", "custom", *source, "--duration", "0.2", "--no-plot", "--no-progress", cwd=tmp_path
        )
        assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (tmp_path / "pvfc-out").glob("*.npz")) == [
        "custom-arm.npz",
        "custom-scara.npz",
    ]


def test_ctrl_c_exits_130_without_a_traceback(tmp_path):
    process = subprocess.Popen(
        # 120 s simulated: a run that is still going at 4 s on any machine (the default's 12 s took 4.7 s)
        [pvfc_executable(), "run", "contour-speed", "--duration", "120", "--no-plot", "--no-progress"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(4.0)  # well inside the run: importing and the first simulation
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130
    assert "Traceback" not in stderr and stderr.strip() == "pvfc: interrupted"
    assert not (tmp_path / "pvfc-out" / "contour-speed.npz").exists()


def test_a_killed_save_leaves_the_old_file(tmp_path, monkeypatch):
    """The .npz is written to a temporary file and renamed: a save killed half-way keeps the old one."""
    output = two_task(duration=0.2, progress=False)
    path = output.save(tmp_path / "run.npz")
    before = np.load(path)["q"].copy()

    def killed(file, **arrays):
        with open(file, "wb") as handle:
            handle.write(b"PK\x03\x04 half a zip")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez", killed)
    with pytest.raises(KeyboardInterrupt):
        output.save(path)
    np.testing.assert_array_equal(np.load(path)["q"], before)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.npz"]  # no temporary left behind
    assert os.path.getsize(path) > 100


def test_rate_without_the_sampled_mode_is_refused_by_name(tmp_path):
    refused = pvfc_command("run", "two-task", "--rate", "500", "--duration", "1", "--no-plot", cwd=tmp_path)
    assert refused.returncode == 2
    assert "--rate sets the sampled mode's controller rate" in refused.stderr
    assert "--mode sampled" in refused.stderr and "Traceback" not in refused.stderr


def test_a_short_two_task_run_says_what_it_did_not_reach():
    output = two_task(duration=1.0, progress=False)
    text = "\n".join(output.summary)
    assert "nan" not in text
    assert "the run ends at 1 s" in text and "before the force" not in text
    # a sweep's table reads the metrics: the force's, the switch's and Task 2's readings are NaN, not
    # the run's last sample read as if it were there (they were 1.5 π and a Task-2 error of 3)
    for name in ("link1_before_force_over_pi", "link1_before_switch_over_pi", "task2_velocity_error"):
        assert math.isnan(output.metrics[name]), name
    assert math.isfinite(output.metrics["link1_end_over_pi"])


def test_an_interrupt_a_library_swallowed_still_stops_the_command(monkeypatch, tmp_path, capsys):
    """A Ctrl-C whose KeyboardInterrupt some import ate (seen in scipy's array-API shim) is remembered:
    the run writes nothing and the command exits 130."""
    import os

    from pvfc import cli
    from pvfc.experiments import registry

    real_run = registry.Scenario.run

    def run_and_swallow_a_ctrl_c(self, values, progress=None, visuals=False):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.1)
        except KeyboardInterrupt:
            pass  # what the library did
        return real_run(self, values, progress=progress, visuals=visuals)

    monkeypatch.setattr(registry.Scenario, "run", run_and_swallow_a_ctrl_c)
    monkeypatch.chdir(tmp_path)
    before = signal.getsignal(signal.SIGINT)
    code = cli.main(["run", "two-task", "--duration", "0.2", "--no-plot", "--no-progress"])
    assert code == 130 and capsys.readouterr().err.strip() == "pvfc: interrupted"
    assert not (tmp_path / "pvfc-out").exists() or not any((tmp_path / "pvfc-out").iterdir())
    assert signal.getsignal(signal.SIGINT) is before  # the command gives the handler back
