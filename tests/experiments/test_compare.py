"""``pvfc run compare``: each task runs, its figures come from the recorded arrays, bad names are refused."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import pvfc_command

from pvfc.cli import main
from pvfc.errors import InvalidParameterError
from pvfc.experiments.compare import compare, make_task
from pvfc.experiments.compare_runs import (
    FIGURES,
    available,
    condition_forces,
    condition_plant,
    run_figures,
    run_one,
)
from pvfc.experiments.compare_sweep import compare_study

SHORT = 1.5  # [s] each run: the tasks settle for 1 s
ROUNDING = 1e-9  # [J] relative: energy an exact sum of held-torque work leaves to rounding
RK4 = 1e-7  # [J]: the plant's RK4 at 1 kHz against the exact energy over 1.5 s


@pytest.fixture(scope="module")
def circle():
    return make_task("circle", SHORT)


@pytest.fixture(scope="module")
def dccl_run(circle):
    return run_one(circle, "dccl", "nominal")


@pytest.mark.parametrize("task", ["circle", "lasa", "figure-eight"])
def test_the_compare_scenario_runs_each_task_and_gives_every_figure(task):
    output = compare(task=task, controller="dccl", duration=SHORT, progress=False)
    assert output.result.t[-1] == pytest.approx(SHORT)
    for figure in FIGURES:
        assert f"dccl_{figure}" in output.metrics
    # DCCL tracks the field's own motion: it stays near the path it is given, after a second
    assert output.metrics["dccl_max_contour_error"] < 0.05
    assert output.metrics["dccl_peak_torque"] > 0.0


def test_all_controllers_run_on_one_plant_and_the_arrays_keep_each(tmp_path, circle):
    output = compare(task="circle", duration=SHORT, progress=False)
    names = available()
    assert {"pvfc", "dccl"} <= set(names)
    for name in names:
        assert np.isfinite(output.metrics[f"{name}_mean_contour_error"])
    path = output.save(tmp_path / "compare.npz")
    with np.load(path) as arrays:
        assert arrays["dccl_q"].shape == arrays["q"].shape  # the first controller's run is the main one
    assert "DCCL" in output.text["table.txt"] and "PVFC" in output.text["table.txt"]


def test_the_wall_task_adds_mujocos_contact_figures_and_pvfc_pushes_least():
    """Against the rigid wall: every controller touches it; PVFC presses least and creates nothing."""
    output = compare(task="wall", progress=False)
    metrics = output.metrics
    for name in available():
        assert metrics[f"{name}_peak_contact_force"] > 0.0  # [N]: MuJoCo's contact happened
        assert metrics[f"{name}_mean_contact_force"] <= metrics[f"{name}_peak_contact_force"]
    assert metrics["pvfc_mean_contact_force"] < 0.1 * metrics["dccl_mean_contact_force"]
    assert metrics["pvfc_energy_created"] <= ROUNDING * 5.0  # Ē = 5 J: its flywheel paid every push
    assert metrics["dccl_energy_created"] > 1.0  # [J]: the tracker made what it pushed with
    assert "peak F" in output.text["table.txt"]


def test_the_command_writes_the_runs_and_the_figures(tmp_path):
    """``pvfc run compare --task circle --controller dccl --out FILE.npz``: the arrays, the metrics, the table."""
    out = tmp_path / "compare.npz"
    result = pvfc_command(
        "run", "compare", "--task", "circle", "--controller", "dccl", "--condition", "payload",
        "--duration", str(SHORT), "--out", str(out), "--no-plot", "--no-progress",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "DCCL" in result.stdout and "condition payload" in result.stdout
    with np.load(out) as data:
        meta = json.loads(str(data["meta"]))
        q, tau = data["q"], data["tau"]
    assert meta["condition"] == "payload" and meta["controllers"] == ["dccl"]
    np.testing.assert_allclose(meta["metrics"]["dccl_peak_torque"], np.abs(tau).max(), rtol=1e-12)
    assert q.shape == (int(round(SHORT * 1000)) + 1, 2)  # every 1 kHz period recorded
    assert (tmp_path / "compare_table.txt").read_text().count("DCCL") == 1
    from pvfc.simulation import load_runs

    assert list(load_runs(out)) == ["dccl"]  # the main run named by its controller, not "compare"


def test_figures_are_those_of_the_recorded_arrays(circle, dccl_run):
    """Each figure recomputed from t, q, v, τ: the path distance, the speed, Σ τₖᵀΔqₖ, max |τ|."""
    figures = run_figures(circle, dccl_run).values
    t, q, v, tau = dccl_run.t, dccl_run.q, dccl_run.v, dccl_run.tau
    window = t >= circle.settle
    radial = np.abs(np.hypot(q[:, 0], q[:, 1]) - 1.0)
    np.testing.assert_allclose(figures["mean_contour_error"], radial[window].mean(), rtol=1e-12)
    np.testing.assert_allclose(figures["max_contour_error"], radial[window].max(), rtol=1e-12)
    speed = np.hypot(v[:, 0], v[:, 1])
    np.testing.assert_allclose(figures["speed_error"], np.abs(speed[window] - 1.0).mean(), rtol=1e-12)
    np.testing.assert_allclose(figures["peak_torque"], np.abs(tau).max(), rtol=1e-12)
    # every period is recorded: τₖ is held over [tₖ, tₖ₊₁], so the work is Σ τₖᵀ(qₖ₊₁ − qₖ), exactly
    work = np.concatenate([[0.0], np.cumsum(np.einsum("ij,ij->i", tau[:-1], np.diff(q, axis=0)))])
    np.testing.assert_allclose(figures["energy_created"], work.max(), rtol=ROUNDING)


def test_a_controller_without_storage_shows_the_energy_it_gave_as_created(circle, dccl_run):
    """DCCL has no storage: on the exact plant, what it created is the robot's kinetic energy, ½q̇ᵀM(q)q̇."""
    created = run_figures(circle, dccl_run).created
    kinetic = np.array(
        [0.5 * v @ circle.robot.mass_matrix(q) @ v for q, v in zip(dccl_run.q, dccl_run.v, strict=True)]
    )
    np.testing.assert_allclose(created, kinetic - kinetic[0], atol=RK4)
    assert run_figures(circle, dccl_run).values["energy_created"] > 0.5  # [J]: it accelerated the arm


