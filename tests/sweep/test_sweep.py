"""Sweeps: Dask rows equal serial ones, a scheduler by address, kill and resume, failures kept."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import matplotlib.image
import numpy as np
import pandas as pd
import pytest
from conftest import pvfc_command, pvfc_executable

import pvfc
import pvfc.sweep
from pvfc.sweep.plots import sweep_figure

pytest.importorskip("dask.distributed")

#: 8 cases of about 0.2 s: PVFC and DCCL on the exact plant for 1 s
SWEEP = """
scenario = "contour-speed"

[settings]
"simulation.duration" = 1.0
"plant.kind" = "exact"

[grid]
desired_speed = [1.0, 2.0]
"controller.gamma" = [0.5, 1.0]
"field.normal_gain" = [2.0, 3.0]
"""
VOLATILE = ["wall_time", "run"]  # differ between any two runs; everything else must not


def write(tmp_path: Path, text: str = SWEEP, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def stable(table: pd.DataFrame) -> pd.DataFrame:
    return table.drop(columns=VOLATILE).sort_values("key").reset_index(drop=True)


@pytest.fixture(scope="module")
def serial(tmp_path_factory) -> pd.DataFrame:
    folder = tmp_path_factory.mktemp("serial")
    return pvfc.sweep.run(write(folder), out=folder / "serial.parquet", workers=0, progress=False)


def test_a_sweep_has_one_row_per_case_with_its_settings_and_metrics(serial):
    assert len(serial) == 8 and serial["key"].is_unique and set(serial["status"]) == {"ok"}
    assert set(serial["setting.desired_speed"]) == {1.0, 2.0}
    speed = serial["setting.desired_speed"]
    # the metrics `pvfc run contour-speed` prints, per controller: DCCL tracks its timed circle
    pd.testing.assert_series_equal(serial["dccl_mean_speed"], speed, rtol=1e-2, check_names=False)
    assert (serial["pvfc_rms_contour_error"] < 1e-2).all()
    assert (serial["pvfc_speed_shortfall"].abs() < 0.05 * speed).all()
    assert serial["pvfc_rms_contour_error"].nunique() == 8  # every swept setting reaches the run


def test_local_cluster_rows_equal_serial_rows(serial, tmp_path):
    distributed = pvfc.sweep.run(write(tmp_path), out=tmp_path / "dask.parquet", workers=2, progress=False)
    pd.testing.assert_frame_equal(stable(distributed), stable(serial))
    pd.testing.assert_frame_equal(stable(pvfc.sweep.read_table(tmp_path / "dask.parquet")), stable(serial))


def test_a_scheduler_by_address(serial, tmp_path):
    """`pvfc sweep --scheduler`: against a `dask scheduler` and a `dask worker` started here, on loopback."""
    dask = [str(Path(sys.executable).with_name("dask"))]
    if not Path(dask[0]).exists():
        pytest.skip("the dask command is not installed")
    address_file = tmp_path / "scheduler.json"
    scheduler = subprocess.Popen(
        [
            *dask,
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(address_file),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not address_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(address_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        worker = subprocess.Popen(
            [
                *dask,
                "worker",
                address,
                "--nworkers",
                "1",
                "--nthreads",
                "1",
                "--no-dashboard",
                "--host",
                "127.0.0.1",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        out = tmp_path / "remote.csv"
        result = pvfc_command(
            "sweep", str(write(tmp_path)), "--scheduler", address, "--out", str(out), "--no-progress"
        )
        assert result.returncode == 0, result.stderr
        assert "8 cases (0 failed)" in result.stdout
        pd.testing.assert_frame_equal(stable(pvfc.sweep.read_table(out)), stable(serial), check_dtype=False)
    finally:
        for process in (worker, scheduler):
            if process is not None:
                process.terminate()
                process.wait(timeout=30)


def test_a_killed_sweep_resumes_without_running_a_case_twice(tmp_path):
    config = write(
        tmp_path,
        SWEEP.replace('"field.normal_gain" = [2.0, 3.0]', '"field.normal_gain" = [1.0, 2.0, 3.0, 4.0]'),
    )
    out = tmp_path / "results.csv"
    argv = [
        str(Path(sys.executable).with_name("pvfc")),
        "sweep",
        str(config),
        "--out",
        str(out),
        "--workers",
        "0",
        "--no-progress",
    ]
    first = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not out.exists() or len(pvfc.sweep.read_table(out)) < 3):
        time.sleep(0.05)
    first.send_signal(signal.SIGKILL)
    first.wait(timeout=30)
    before = pvfc.sweep.read_table(out)
    assert 3 <= len(before) < 16  # killed part-way, the finished rows kept
    result = pvfc_command(*argv[1:])
    assert result.returncode == 0, result.stderr
    after = pvfc.sweep.read_table(out)
    assert len(after) == 16 and after["key"].is_unique and set(after["status"]) == {"ok"}
    kept = after.set_index("key").loc[before["key"], "run"]
    assert (kept.values == before["run"].values).all()  # the finished cases were not run again
    assert after["run"].nunique() == 2


def test_a_failing_case_is_recorded_and_the_sweep_goes_on(tmp_path):
    config = write(tmp_path, SWEEP.replace("[grid]\n", '[grid]\n"controller.energy" = [5.0, 0.01]\n'))
    table = pvfc.sweep.run(config, workers=0, progress=False)
    assert len(table) == 16
    failed = table[table["status"] == "failed"]
    assert len(failed) == 8 and (failed["setting.controller.energy"] == 0.01).all()
    assert failed["error"].str.startswith("EnergyTooLowError: energy Ē = 0.01 J is too small").all()
    assert (table.loc[table["status"] == "ok", "pvfc_rms_contour_error"] >= 0).all()


#: 2 cases: one of 0.5 s, one of an hour (minutes of computing) under a 3 s limit
TIME_LIMITED = """
scenario = "contour-speed"

