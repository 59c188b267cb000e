"""Sweep files checked before any case runs: types per setting, duplicates, caps, keys and seeds."""

from __future__ import annotations

import hashlib
import json
import os
import re
import time

import numpy as np
import pytest

import pvfc
import pvfc.errors
import pvfc.sweep
from pvfc.experiments.sweepable import sweepable

BASE = {"scenario": "contour-speed", "settings": {"simulation.duration": 1.0, "plant.kind": "exact"}}


def config(**tables):
    return pvfc.sweep.read_sweep_config({**BASE, **tables})


def refused(match: str, **tables) -> None:
    with pytest.raises(pvfc.InvalidParameterError, match=match):
        config(**tables).cases()


# ---------------------------------------------------------------------------- types per setting
@pytest.mark.parametrize(
    ("grid", "match"),
    [
        (
            {"desired_speed": [1.0, "fast"]},
            r"desired_speed = 'fast'; expected a finite number \(the default is 2.0\)",
        ),
        ({"desired_speed": [1.0, float("nan")]}, r"desired_speed = nan; expected a finite number"),
        ({"desired_speed": [float("inf")]}, r"desired_speed = inf; expected a finite number"),
        ({"controller.delay_aware": [0, 1]}, r"controller.delay_aware = 0; expected true or false"),
        ({"simulation.mode": [1]}, r"simulation.mode = 1; expected a string"),
        ({"controller.gamma": [True]}, r"controller.gamma = True; expected a finite number"),
        (
            {"plant.coulomb": [[1.0]]},
            r"plant.coulomb = \[1.0\]; expected one number \(for every joint\) or a list of 2",
        ),
        ({"plant.coulomb": [[1.0, "a"]]}, r"plant.coulomb = 'a'; expected a finite number"),
        ({"actuation.lag": [0.001, "x"]}, r"actuation.lag = \[0.001, 'x'\] mixes number and string values"),
        ({"desired_speed": []}, r"desired_speed = \[\]; expected a non-empty list"),
        ({"desired_speed": 1.0}, r"desired_speed = 1.0; expected a non-empty list"),
    ],
)
def test_a_value_of_the_wrong_type_is_refused_by_name_before_any_case_runs(tmp_path, grid, match):
    out = tmp_path / "t.parquet"
    with pytest.raises(pvfc.InvalidParameterError, match=match):
        pvfc.sweep.run({**BASE, "grid": grid}, out=out, workers=0, progress=False)
    assert not out.exists()


def test_two_task_lists_need_the_robot_s_length():
    with pytest.raises(pvfc.InvalidParameterError, match=r"initial.q = \[1.0\]; expected a list of 2 values"):
        pvfc.sweep.read_sweep_config({"scenario": "two-task", "grid": {"initial.q": [[1.0]]}}).cases()
    cases = pvfc.sweep.read_sweep_config({"scenario": "two-task", "grid": {"initial.q": [[1, 0]]}}).cases()
    assert cases[0].settings["initial.q"] == [1.0, 0.0] and isinstance(
        cases[0].settings["initial.q"][0], float
    )


def test_numbers_take_the_default_s_type():
    (case,) = config(grid={"desired_speed": [2]}).cases()
    assert case.settings["desired_speed"] == 2.0 and isinstance(case.settings["desired_speed"], float)


# ---------------------------------------------------------------------------- duplicates
@pytest.mark.parametrize("axis", [[0.5, 0.5], [1, 1.0], [-0.0, 0.0], [1.0, 2.0, 1]])
def test_a_duplicate_value_is_refused(axis):
    refused(r"\[grid\] desired_speed = .* the same value", grid={"desired_speed": axis})


@pytest.mark.parametrize(
    ("tables", "match"),
    [
        (
            {"grid": {"controller.gamma": [1.0, 2.0]}, "random": {"n": 2, "controller.gamma": [0.1, 0.2]}},
            r"'controller.gamma' is in both \[grid\] and \[random\]",
        ),
        (
            {"settings": {**BASE["settings"], "desired_speed": 1.0}, "grid": {"desired_speed": [1.0, 2.0]}},
            r"'desired_speed' is in both \[settings\] and \[grid\]",
        ),
        (
            {"random": {"n": 2, "plant.kind": [0.0, 1.0]}},
            r"'plant.kind' is in both \[settings\] and \[random\]",
        ),
        (
            {"grid": {"controller.gamma": [1.0], "controller": {"gamma": [2.0]}}},
            r"sets 'controller.gamma' twice",
        ),
    ],
)
def test_a_setting_in_two_places_is_refused_by_name(tables, match):
    refused(match, **tables)