def test_pvfc_pushed_creates_only_what_its_speed_regulation_books(circle):
    """Pushed, PVFC's coupling creates nothing: its created energy is the regulation's (45), on purpose."""
    result = run_one(circle, "pvfc", "pushes")
    figures = run_figures(circle, result)
    assert result.external_work[-1] != 0.0  # the pushes did work, which is not the controller's
    report = result.meta["energy_report"]
    scale = float(result.energy.max())
    assert abs(report["coupling"]) <= ROUNDING * scale
    np.testing.assert_allclose(figures.created[-1], report["regulation"], atol=ROUNDING * scale)
    dccl = run_figures(circle, run_one(circle, "dccl", "pushes")).values
    assert dccl["energy_created"] > 10 * figures.values["energy_created"]


def test_hardware_effects_show_as_energy_created_where_the_exact_plant_shows_none():
    """PVFC without regulation on the wall: its flywheel pays on measured positions, the plant applies late."""
    wall = make_task("wall")
    exact = run_figures(wall, run_one(wall, "pvfc", "nominal")).values
    hardware = run_one(wall, "pvfc", "hardware")
    assert exact["energy_created"] <= ROUNDING * wall.energy
    created = run_figures(wall, hardware).values["energy_created"]
    assert created > 1e-3  # [J]: delay, lag, quantization and ripple on the true motion
    report = hardware.meta["energy_report"]
    assert abs(report["coupling"]) <= ROUNDING * wall.energy  # not the law's: the plant's actuators
    assert report["plant_clipping"] > 0.5 * created


def test_the_conditions_build_the_plants_they_name(circle):
    robot, q, v = circle.robot, np.array([0.3, 0.7]), np.array([0.2, -0.1])
    nominal = robot.mass_matrix(q)
    heavier = condition_plant("inertia-1.2", circle).robot.mass_matrix(q)
    np.testing.assert_allclose(heavier, 1.2 * nominal, rtol=1e-12)  # every link's inertia × 1.2
    payload = condition_plant("payload", circle)
    assert payload.kinetic_energy(q, v) > condition_plant("nominal", circle).kinetic_energy(q, v)
    assert condition_plant("hardware", circle).delays_torque
    pushes = condition_forces("pushes", 6.0)
    assert [window.start for window in pushes] == pytest.approx([2.4, 4.2])
    assert condition_forces("nominal", 6.0) == []


@pytest.mark.parametrize(
    ("keyword", "value", "hint"),
    [
        ("task", "circel", "circle"),
        ("controller", "pfvc", "pvfc"),
        ("condition", "inertia-0.9", "inertia-0.8"),
    ],
)
def test_a_bad_name_is_refused_by_name(keyword, value, hint):
    with pytest.raises(InvalidParameterError, match=rf"--{keyword} '{value}'.*{hint}"):
        compare(**{keyword: value}, progress=False)
    with pytest.raises(SystemExit) as refused:
        main(["run", "compare", f"--{keyword}", value])
    assert refused.value.code == 2
    with pytest.raises(InvalidParameterError, match=rf"{keyword}.*{value}"):
        compare_study().complete({keyword: value}, "compare")


def test_a_bad_duration_is_refused_by_name():
    with pytest.raises(InvalidParameterError, match="duration"):
        compare(task="circle", duration=-1.0, progress=False)
    with pytest.raises(InvalidParameterError, match="taken after 1 s"):
        compare(task="circle", controller="dccl", duration=0.5, progress=False)


@pytest.mark.parametrize(
    ("task", "duration", "match"),
    [
        ("wall", 0.3, r"the wall task's duration = 0.3 s; the wall goes at 0.8 s .* expected at least 1 s"),
        ("circle", 0.5, r"the circle task's duration = 0.5 s; its figures are taken after 1 s"),
    ],
)
def test_a_run_too_short_for_its_figures_is_refused_before_it_runs(task, duration, match):
    """The wall's overshoot once came out NaN for every controller; a sweep's case is refused as early."""
    import time

    import pvfc.sweep

    started = time.perf_counter()
    with pytest.raises(InvalidParameterError, match=match):
        compare(task=task, duration=duration, progress=False)
    assert time.perf_counter() - started < 5.0  # before any run
    sweep = {"scenario": "compare", "settings": {"task": task, "simulation.duration": duration}}
    with pytest.raises(InvalidParameterError, match=r"sweep: scenario 'compare': " + match):
        pvfc.sweep.read_sweep_config(sweep).cases()


def test_a_figure_a_controller_does_not_have_is_a_dash_in_the_table():
    from pvfc.experiments.compare import compare_table

    table = compare_table({"pvfc": {"energy_regulation": 0.5}, "dccl": {"energy_regulation": float("nan")}})
    lines = table.splitlines()
    assert lines[2].split()[-1] == "0.5" and lines[3].split()[-1] == "—" and "nan" not in table