[settings]
"plant.kind" = "exact"

[grid]
"simulation.duration" = [0.5, 3600.0]

[sweep]
case_time_limit = 3.0
"""


def test_a_case_past_its_time_limit_is_recorded_as_such_and_the_sweep_goes_on(tmp_path):
    """The hour-long case fails with the limit, here and on a Dask worker; the other is a row as usual."""
    config = write(tmp_path, TIME_LIMITED)
    pvfc.sweep.run(write(tmp_path, SWEEP, "warm.toml"), workers=0, max_cases=8, progress=False)  # compiled
    for workers in (0, 1):
        started = time.monotonic()
        table = pvfc.sweep.run(config, workers=workers, progress=False)
        assert time.monotonic() - started < 60.0  # not the hour's minutes
        long = table["setting.simulation.duration"] == 3600.0
        assert len(table) == 2 and table.loc[~long, "status"].tolist() == ["ok"]
        assert table.loc[long, "status"].tolist() == ["failed"]
        assert (
            table.loc[long, "error"]
            .str.match(r"TimeLimitError: ran past its time limit of 3 s \(at t = ")
            .all()
        )
        assert (table.loc[long, "wall_time"] < 3.0 + 3.0).all()
    # the limit given to run() wins over the file's
    table = pvfc.sweep.run(config, workers=0, progress=False, case_time_limit=1.0)
    assert (
        table.loc[table["setting.simulation.duration"] == 3600.0, "error"].str.contains("limit of 1 s").all()
    )


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (
            ('"controller.gamma"', '"controller.gama"'),
            "no setting 'controller.gama' \\(did you mean 'controller.gamma'\\?\\)",
        ),
        (("[grid]", "[gird]"), "unknown key 'gird' \\(did you mean 'grid'\\?\\)"),
        (('scenario = "contour-speed"', 'scenario = "contour-sped"'), "did you mean 'contour-speed'"),
    ],
)
def test_unknown_names_are_refused_with_the_nearest(tmp_path, edit, match):
    with pytest.raises(pvfc.InvalidParameterError, match=match):
        pvfc.sweep.read_sweep_config(write(tmp_path, SWEEP.replace(*edit))).cases()


def test_random_draws_are_seeded_and_keys_follow_the_settings(tmp_path):
    text = SWEEP + '\n[random]\nn = 3\nseed = 7\n"controller.speed_gain" = [0.2, 0.8]\n'
    cases = pvfc.sweep.read_sweep_config(write(tmp_path, text)).cases()
    again = pvfc.sweep.read_sweep_config(write(tmp_path, text, "again.toml")).cases()
    assert len(cases) == 24 and [c.key for c in cases] == [c.key for c in again]
    gains = {c.settings["controller.speed_gain"] for c in cases}
    assert len(gains) == 3 and all(0.2 <= g <= 0.8 for g in gains)
    other = pvfc.sweep.read_sweep_config(
        write(tmp_path, text.replace("seed = 7", "seed = 8"), "other.toml")
    ).cases()
    assert {c.key for c in other}.isdisjoint(c.key for c in cases)


def test_the_plot_is_a_heatmap_per_controller(serial, tmp_path):
    config = pvfc.sweep.read_sweep_config(write(tmp_path))
    path = sweep_figure(serial, config, tmp_path / "figs", "rms_contour_error")
    image = matplotlib.image.imread(path)
    assert image.shape[1] > 1.5 * image.shape[0]  # two panels side by side
    assert image.std() > 0.05
    with pytest.raises(pvfc.InvalidParameterError, match="did you mean 'rms_contour_error'"):
        sweep_figure(serial, config, tmp_path / "figs", "rms_contour_eror")


def test_the_cli_writes_the_table_and_the_figure(tmp_path):
    out, figures = tmp_path / "table.parquet", tmp_path / "figs"
    result = pvfc_command(
        "sweep",
        str(write(tmp_path)),
        "--workers",
        "0",
        "--out",
        str(out),
        "--plot",
        str(figures),
        "--no-progress",
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert result.returncode == 0, result.stderr
    assert len(pvfc.sweep.read_table(out)) == 8 and (figures / "rms_contour_error.png").is_file()


def test_the_cli_takes_a_case_time_limit_and_refuses_a_bad_one_in_a_line(tmp_path):
    config = write(tmp_path, TIME_LIMITED)
    bad = pvfc_command("sweep", str(config), "--case-time-limit", "-1", "--workers", "0", "--no-progress")
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.strip().splitlines() == [
        "pvfc: error: run: [sweep] case_time_limit = -1.0; expected a finite number of seconds > 0"
    ]
    # the hour-long case alone: it fails under the flag's limit, and a sweep whose every case failed exits 2
    long_only = write(tmp_path, TIME_LIMITED.replace("[0.5, 3600.0]", "[3600.0]"), "long.toml")
    out = tmp_path / "limited.parquet"
    limited = pvfc_command(
        "sweep",
        str(long_only),
        "--case-time-limit",
        "2",
        "--workers",
        "0",
        "--out",
        str(out),
        "--no-progress",
    )
    assert limited.returncode == 2
    assert "ran past its time limit of 2 s" in limited.stdout
    assert len(limited.stderr.strip().splitlines()) == 1
    assert limited.stderr.startswith(
        "pvfc: error: all 1 cases failed; the first: TimeLimitError: ran past its time limit of 2 s"
    )
    assert pvfc.sweep.read_table(out)["status"].tolist() == ["failed"]  # the row is kept, as any failure's


def test_an_oscillating_or_saturated_case_is_marked_and_kept_off_the_colour_scale(serial, tmp_path):
    from pvfc.sweep.plots import _flags

    config = pvfc.sweep.read_sweep_config(write(tmp_path))
    table = serial.copy()
    assert "dccl_oscillation_hz" in table and "dccl_torque_limit_fraction" in table  # the scenario's columns
    assert (_flags(table, "dccl_rms_contour_error", "rms_contour_error") == "").all()  # a steady sweep
    table.loc[table.index[0], "dccl_oscillation_hz"] = 26.0
    table.loc[table.index[1], "dccl_torque_limit_fraction"] = 0.4
    table.loc[table.index[:2], "dccl_rms_contour_error"] = 10.0  # far off the steady cases' scale
    flags = _flags(table, "dccl_rms_contour_error", "rms_contour_error")
    assert list(flags.iloc[:2]) == ["osc.", "sat."] and (flags.iloc[2:] == "").all()
    assert (_flags(table, "pvfc_rms_contour_error", "rms_contour_error") == "").all()  # per controller
    marked = matplotlib.image.imread(sweep_figure(table, config, tmp_path / "marked", "rms_contour_error"))
    plain = matplotlib.image.imread(sweep_figure(serial, config, tmp_path / "plain", "rms_contour_error"))
    assert marked.shape == plain.shape and np.abs(marked - plain).mean() > 1e-3  # hatching, labels


def test_ctrl_c_to_the_terminal_stops_a_dask_sweep_in_one_line(tmp_path):
    """The terminal's Ctrl-C reaches every process of its group: the workers, started deaf to it, print nothing.

    A worker still importing once printed its traceback beside ``pvfc: interrupted``. SIGINT goes to
    the whole group at 5 s, and again every 5 s while the sweep runs (one during the cluster's start
    is ignored by design).
    """
    config = write(tmp_path, SWEEP.replace('"simulation.duration" = 1.0', '"simulation.duration" = 60.0'))
    process = subprocess.Popen(
        [pvfc_executable(), "sweep", str(config), "--workers", "2", "--out", str(tmp_path / "t.csv")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    for wait in (5.0, 5.0, 5.0, 5.0):  # the workers started, importing pvfc or running their first cases
        time.sleep(wait)
        if process.poll() is not None:
            break
        os.killpg(process.pid, signal.SIGINT)  # a user's Ctrl-C, again while it has not stopped
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    assert "pvfc: interrupted" in stderr