@pytest.mark.parametrize(
    ("random", "match"),
    [
        ({"n": 3}, r"\[random\] has n or seed but no setting to draw"),
        ({"seed": 3}, r"\[random\] has n or seed but no setting to draw"),
        ({"controller.gamma": [0.5, 1.0]}, r"\[random\] n = None; expected the number of draws"),
        ({"n": 0, "controller.gamma": [0.5, 1.0]}, r"\[random\] n = 0"),
        ({"n": 2.5, "controller.gamma": [0.5, 1.0]}, r"\[random\] n = 2.5"),
        ({"n": True, "controller.gamma": [0.5, 1.0]}, r"\[random\] n = True"),
        (
            {"n": 2, "controller.gamma": [1.0, 1.0]},
            r"controller.gamma = \[1.0, 1.0\]; expected \[low, high\]",
        ),
        (
            {"n": 2, "controller.gamma": [2.0, 1.0]},
            r"controller.gamma = \[2.0, 1.0\]; expected \[low, high\]",
        ),
        ({"n": 2, "controller.gamma": [0.0, float("inf")]}, r"expected \[low, high\], finite numbers"),
        ({"n": 2, "controller.gamma": [0.0, "1"]}, r"expected \[low, high\]"),
        ({"n": 2, "seed": -1, "controller.gamma": [0.5, 1.0]}, r"\[random\] seed = -1"),
        (
            {"n": 2, "simulation.mode": [0.0, 1.0]},
            r"\[random\] simulation.mode: its default is 'sampled', not a number",
        ),
        (
            {"n": 2, "controller.gama": [0.0, 1.0]},
            r"has no setting 'controller.gama' \(did you mean 'controller.gamma'\?\)",
        ),
    ],
)
def test_random_draws_are_checked(random, match):
    refused(match, random=random)


