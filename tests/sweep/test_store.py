"""The results table as a store: marked, refused when foreign or damaged, locked, never losing a row."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from conftest import pvfc_command

import pvfc
import pvfc.errors
import pvfc.sweep

#: 2 cases of about 0.1 s: PVFC and DCCL on the exact plant for 0.5 s
SWEEP = """
scenario = "contour-speed"

[settings]
"simulation.duration" = 0.5
"simulation.settle" = 0.2
"plant.kind" = "exact"

[grid]
desired_speed = [1.0, 2.0]
"""


def write(tmp_path: Path, text: str = SWEEP, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def sweep(tmp_path: Path, out: Path, text: str = SWEEP, **options) -> pd.DataFrame:
    return pvfc.sweep.run(write(tmp_path, text), out=out, workers=0, progress=False, **options)


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_a_sweep_marks_its_table_and_reads_it_back(tmp_path, suffix):
    out = tmp_path / f"t{suffix}"
    table = sweep(tmp_path, out)
    assert len(table) == 2 and set(table["status"]) == {"ok"}
    if suffix == ".parquet":
        assert b"pvfc.sweep" in pq.read_schema(out).metadata
    else:
        assert out.read_text().startswith('# pvfc.sweep {"format": 1, "scenario": "contour-speed"}\n')
    back = pvfc.sweep.read_table(out)
    pd.testing.assert_frame_equal(
        back.drop(columns="wall_time"), table.drop(columns="wall_time"), check_dtype=False
    )


def test_a_parquet_file_the_sweep_did_not_write_is_refused_and_left_alone(tmp_path):
    out = tmp_path / "mine.parquet"
    pq.write_table(pa.table({"key": ["a"], "status": ["ok"], "error": [""], "precious": [1.0]}), out)
    before = out.read_bytes()
    with pytest.raises(
        pvfc.errors.ResultsTableError,
        match=r"mine.parquet' was not written by a pvfc sweep.*choose another --out",
    ):
        sweep(tmp_path, out)
    assert out.read_bytes() == before


def test_a_foreign_csv_is_refused_not_a_key_error(tmp_path):
    out = tmp_path / "data.csv"
    out.write_text("a,b\n1,2\n")
    with pytest.raises(pvfc.errors.ResultsTableError, match=r"data.csv' was not written by a pvfc sweep"):
        sweep(tmp_path, out)
    assert out.read_text() == "a,b\n1,2\n"
    with pytest.raises(pvfc.errors.ResultsTableError, match="not written by a pvfc sweep"):
        pvfc.sweep.read_table(out)


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_a_damaged_table_is_named_with_what_to_do(tmp_path, suffix):
    out = tmp_path / f"t{suffix}"
    sweep(tmp_path, out)
    data = out.read_bytes()
    if suffix == ".parquet":
        out.write_bytes(data[: len(data) // 2])  # truncated: a full disk, a copy cut short
        match = r"t.parquet' is not a readable Parquet table .*delete the file"
    else:
        lines = out.read_text().splitlines()
        out.write_text("\n".join([lines[0], "x,y", "1,2"]) + "\n")  # marked, but not a sweep's columns
        match = r"t.csv' is damaged: it lacks the column\(s\) key, status, error"
    with pytest.raises(pvfc.errors.ResultsTableError, match=match):
        pvfc.sweep.read_table(out)
    with pytest.raises(pvfc.errors.ResultsTableError, match=match):
        sweep(tmp_path, out)


@pytest.mark.parametrize("kept", [20, -200])
def test_a_csv_cut_mid_row_is_refused_and_left_alone(tmp_path, kept):
    """Cut early in the last row (its key cut) or late (its metrics cut): pandas would keep it with NaNs."""
    out = tmp_path / "t.csv"
    sweep(tmp_path, out)
    text = out.read_text()
    start = text.rindex("\n", 0, len(text) - 1) + 1
    cut = text[: start + kept] if kept > 0 else text[:kept]
    assert start < len(cut) < len(text)  # inside the last row
    out.write_text(cut)
    with pytest.raises(pvfc.errors.ResultsTableError, match=r"t.csv' is damaged: its last row is cut"):
        sweep(tmp_path, out)
    assert out.read_text() == cut
    out.write_text(cut + "\n")  # a line end after the cut: the row's cells are too few
    with pytest.raises(
        pvfc.errors.ResultsTableError, match=r"t.csv' is damaged: row 2 has \d+ cells, the header \d+"
    ):
        sweep(tmp_path, out)


def test_an_empty_or_garbage_parquet_is_refused(tmp_path):
    for content in (b"", b"PAR1" + b"\0" * 40, os.urandom(300)):
        out = tmp_path / "g.parquet"
        out.write_bytes(content)
        with pytest.raises(pvfc.errors.ResultsTableError, match="g.parquet' is not a readable Parquet table"):
            sweep(tmp_path, out)


def test_a_table_of_another_scenario_is_refused(tmp_path):
    out = tmp_path / "t.parquet"
    sweep(tmp_path, out)
    other = 'scenario = "two-task"\n[settings]\n"simulation.duration" = 0.5\n'
    with pytest.raises(
        pvfc.errors.ResultsTableError, match=r"holds a sweep of scenario 'contour-speed', not 'two-task'"
    ):
        sweep(tmp_path, out, other)


def test_a_grown_grid_keeps_the_old_rows_and_runs_only_the_new_cases(tmp_path):
    out = tmp_path / "t.parquet"
    first = sweep(tmp_path, out)
    grown = sweep(tmp_path, out, SWEEP.replace("[1.0, 2.0]", "[1, 2, 3]"))  # 1 == 1.0: the same cases
    assert len(grown) == 3 and grown["key"].is_unique and grown["run"].nunique() == 2
    kept = grown.set_index("key").loc[first["key"]]
    assert (kept["run"] == first["run"].iloc[0]).all()
    shrunk = sweep(tmp_path, out, SWEEP.replace("[1.0, 2.0]", "[3.0]"))
    assert len(shrunk) == 3  # rows of cases no longer in the file are kept, never dropped
    assert len(pvfc.sweep.read_table(out)) == 3


def test_failed_cases_rerun_only_when_asked(tmp_path):
    out = tmp_path / "t.csv"
    text = SWEEP.replace("[grid]\n", '[grid]\n"controller.energy" = [5.0, 0.01]\n')  # 0.01 J: too low
    first = sweep(tmp_path, out, text)
    assert list(first["status"]).count("failed") == 2
    again = sweep(tmp_path, out, text)
    assert list(again["run"]) == list(first["run"])  # nothing reran
    retried = sweep(tmp_path, out, text, retry_failed=True)
    assert len(retried) == 4 and retried["key"].is_unique
    rerun = retried.set_index("key")["run"] != first.set_index("key")["run"]
    assert set(retried.set_index("key").loc[rerun, "status"]) == {"failed"} and rerun.sum() == 2
    from_file = sweep(tmp_path, out, text + "\n[sweep]\nretry_failed = true\n")
    assert set(from_file["run"]) & set(retried["run"]) == {first["run"].iloc[0]}


def test_a_table_in_use_is_refused_naming_the_holder(tmp_path):
    out = tmp_path / "t.parquet"
    with pvfc.sweep.lock_table(out):
        started = time.perf_counter()
        result = pvfc_command(
            "sweep", str(write(tmp_path)), "--out", str(out), "--workers", "0", "--no-progress"
        )
        assert result.returncode == 2
        assert f"is in use by another sweep (pid {os.getpid()})" in result.stderr
        assert result.stderr.count("\n") == 1 and time.perf_counter() - started < 60
    assert not out.exists()
    assert len(sweep(tmp_path, out)) == 2  # the lock is released with the block


def test_two_sweeps_started_at_once_on_one_table_lose_no_row(tmp_path):
    text = SWEEP.replace("[1.0, 2.0]", "[1.0, 1.5, 2.0, 2.5]")
    config, out = write(tmp_path, text), tmp_path / "shared.parquet"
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
    processes = [
        subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)
    ]
    results = [(p.wait(timeout=300), *p.communicate()) for p in processes]
    for code, _, stderr in results:
        assert code == 0 or (code == 2 and "is in use by another sweep (pid" in stderr), stderr
    assert any(code == 0 for code, _, _ in results)
    table = pvfc.sweep.read_table(out)
    assert len(table) == 4 and table["key"].is_unique and set(table["status"]) == {"ok"}
    assert table["run"].nunique() == 1  # no case ran twice


def test_out_paths_that_cannot_be_a_table(tmp_path):
    (tmp_path / "folder.parquet").mkdir()
    with pytest.raises(pvfc.errors.ResultsTableError, match="folder.parquet' is a folder"):
        sweep(tmp_path, tmp_path / "folder.parquet")
    with pytest.raises(pvfc.InvalidParameterError, match=r"expected a .parquet or .csv file name"):
        sweep(tmp_path, tmp_path / "t.txt")
    nested = tmp_path / "new" / "folder" / "t.PARQUET"
    assert len(sweep(tmp_path, nested)) == 2 and len(pvfc.sweep.read_table(nested)) == 2


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_folder_is_refused_before_any_case_runs(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        started = time.perf_counter()
        with pytest.raises(pvfc.errors.OutputError, match=r"cannot write the results table .*ro/t.parquet"):
            sweep(tmp_path, folder / "t.parquet")
        assert time.perf_counter() - started < 1
    finally:
        folder.chmod(0o700)


def test_an_unwritable_table_is_refused_before_any_case_runs(tmp_path, monkeypatch):
    def no_case(*args, **kwargs):
        raise AssertionError("a case ran")

    monkeypatch.setattr(pvfc.sweep.runner, "run_case", no_case)
    (tmp_path / "file").write_text("")
    with pytest.raises(pvfc.errors.OutputError, match=r"cannot write the results table .*file/t.parquet"):
        sweep(tmp_path, tmp_path / "file" / "t.parquet")


def test_the_plot_of_a_metric_that_does_not_exist(tmp_path):
    from pvfc.sweep.plots import sweep_figure

    out = tmp_path / "t.parquet"
    table = sweep(tmp_path, out, SWEEP.replace("[1.0, 2.0]", '[1.0, 2.0]\n"field.normal_gain" = [2.0, 3.0]'))
    config = pvfc.sweep.read_sweep_config(tmp_path / "sweep.toml")
    with pytest.raises(pvfc.InvalidParameterError, match="the sweep has no metric 'speed' \\(did you mean"):
        sweep_figure(table, config, tmp_path / "figs", "speed")
    # a row's bookkeeping is not a metric: neither plotted nor offered (an 'error' was offered for 'eror')
    for column in ("status", "error", "key", "seed", "run"):
        with pytest.raises(
            pvfc.InvalidParameterError, match="its table is kept, so plotting another"
        ) as refused:
            sweep_figure(table, config, tmp_path / "figs", column)
        offered = re.search(r"\((?:expected one of|did you mean) ([^)]*)\)", str(refused.value))
        assert offered is not None, refused.value
        names = {name.strip(" '?") for name in offered.group(1).split(",")}
        if "expected one of" in offered.group(0):  # the list: the metrics are offered
            assert "rms_contour_error" in names
        assert not names & {"status", "error", "key", "seed", "run"}, names
    failed = table.assign(status="failed")
    with pytest.raises(pvfc.InvalidParameterError, match="no case of the sweep succeeded"):
        sweep_figure(failed, config, tmp_path / "figs", "rms_contour_error")


@pytest.mark.parametrize(
    ("text", "options", "match"),
    [
        (SWEEP, ["--workers", "1000"], r"workers = 1000; expected 0 \(here, serially\) to \d+"),
        (SWEEP, ["--workers", "-3"], r"workers = -3"),
        ("scenario = [", [], r"is not valid TOML"),
        (
            SWEEP.replace("[1.0, 2.0]", '[1.0, "2"]'),
            [],
            r"\[grid\] desired_speed = '2'; expected a finite number",
        ),
        (SWEEP, ["--metric", "nonesuch", "--plot", "FIGS"], r"the sweep has no metric 'nonesuch'"),
    ],
)
def test_the_cli_gives_one_line_for_bad_input(tmp_path, text, options, match):
    options = [str(tmp_path / "figs") if o == "FIGS" else o for o in options]
    out = tmp_path / "t.parquet"
    result = pvfc_command(
        "sweep",
        str(write(tmp_path, text)),
        "--out",
        str(out),
        "--no-progress",
        *options,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert re.search(match, result.stderr), result.stderr


def test_the_cli_flags_raise_the_case_cap_and_rerun_failed_cases(tmp_path):
    text = SWEEP.replace("[grid]\n", '[grid]\n"controller.energy" = [5.0, 0.01]\n')  # 4 cases, 2 fail
    config, out = write(tmp_path, text), tmp_path / "t.parquet"
    base = ["sweep", str(config), "--out", str(out), "--workers", "0", "--no-progress"]
    capped = pvfc_command(*base, "--max-cases", "3")
    assert capped.returncode == 2 and "4 cases, more than the cap of 3" in capped.stderr
    assert not out.exists()
    assert pvfc_command(*base, "--max-cases", "4").returncode == 0
    first = pvfc.sweep.read_table(out).set_index("key")["run"]
    assert pvfc_command(*base).returncode == 0  # nothing to do: every case has a row
    assert (pvfc.sweep.read_table(out).set_index("key")["run"] == first).all()
    assert pvfc_command(*base, "--retry-failed").returncode == 0
    table = pvfc.sweep.read_table(out).set_index("key")
    rerun = table["run"] != first.loc[table.index]
    assert set(table.loc[rerun, "status"]) == {"failed"} and rerun.sum() == 2


def test_the_command_reports_and_plots_its_own_cases_of_a_shared_table(tmp_path):
    """Two sweep files into one table: the second's summary, exit status and figure are its own.

    Its summary said 4 cases for a 2-case file, and its heatmap averaged the other file's runs in.
    """
    out = tmp_path / "t.csv"
    assert (
        pvfc_command(
            "sweep", str(write(tmp_path)), "--out", str(out), "--workers", "0", "--no-progress"
        ).returncode
        == 0
    )
    other = SWEEP.replace('"plant.kind" = "exact"', '"plant.kind" = "exact"\n"controller.gamma" = 2.0')
    result = pvfc_command(
        "sweep", str(write(tmp_path, other, "other.toml")), "--out", str(out), "--workers", "0", "--no-progress",
        "--plot", str(tmp_path / "figs"), env={**os.environ, "MPLBACKEND": "Agg"},
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "sweep contour-speed: 2 cases (0 failed)" in result.stdout
    assert "the table also keeps 2 rows of other sweeps" in result.stdout
    assert len(pvfc.sweep.read_table(out)) == 4  # both files' rows are kept


def test_a_setting_written_as_a_number_and_as_a_list_plots_in_numeric_order(tmp_path):
    """One table, two sweeps: plant.coulomb as numbers and as a per-joint list. On disk the column
    reads as text ("10.0" before "2.0"), and numbers mixed with text did not sort: the axis is
    the numbers in order, then the lists."""
    from matplotlib import pyplot as plt

    from pvfc.sweep.plots import _ordered

    mixed = pd.Series(["10.0", "0.0", 2.0, "[1.0, 0.5]", "2.0"])
    ordered = _ordered(mixed)
    assert list(ordered.cat.categories) == [0.0, 2.0, 10.0, "[1.0, 0.5]"]
    assert ordered.tolist() == [10.0, 0.0, 2.0, "[1.0, 0.5]", 2.0]
    plt.close("all")
