"""The batch API and the CLI's last line of defence, probed as a careless or hostile caller would."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc import cli
from pvfc.arguments import finite_number, positive_integer, whole_number
from pvfc.control.batch import torque_batch
from pvfc.control.fixed_rate_batch import FixedRateFlywheels
from pvfc.errors import CompileCacheWarning, OutputError
from pvfc.fields import TwoTaskField


@pytest.fixture(scope="module")
def controller():
    return pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)


@pytest.mark.parametrize(
    ("velocities", "error", "words"),
    [
        (["a", "b"], pvfc.InvalidParameterError, "flywheel_velocities holds strings such as 'a'"),
        (np.zeros((2, 2)), pvfc.DimensionError, r"flywheel_velocities has shape \(2, 2\); expected \(N,\)"),
        ([0.0, np.nan, np.inf], pvfc.NonFiniteError, r"flywheel_velocities\[1\] = nan"),
        ([True, False], pvfc.InvalidParameterError, "holds booleans"),
        ([[1.0], [2.0, 3.0]], pvfc.DimensionError, "not an array of numbers"),
    ],
)
def test_batch_flywheels_refuse_bad_velocities_by_name(controller, velocities, error, words):
    with pytest.raises(error, match=words):
        FixedRateFlywheels(controller.law, velocities)


def test_batch_flywheels_take_fortran_order_and_lists_as_c_ordered_floats(controller, rng):
    Q, V = rng.normal(size=(4, 2)), rng.normal(size=(4, 2))
    plain, fortran = (
        FixedRateFlywheels(controller.law, np.ones(4)),
        FixedRateFlywheels(controller.law, [1, 1, 1, 1]),
    )
    for _ in range(3):
        expected = plain.step(Q, V, 1e-3)
        np.testing.assert_array_equal(fortran.step(np.asfortranarray(Q), V.tolist(), 1e-3), expected)
        Q = Q + 1e-3 * V
    np.testing.assert_array_equal(plain.velocity, fortran.velocity)


def test_batch_flywheels_name_a_bad_measurement(controller):
    flywheels = FixedRateFlywheels(controller.law, np.ones(2))
    with pytest.raises(pvfc.InvalidParameterError, match="step: Q holds strings"):
        flywheels.step([["a", "b"], ["c", "d"]], np.zeros((2, 2)), 1e-3)
    with pytest.raises(
        pvfc.NonFiniteError, match=r"FixedRateFlywheels.step: V has non-finite entries in row 1"
    ):
        flywheels.step(np.zeros((2, 2)), [[0, 0], [np.nan, 0]], 1e-3)
    assert flywheels.samples == 0  # nothing was paid for a refused sample


def test_a_huge_thin_batch_of_rows_runs_and_equals_its_rows(controller, rng):
    """Many rows at once (the sweep's use): the same torques as the single-state law, row by row."""
    N = 2000
    Q, V, F = rng.normal(size=(N, 2)), rng.normal(size=(N, 2)), 3.0 + rng.random(N)
    tau = torque_batch(controller.law, Q, V, F)
    assert tau.shape == (N, 3) and np.all(np.isfinite(tau))
    for row in (0, N // 2, N - 1):
        np.testing.assert_allclose(
            tau[row], controller.torque(Q[row], V[row], F[row]), rtol=1e-12, atol=1e-12
        )


@pytest.mark.parametrize(
    ("value", "expected"),
    [(np.int64(3), 3), (np.uint8(3), 3), (3, 3), (3.0, 3), (np.float32(3.0), 3), (10**30, 10**30)],
)
def test_whole_numbers_take_numpy_integers(value, expected):
    number = positive_integer("count", value)
    assert number == expected and type(number) is int


@pytest.mark.parametrize(
    "value", [True, False, np.True_, np.bool_(False), 2.5, np.nan, np.inf, "3", None, [3], 1j]
)
def test_whole_numbers_refuse_bools_and_what_is_not_one(value):
    with pytest.raises(pvfc.InvalidParameterError, match=r"^count = .*; expected a whole number >= 1$"):
        positive_integer("count", value)


def test_whole_number_bounds_and_a_long_value_kept_short():
    assert whole_number("delay", 0) == 0
    with pytest.raises(pvfc.InvalidParameterError, match=r"delay = 11; expected a whole number from 0 to 10"):
        whole_number("delay", np.int16(11), maximum=10)
    with pytest.raises(pvfc.InvalidParameterError, match=r"expected a whole number from 1 to 10$") as raised:
        positive_integer("substeps", 10**400, maximum=10)
    assert len(str(raised.value)) < 160  # not four hundred digits
    with pytest.raises(pvfc.NonFiniteError, match="expected a finite number"):
        finite_number("duration", 10**400)


# the CLI: whatever an error is, one line


def test_the_cli_reports_an_os_error_and_an_output_error_on_one_line(capsys):
    def denied() -> int:
        raise PermissionError(13, "Permission denied", "/srv/out/run.npz")

    def full() -> int:
        raise OutputError("cannot write 'run.npz':\n  No space left on device")

    assert cli._guarded(denied, environment=False) == 2
    assert cli._guarded(full, environment=False) == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines == [
        "pvfc: error: [Errno 13] Permission denied: '/srv/out/run.npz'",
        "pvfc: error: cannot write 'run.npz': No space left on device",
    ]


def test_the_cli_reports_ctrl_c_as_one_line_and_130(capsys):
    def interrupted() -> int:
        raise KeyboardInterrupt

    assert cli._guarded(interrupted, environment=False) == 130
    assert capsys.readouterr().err == "pvfc: interrupted\n"


def test_the_cli_shows_each_warning_on_one_line(capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = cli._show_warning
        warnings.warn(CompileCacheWarning("compiling them in memory\nfor this process"), stacklevel=1)
        warnings.warn("something else", DeprecationWarning, stacklevel=1)
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == "pvfc: warning: compiling them in memory for this process"
    assert lines[1].endswith(": DeprecationWarning: something else") and len(lines) == 2


def test_a_closed_pipe_ends_the_listing_quietly():
    result = subprocess.run(
        f"{sys.executable} -m pvfc.cli list | head -c 1", shell=True, capture_output=True, text=True
    )
    assert "Traceback" not in result.stderr and "BrokenPipe" not in result.stderr