# ---------------------------------------------------------------------------- keys and seeds
def documented_key(scenario: str, file_hash: str | None, settings: dict) -> str:
    """The key as docs/sweeps.md defines it, computed here independently of pvfc.sweep."""

    def canonical(value):
        if isinstance(value, bool):
            return value
        if isinstance(value, int | float):
            return float(value) + 0.0
        if isinstance(value, list | tuple):
            return [canonical(v) for v in value]
        return value

    text = json.dumps(
        {
            "scenario": scenario,
            "scenario_file": file_hash,
            "settings": {k: canonical(v) for k, v in settings.items()},
        },
        sort_keys=True,
        separators=(",", ":"),
        ensure_ascii=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def test_the_case_key_and_seed_follow_their_documented_definition():
    sweep = config(
        grid={"desired_speed": [1.0, 2.0]},
        random={"n": 2, "seed": 5, "controller.gamma": [0.5, 2.0], "controller.speed_gain": [0.1, 0.9]},
    )
    cases = sweep.cases()
    defaults = dict(sweepable("contour-speed").defaults)
    rng = np.random.default_rng(5)
    draws = [
        {"controller.gamma": rng.uniform(0.5, 2.0), "controller.speed_gain": rng.uniform(0.1, 0.9)}
        for _ in range(2)
    ]
    expected = []
    for speed in (1.0, 2.0):
        for draw in draws:
            settings = {**defaults, **BASE["settings"], "desired_speed": speed, **draw}
            expected.append(documented_key("contour-speed", None, settings))
    assert [case.key for case in cases] == expected
    assert [case.seed for case in cases] == [int(key[:8], 16) for key in expected]
    assert cases[1].settings["controller.gamma"] == draws[1]["controller.gamma"]


def test_equal_numbers_are_one_case():
    ints = config(grid={"desired_speed": [1, 2], "controller.gamma": [0, 1]}).cases()
    floats = config(grid={"desired_speed": [1.0, 2.0], "controller.gamma": [-0.0, 1.0]}).cases()
    assert [c.key for c in ints] == [c.key for c in floats]
    assert pvfc.sweep.case_key(
        "s", None, {"x": np.float64(1.5), "y": (np.int64(1), 2)}
    ) == pvfc.sweep.case_key("s", None, {"x": 1.5, "y": [1.0, 2.0]})
    # the defaults are in the key: giving a setting its default is the same case as leaving it out
    assert config(grid={"controller.gamma": [1.0]}).cases()[0].key == config().cases()[0].key


SCENARIO = """
[robot]
urdf = "{urdf}"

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

[simulation]
duration = 0.5
"""


def test_editing_a_custom_scenario_file_changes_every_key(tmp_path):
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(SCENARIO.format(urdf=pvfc.robots.urdf_path("scara")))
    sweep = pvfc.sweep.read_sweep_config(
        {"scenario": "custom", "config": str(scenario), "grid": {"controller.gamma": [0.5, 1.0]}}
    )
    before = [c.key for c in sweep.cases()]
    file_hash = hashlib.sha256(scenario.read_bytes()).hexdigest()
    defaults = dict(sweepable("custom", scenario).defaults)
    assert before[0] == documented_key("custom", file_hash, {**defaults, "controller.gamma": 0.5})
    scenario.write_text(scenario.read_text().replace("radius = 1.0", "radius = 0.8"))
    after = [c.key for c in sweep.cases()]
    assert set(after).isdisjoint(before)


def test_a_custom_scenario_needs_its_file():
    with pytest.raises(pvfc.InvalidParameterError, match="config = 'x.toml' is for scenario = \"custom\""):
        pvfc.sweep.read_sweep_config({"scenario": "two-task", "config": "x.toml"})
    with pytest.raises(pvfc.PVFCError, match="missing.toml"):
        pvfc.sweep.read_sweep_config({"scenario": "custom", "config": "missing.toml"}).cases()


# ---------------------------------------------------------------------------- caps
def test_a_huge_grid_is_refused_without_being_expanded():
    axis = [float(i) for i in range(1, 1001)]
    sweep = config(grid={"controller.gamma": axis, "field.normal_gain": axis})
    started = time.perf_counter()
    with pytest.raises(
        pvfc.InvalidParameterError, match="expands to 1000000 cases, more than the cap of 10000"
    ):
        sweep.cases()
    assert time.perf_counter() - started < 0.05
    with pytest.raises(pvfc.InvalidParameterError, match="expands to 1000000000 cases"):
        config(random={"n": 10**9, "controller.gamma": [0.5, 1.0]}).cases()


def test_the_cap_has_an_explicit_override():
    grid = {"controller.gamma": [1.0, 2.0, 3.0]}
    with pytest.raises(pvfc.InvalidParameterError, match="3 cases, more than the cap of 2"):
        config(grid=grid, sweep={"max_cases": 2}).cases()
    assert len(config(grid=grid, sweep={"max_cases": 3}).cases()) == 3
    assert len(config(grid=grid, sweep={"max_cases": 2}).cases(max_cases=3)) == 3
    with pytest.raises(pvfc.InvalidParameterError, match="more than the cap of 2"):
        pvfc.sweep.run({**BASE, "grid": grid}, workers=0, max_cases=2, progress=False)
    for bad in (0, -1, 2.5, True, "many"):
        with pytest.raises(pvfc.InvalidParameterError, match="max_cases"):
            config(grid=grid, sweep={"max_cases": bad})


@pytest.mark.parametrize("bad", [0, -1.0, float("inf"), True, "600"])
def test_the_case_time_limit_is_a_positive_number_of_seconds(bad):
    assert config(sweep={"case_time_limit": 600}).case_time_limit == 600.0
    assert config().case_time_limit is None  # no limit unless asked
    with pytest.raises(
        pvfc.InvalidParameterError, match=rf"\[sweep\] case_time_limit = {re.escape(repr(bad))}; expected"
    ):
        config(sweep={"case_time_limit": bad})


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"workers": 1000}, r"workers = 1000; expected 0 \(here, serially\) to \d+"),
        ({"workers": -1}, r"workers = -1; expected 0"),
        ({"workers": 1.5}, r"workers = 1.5; expected a whole number"),
        ({"workers": True}, r"workers = True; expected a whole number"),
        ({"workers": 1, "scheduler": "tcp://127.0.0.1:1"}, r"give one or the other"),
        ({"scheduler": ""}, r"scheduler = ''; expected an address"),
        ({"worker_timeout": 0}, r"worker_timeout = 0"),
        (
            {"case_time_limit": -5.0},
            r"run: \[sweep\] case_time_limit = -5.0; expected a finite number of seconds > 0",
        ),
        ({"case_time_limit": "1 h"}, r"case_time_limit = '1 h'"),
        ({"retry_failed": "yes"}, r"retry_failed = 'yes'"),
    ],
)
def test_run_options_are_checked_before_anything_starts(tmp_path, options, match):
    started = time.perf_counter()
    with pytest.raises(pvfc.InvalidParameterError, match=match):
        pvfc.sweep.run(BASE, out=tmp_path / "t.parquet", progress=False, **options)
    assert time.perf_counter() - started < 5 and not (tmp_path / "t.parquet").exists()


def test_the_worker_bound_is_this_machine_s_cpus():
    assert 1 <= pvfc.sweep.max_workers() <= (os.cpu_count() or 1)


