"""The ``pvfc`` command, run as a user would: files written, keys and shapes, figures, errors."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import uuid
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from conftest import pvfc_command

import pvfc.robots

KEYS = ["t", "q", "v", "flywheel_velocity", "tau", "tau_e", "energy", "external_work", "beta"]


def run_scenario(tmp_path: Path, *args: str) -> tuple[subprocess.CompletedProcess, dict, Path]:
    """``pvfc run ARGS`` writing into tmp_path: the process, the .npz arrays (documented keys checked), the figures."""
    out, figures = tmp_path / "run.npz", tmp_path / "figs"
    result = pvfc_command("run", *args, "--out", str(out), "--plot", str(figures), "--no-progress")
    assert result.returncode == 0, result.stderr
    with np.load(out) as data:
        arrays = {name: data[name] for name in data.files}
    assert set(KEYS) <= set(arrays)
    return result, arrays, figures


def assert_png(path: Path):
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100
    assert image.std() > 0.01  # not a blank canvas


def test_run_two_task_writes_the_documented_arrays_and_figures(tmp_path):
    result, data, figures = run_scenario(tmp_path, "two-task", "--duration", "4")
    # a 4 s run reaches neither the paper's force (t = 8 s) nor γ's switch, and says so
    assert "the run ends at 4 s" in result.stdout and "link 1 before the force" not in result.stdout
    assert "link 1 at the end" in result.stdout and "energy balance residual" in result.stdout
    n = len(data["t"])
    assert data["q"].shape == (n, 2) and data["tau"].shape == (n, 2) and data["energy"].shape == (n,)
    assert data["t"][-1] == pytest.approx(4.0)
    names = sorted(p.name for p in figures.glob("*.png"))
    assert names == [
        "fig5_field_and_path.png",
        "fig6_stick_figures.png",
        "fig7_energy.png",
        "fig8_normalized_velocity.png",
    ]
    for path in figures.glob("*.png"):
        assert_png(path)


def test_run_defaults_to_two_task_in_sampled_mode(tmp_path):
    result = pvfc_command(
        "run", "--mode", "sampled", "--duration", "1", "--no-plot", "--no-progress", cwd=tmp_path
    )
    assert result.returncode == 0, result.stderr
    assert "two-task (Section V), sampled mode" in result.stdout
    assert (tmp_path / "pvfc-out" / "two-task.npz").is_file()


def test_run_custom_on_a_users_urdf(tmp_path):
    urdf = tmp_path / "my_arm.urdf"
    urdf.write_text(pvfc.robots.urdf_path("rrpc_arm").read_text())
    out = tmp_path / "custom.npz"
    result = pvfc_command(
        "run",
        "custom",
        "--urdf",
        str(urdf),
        "--duration",
        "2",
        "--out",
        str(out),
        "--plot",
        str(tmp_path / "figs"),
        "--no-progress",
    )
    assert result.returncode == 0, result.stderr
    assert "PVFC on 'rrpc_arm'" in result.stdout
    with np.load(out) as data:
        assert data["q"].shape[1] == 4
        residual = data["energy"] - data["energy"][0] - data["external_work"] - data["control_work"]
        assert np.abs(residual).max() < 1e-7 * data["energy"].max()
    assert_png(tmp_path / "figs" / "run.png")


def test_run_custom_from_a_scenario_file(tmp_path):
    config = tmp_path / "scenario.toml"
    config.write_text(
        f"""
[robot]
urdf = "{pvfc.robots.urdf_path("scara")}"

[field]
kind = "circle"
radius = 1.0
speed = 1.0

[controller]
energy = 10.0
gamma = 0.5

[initial]
q = [1.0, 0.0]
v = [0.0, 1.0]
flywheel_velocity = 3.0

[[force]]
start = 1.0
end = 1.2
torque = [5.0, 0.0]

