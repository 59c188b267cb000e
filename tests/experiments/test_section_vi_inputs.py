"""Section VI's scenarios and setting refuse what they cannot run, by name, before any run starts."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from pvfc.errors import InvalidParameterError
from pvfc.experiments import section_vi
from pvfc.experiments.section_vi import SECTION_VI, SectionVISetting


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("inertia_scale", (1.0,), "inertia_scale = \\(1.0,\\)"),
        ("inertia_scale", 0.0, "inertia_scale = 0.0"),
        ("coulomb", -1.0, "coulomb = -1.0"),
        ("coulomb", (3.0, math.nan), "coulomb"),
        ("viscous", "x", "viscous = 'x'"),
        ("duration", math.nan, "duration = nan"),
        ("duration", 1e9, "duration = 1000000000.0"),
        ("settle", -1.0, "settle = -1.0"),
        ("control_rate", 0.0, "control_rate = 0.0"),
        ("energy", -5.0, "energy = -5.0"),
        ("gamma", "x", "gamma = 'x'"),
        ("position_gain", True, "position_gain = True"),
        ("delay_aware", 1, "delay_aware = 1"),
        ("sensing", 3, "sensing = 3"),
    ],
)
def test_a_setting_with_a_bad_number_is_refused_naming_its_field(field, value, match):
    with pytest.raises(InvalidParameterError, match=f"SectionVISetting: {match}"):
        replace(SECTION_VI, **{field: value})


def test_one_number_for_a_per_joint_field_means_every_joint():
    setting = SectionVISetting(inertia_scale=0.8, coulomb=2)
    assert setting.inertia_scale == (0.8, 0.8)
    assert setting.coulomb == (2.0, 2.0)
    assert setting.compensation == pytest.approx((1.4, 1.4))


@pytest.mark.parametrize(
    ("speeds", "match"),
    [
        ((), "one or more"),
        ((1.0, 1.0), "each speed once"),
        (("a",), "'a'"),
        ((math.nan,), "nan"),
        ((-1.0,), "> 0"),
        ("12", "one or more"),
    ],
)
def test_contour_speed_refuses_speeds_it_cannot_label_or_run(speeds, match):
    with pytest.raises(InvalidParameterError, match=match):
        section_vi.contour_speed(speeds=speeds, progress=False)


@pytest.mark.parametrize("speed", [0.0, -1.0, math.nan, "fast"])
def test_outage_refuses_a_speed_that_is_not_positive(speed):
    with pytest.raises(InvalidParameterError, match="speed"):
        section_vi.outage(speed=speed, progress=False)


@pytest.mark.parametrize("scenario", [section_vi.contour_speed, section_vi.outage, section_vi.contour_push])
@pytest.mark.parametrize(("duration", "match"), [(1e9, "at most 3600"), (-1.0, "> 0"), (math.inf, "finite")])
def test_a_duration_that_would_hang_or_cannot_run_is_refused(scenario, duration, match):
    with pytest.raises(InvalidParameterError, match=f"duration .*{match}"):
        scenario(duration=duration, progress=False)


def test_a_run_of_one_millisecond_is_judged_on_its_last_sample_not_a_nan():
    """The sampled loop records a run's end (t = duration) however short it is, so the window
    (settle, duration] always holds a sample: the figures are finite, never a NaN."""
    output = section_vi.contour_speed(speeds=(1.0,), duration=0.001, progress=False)
    rows = [line for line in output.summary if line.strip().startswith(("PVFC", "DCCL"))]
    assert len(rows) == 2 and not any("nan" in row for row in rows)
