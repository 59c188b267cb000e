"""The LASA handwriting set driven through PVFC: a learned field against two clocks (issue 26).

``pvfc run lasa --shape NAME [--robot scara|panda]``:

1. fit a `pvfc.fields.DemonstrationField` on the shape's 7 demonstrations, placed on the
   robot (`pvfc.experiments.lasa_rig`: the SCARA's joint box, or a 20 cm square under the
   Panda's hand with its orientation held);
2. run PVFC sampled at 1 kHz (gravity compensated where gravity does work) from each
   demonstration's start, at rest with the flywheel holding Ē (β = 1, eq. 34), in one
   [`simulate_batch`][pvfc.simulation.simulate_batch];
3. score the field's own kinematic rollout ẋ = V(x) and the closed loop's path against each
   demonstration (`pvfc.experiments.lasa_metrics`, in the data's millimetres), with the
   energy balance k̄(t) − k̄(0) − ∫τ_eᵀq̇ (eq. 25) and the flywheel's share of k̄;
4. push PVFC and two clocks 30 % of the way along the first demonstration(s): a computed-torque
   tracker of the demonstration replayed in time (`pvfc.control.ComputedTorque`) and
   DCCL ([`DCCL`][pvfc.DCCL]) on the same field, i.e. tracking the field's own rollout from that
   start in time. Each gets the same [`ForceWindow`][pvfc.simulation.ForceWindow]; reported: whether
   it still reaches the target and still draws the shape after the push.
"""

from __future__ import annotations

from ..errors import InvalidParameterError
from .lasa_case import LASA, LasaSetting, closed_loop, prepare, pushed_runs, rollouts
from .lasa_report import lasa_output
from .output import ScenarioOutput
from .two_task import run_length

__all__ = ["LASA", "LasaSetting", "lasa"]


def lasa(
    *,
    shape: str = "Angle",
    robot: str = "scara",
    duration: float | None = None,
    control_rate: float = 1000.0,
    setting: LasaSetting = LASA,
    progress: bool | None = None,
) -> ScenarioOutput:
    """A LASA shape learned as a field and driven by PVFC, against a replayed clock and DCCL, each pushed.

    ``duration`` overrides the runs' length (default ``setting.duration_factor`` × the longest
    demonstration); ``control_rate`` is the sampled loop's rate [Hz].
    """
    if not isinstance(setting, LasaSetting):
        raise InvalidParameterError(f"lasa: setting = {setting!r}; expected a LasaSetting")
    if duration is not None:
        duration, control_rate = run_length("lasa", duration, "sampled", control_rate)
    else:
        _, control_rate = run_length("lasa", 1.0, "sampled", control_rate)
    case = prepare(shape, robot, duration, setting)
    runs = closed_loop(case, setting, control_rate, progress)
    rollout = rollouts(case, setting)
    count = min(max(int(setting.pushed), 0), len(case.demos))
    pushes = [pushed_runs(case, setting, index, rollout, control_rate, progress) for index in range(count)]
    return lasa_output(case, setting, runs, rollout, pushes)