# ---------------------------------------------------------------------------- the file itself
@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("scenario = ", r"is not valid TOML"),
        ("this is not toml at all\n", r"is not valid TOML"),
        ('scenario = "two-task"\n[grdi]\n', r"unknown key 'grdi' \(did you mean 'grid'\?\)"),
        ('scenario = "two-task"\n[plot]\nmetrc = "x"\n', r"\[plot\] unknown key 'metrc'"),
        (
            'scenario = "two-task"\n[sweep]\nmax_case = 3\n',
            r"\[sweep\] unknown key 'max_case' \(did you mean 'max_cases'\?\)",
        ),
        ("scenario = 3\n", r"scenario = 3; expected a scenario's name"),
        ('scenario = ["two-task"]\n', r"expected a scenario's name"),
        ('scenario = "two-task"\nsettings = 3\n', r"settings = 3; expected a table, \[settings\]"),
        ('scenario = "two-task"\ngrid = [1]\n', r"grid = \[1\]; expected a table"),
        ('scenario = "two-task"\nrandom = "x"\n', r"random = 'x'; expected a table"),
        ('scenario = "two-task"\nplot = 1\n', r"plot = 1; expected a table"),
        ('scenario = "two-task"\n[plot]\nmetric = 3\n', r"\[plot\] metric = 3"),
        ('scenario = "two-task"\n[plot]\naxes = "x"\n', r"\[plot\] axes = 'x'"),
        ('scenario = "two-task"\n[plot]\naxes = ["x"]\n', r"the sweep has no \[grid\]"),
        ('scenario = "two-task"\n[plot]\naxes = ["x", "x"]\n', r"names one setting twice"),
        ('scenario = "two-task"\n[plot]\naxes = ["x", "y", "z"]\n', r"expected a list of one or two"),
        (
            'scenario = "two-task"\n[grid]\n"simulation.duration" = 1979-05-27\n',
            r"a date is no setting's value",
        ),
        (
            'scenario = "two-task"\n[grid]\n"simulation.duration" = [1979-05-27]\n',
            r"a date is no setting's value|expected",
        ),
        ('scenario = "two-task"\nconfig = 3\n', r"config = 3; expected a scenario file's path"),
        ("[grid]\nx = [1]\n", r"no scenario"),
        ('scenario = "two-task"\n[grid]\n"ünï.cödé" = [1]\n', r"has no setting 'ünï.cödé'"),
        ('scenario = "two-task"\n[grid]\n"" = [1]\n', r"has no setting ''"),
        (
            'scenario = "two-task"\n[settings]\n"controller.gamma" = nan\n',
            r"controller.gamma = nan; expected a finite",
        ),
        (
            'scenario = "two-task"\n[grid]\n"controller.gamma" = [-inf, 1.0]\n',
            r"controller.gamma = -inf; expected a finite",
        ),
    ],
)
def test_a_bad_file_is_one_clear_error(tmp_path, text, match):
    path = tmp_path / "sweep.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(pvfc.InvalidParameterError, match=match):
        pvfc.sweep.read_sweep_config(path).cases()


def test_a_file_that_is_not_one_is_refused(tmp_path):
    with pytest.raises(pvfc.InvalidParameterError, match="is a folder"):
        pvfc.sweep.read_sweep_config(tmp_path)
    with pytest.raises(pvfc.errors.ResourceNotFoundError, match="does not exist"):
        pvfc.sweep.read_sweep_config(tmp_path / "none.toml")
    binary = tmp_path / "b.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(pvfc.InvalidParameterError, match="cannot be read"):
        pvfc.sweep.read_sweep_config(binary)
    with pytest.raises(pvfc.InvalidParameterError, match="expected a TOML file's path"):
        pvfc.sweep.read_sweep_config(3)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("scenario", "settings", "match"),
    [
        (
            "contour-speed",
            {"setting": "hardware", "actuation.delay_samples": 2.5},
            r"sweep: scenario 'contour-speed': delay_samples = 2.5; expected a whole number",
        ),
        (
            "outage",
            {"setting": "hardware", "sensing.velocity_cutoff": 0.0},
            r"velocity_cutoff = 0.0; expected a number > 0",
        ),
        (
            "contour-speed",
            {"setting": "hardware", "sensing.counts_per_revolution": 0},
            r"counts_per_revolution = 0; expected a whole number from 1",
        ),
        (
            "contour-push",
            {"setting": "hardware"},
            r"setting = 'hardware' \(sensing and actuation effects\) cannot be pushed",
        ),
        (
            "contour-speed",
            {"simulation.duration": 3.0, "simulation.settle": 2.9},
            r"simulation.settle = 2.9 s with simulation.duration = 3 s; .* expected settle ≤ 1.5 s",
        ),
    ],
)
def test_what_the_run_would_refuse_is_refused_before_any_case_runs(scenario, settings, match):
    """A value each case would fail on (a whole sweep of failed rows) is one error naming the file, at once."""
    with pytest.raises(pvfc.InvalidParameterError, match=match):
        pvfc.sweep.read_sweep_config({"scenario": scenario, "settings": settings}).cases()