[simulation]
duration = 3.0
"""
    )
    result = pvfc_command(
        "run", "custom", "--config", str(config), "--no-plot", "--no-progress", cwd=tmp_path
    )
    assert result.returncode == 0, result.stderr
    assert "Ē = 10 J" in result.stdout and "contour error" in result.stdout


def test_bad_urdf_gives_a_clear_error_and_exit_code(tmp_path):
    urdf = tmp_path / "bad.urdf"
    urdf.write_text(
        pvfc.robots.urdf_path("scara").read_text().replace('<mass value="12.0"/>', '<mass value="-2"/>')
    )
    result = pvfc_command("run", "custom", "--urdf", str(urdf), "--no-progress")
    assert result.returncode == 2
    assert f"pvfc: error: {urdf}: link 'link1': mass = -2.0 kg" in result.stderr


def test_plot_and_no_plot_together_are_refused_before_the_run(tmp_path):
    result = pvfc_command(
        "run", "two-task", "--plot", str(tmp_path / "figs"), "--no-plot", "--out", str(tmp_path / "a.npz")
    )
    assert result.returncode == 2 and not (tmp_path / "a.npz").exists()
    assert (
        result.stderr.strip()
        == f"pvfc: error: --plot {str(tmp_path / 'figs')!r} and --no-plot together; expected one of them"
    )


def test_list_and_usage_errors():
    listing = pvfc_command("list")
    assert listing.returncode == 0 and "two-task" in listing.stdout and "custom" in listing.stdout
    assert pvfc_command("run", "custom").returncode == 2
    assert pvfc_command("run", "no-such-scenario").returncode == 2


def test_run_contour_speed_writes_both_controllers_runs_and_the_table(tmp_path):
    result, data, figures = run_scenario(tmp_path, "contour-speed", "--plant", "exact", "--duration", "2")
    assert "PVFC" in result.stdout and "DCCL" in result.stdout and "mean ω" in result.stdout
    for label in ("pvfc_w1", "dccl_w1", "pvfc_w2", "dccl_w3"):
        assert data[f"{label}_q"].shape == (len(data[f"{label}_t"]), 2)
        assert f"{label}_contour_error" in data
    assert "pvfc_w1_flywheel_velocity" in data and "dccl_w1_flywheel_velocity" not in data  # DCCL has none
    assert (tmp_path / "run_table.txt").read_text().count("\n") == 7  # named after --out run.npz
    names = sorted(p.name for p in figures.glob("*.png"))
    assert names == ["fig11_speed_1.png", "fig12_speed_2.png", "fig13_speed_3.png", "table_speed.png"]
    for path in figures.glob("*.png"):
        assert_png(path)


@pytest.mark.parametrize(
    "scenario, figure_names",
    [
        ("contour-push", ["fig10_speed.png", "fig9_contour.png"]),
        ("outage", ["fig14_outage_dccl.png", "fig15_outage_pvfc.png", "outage_deviation.png"]),
    ],
)
def test_run_section_vi_scenarios_write_their_figures(tmp_path, scenario, figure_names):
    _, data, figures = run_scenario(tmp_path, scenario)
    assert sorted(p.name for p in figures.glob("*.png")) == figure_names
    if scenario == "outage":
        assert "dccl_q" in data


def test_run_writes_a_standalone_html_animation_and_leaves_no_server(tmp_path):
    page = tmp_path / "two_task.html"
    marker = f"PVFC_TEST_RUN={uuid.uuid4().hex}"  # inherited by the run's own meshcat server only
    environment = {**os.environ, marker.split("=")[0]: marker.split("=")[1]}
    result = pvfc_command(
        "run",
        "two-task",
        "--duration",
        "2",
        "--no-plot",
        "--no-progress",
        "--html",
        str(page),
        cwd=tmp_path,
        env=environment,
    )
    assert result.returncode == 0, result.stderr
    html = page.read_text()
    assert html.lstrip().startswith("<!DOCTYPE html>") and "MeshCat" in html
    assert html.count("data:application/octet-binary;base64,") > 5  # the scene and its animation, inline
    assert servers_started_with(marker) == []


def servers_started_with(marker: str) -> list[str]:
    """PIDs of meshcat servers still alive that carry ``marker`` in their environment: this run's, no one else's."""
    found = []
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            if b"pvfc.viz.meshcat_server" in (proc / "cmdline").read_bytes() and marker.encode() in (
                proc / "environ"
            ).read_bytes().split(b"\0"):
                found.append(proc.name)
        except OSError:
            continue
    return found


def test_run_panda_circle_writes_tool_path_and_figure(tmp_path):
    result, data, figures = run_scenario(tmp_path, "panda-circle", "--duration", "3")
    assert "contour error max" in result.stdout and "contouring speed" in result.stdout
    assert data["q"].shape[1] == 7 and data["tool_position"].shape == (len(data["t"]), 3)
    assert_png(figures / "task_circle.png")


def test_a_scenario_typo_names_the_nearest_scenario():
    result = pvfc_command("run", "tow-task", "--no-progress")
    assert result.returncode == 2
    assert "unknown scenario 'tow-task'; did you mean 'two-task'?" in result.stderr
    far = pvfc_command("run", "zzzz", "--no-progress")
    assert far.returncode == 2 and "did you mean" not in far.stderr and "choose from" in far.stderr


def test_hardware_help_documents_the_franka_command():
    result = pvfc_command("hardware", "franka", "--help")
    assert result.returncode == 0
    for flag in ("--address", "--duration", "--config", "--out", "--watchdog-cycles"):
        assert flag in result.stdout
    assert "franka" in pvfc_command("hardware", "--help").stdout


def _listening(port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=0.2):
            return True
    except OSError:
        return False


def test_hardware_without_a_robot_is_one_line_naming_the_address():
    pytest.importorskip("pylibfranka", reason="the franka extra: pip install -e '.[franka]'")
    if _listening(1337):
        pytest.skip("something listens on 127.0.0.1:1337 (a franka-sim)")
    result = pvfc_command("hardware", "franka", "--address", "127.0.0.1", "--duration", "1")
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("pvfc: error: the robot at 127.0.0.1 cannot be reached"), line


def test_hardware_without_pylibfranka_says_what_to_install(monkeypatch, capsys):
    from pvfc import cli

    monkeypatch.setitem(sys.modules, "pylibfranka", None)  # `import pylibfranka` raises ImportError
    assert cli.main(["hardware", "franka", "--address", "127.0.0.1"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "pip install 'pvfc[franka]'" in line, line


def test_hardware_refuses_what_a_robot_cannot_take(tmp_path):
    from pvfc.errors import InvalidParameterError
    from pvfc.experiments.hardware import hardware_setup

    start = np.array([0.0, 0.0, 0.0, -1.57, 0.0, 1.57, 0.785])
    config = tmp_path / "sim.toml"
    config.write_text("[initial]\nq = [0, 0, 0, -1.57, 0, 1.57, 0.785]\n")
    with pytest.raises(InvalidParameterError, match=r"sim.toml: \[initial\] q is a simulation's; on a robot"):
        hardware_setup(config, start)
    config.write_text("[[force]]\nstart = 1.0\nend = 2.0\ntorque = [1, 0, 0, 0, 0, 0, 0]\n")
    with pytest.raises(InvalidParameterError, match=r"\[\[force\]\] is a simulation's"):
        hardware_setup(config, start)
    config.write_text("[controller]\ngravity_compensation = true\n")
    with pytest.raises(InvalidParameterError, match="compensates gravity itself"):
        hardware_setup(config, start)
    with pytest.raises(InvalidParameterError, match="the robot reports 6 joints"):
        hardware_setup(None, start[:6])


def test_hardware_default_circle_passes_through_the_start():
    from pvfc.experiments.hardware import hardware_setup

    start = np.array([0.1, -0.2, 0.0, -1.8, 0.0, 1.6, 0.7])
    setup = hardware_setup(None, start, duration=3.0)
    field = setup.controller.field
    np.testing.assert_allclose(field.centre, start[[1, 3]] + [0.3, 0.0], atol=1e-12)
    np.testing.assert_allclose(field.rest, start[[0, 2, 4, 5, 6]], atol=1e-12)
    np.testing.assert_allclose(field.value(start)[[0, 2, 4, 5, 6]], 0.0, atol=1e-12)  # the others held
    assert setup.duration == 3.0 and np.linalg.norm(field.value(start)) > 0.1  # on the circle, moving


def test_a_missing_visual_mesh_is_refused_before_the_run_when_an_animation_is_asked(tmp_path):
    text = Path(pvfc.robots.urdf_path("scara")).read_text()
    link2 = text.index("<geometry>", text.index('<link name="link2">'))
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(
        text[:link2]
        + '<geometry><mesh filename="meshes/gone.stl"/></geometry>'
        + text[text.index("</geometry>", link2) + 11 :]
    )
    page, out = tmp_path / "arm.html", tmp_path / "arm.npz"
    asked = [
        "run",
        "custom",
        "--urdf",
        str(urdf),
        "--duration",
        "30",
        "--no-plot",
        "--no-progress",
        "--out",
        str(out),
    ]
    refused = pvfc_command(*asked, "--html", str(page), cwd=tmp_path, timeout=120)
    assert refused.returncode == 2 and "gone.stl" in refused.stderr and "link2" in refused.stderr, (
        refused.stderr
    )
    assert len(refused.stderr.strip().splitlines()) == 1
    assert not out.exists() and not page.exists()  # refused before the 30 s run, nothing written
    # without an animation the dynamics need no mesh: the run goes ahead
    ran = pvfc_command(*asked[:4], "--duration", "0.5", *asked[6:], cwd=tmp_path, timeout=120)
    assert ran.returncode == 0 and out.exists(), ran.stderr
