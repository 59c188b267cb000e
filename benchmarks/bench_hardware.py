"""Hardware effects: what the wrappers cost per sample, and the energy each effect makes the coupling create.

1. The sampled two-task run (10 s at 1 kHz) on the bare Pinocchio plant and wrapped with every
   effect on (the Section VI hardware setting's sensing and actuation): target ≤ 1.3× the time.
   After a warm-up run of each (the kernels compile or load), three repeats, each the best CPU
   time of five rounds that run the two back to back (a shared machine's load changes while it
   runs, as benchmarks/common.py says): the median ratio of the three and its range.
2. PVFC on Section VI's arm at ω_d = 3 rad/s for 12 s, each effect alone: the energy the plant's
   actuators delivered beyond what the controller's ledger (on measured positions) accounted for —
   energy created that only the true states show — against the same run without the effect; and,
   with every effect on, that energy split by effect (the report's ``effect_*`` entries).
3. The actuator lag against the plant's substeps: a 3 ms lag in the same run at 1, 5 and 20
   substeps, the lag's energy and the energy beyond the ledger with the lag-aware payment, for each
   lag model (``Actuation(lag_hold=...)``: ``"substep"``, the continuous drive, each substep holding
   the lag's exact mean there; or ``"sample"``, the drive's output held over each sample), and the continuous
   drive's residual at 1, 2 and 4 kHz (second order in the period).

    python benchmarks/bench_hardware.py           # all three
    python benchmarks/bench_hardware.py --timing  # the first only
    python benchmarks/bench_hardware.py --energy  # the second and third
    python benchmarks/bench_hardware.py --lag     # the third only
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace

import numpy as np

import pvfc
from pvfc.experiments.section_vi import HARDWARE, SECTION_VI, ContourRig
from pvfc.fields import TwoTaskField
from pvfc.simulation import Actuation, HardwarePlant, PinocchioPlant, Plant, Sensing, simulate
from pvfc.simulation.energy_report import EFFECT_LINES
from pvfc.simulation.hardware import LAG_HOLDS


def wall(plants: dict[str, Plant], repeats: int = 3, rounds: int = 5) -> dict[str, list[float]]:
    """CPU seconds of the 10 s two-task run on each plant, per repeat the best of ``rounds`` interleaved runs.

    One warm-up run of each first (the kernels compile or load).
    """
    robot = pvfc.robots.scara()
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=20.0, gamma=0.1)

    def run(plant: Plant, duration: float = 10.0) -> float:
        started = time.process_time()
        simulate(controller, [np.pi, 0.0], [10.0, 0.0], duration, mode="sampled", plant=plant, progress=False)
        return time.process_time() - started

    for plant in plants.values():
        run(plant, 1.0)
    times: dict[str, list[float]] = {name: [] for name in plants}
    for _ in range(repeats):
        best = dict.fromkeys(plants, math.inf)
        for _ in range(rounds):
            for name, plant in plants.items():
                best[name] = min(best[name], run(plant))
        for name in plants:
            times[name].append(best[name])
    return times


def report(
    sensing: Sensing,
    actuation: Actuation,
    delay_aware: bool = False,
    substeps: int = 1,
    control_rate: float = SECTION_VI.control_rate,
) -> dict[str, float]:
    setting = replace(
        SECTION_VI, sensing=sensing, actuation=actuation, delay_aware=delay_aware, control_rate=control_rate
    )
    run = ContourRig(pvfc.robots.scara(), "arm", "sampled", setting.duration, setting).regulated_run(
        "pvfc", 3.0, plant_substeps=substeps
    )
    energy: dict[str, float] = run.meta["energy_report"]
    return energy


def timing() -> None:
    robot = pvfc.robots.scara()
    times = wall(
        {
            "bare": PinocchioPlant(robot),
            "wrapped": HardwarePlant.around(PinocchioPlant(robot), HARDWARE.sensing, HARDWARE.actuation),
        }
    )
    bare, wrapped = times["bare"], times["wrapped"]
    ratios = [w / b for w, b in zip(wrapped, bare, strict=True)]
    print("sampled two-task, 10 s at 1 kHz (CPU time)")
    print(f"  bare plant        {min(bare):.2f} s ({10 / min(bare):.1f}× real time)")
    print(f"  every effect on   {min(wrapped):.2f} s ({10 / min(wrapped):.1f}× real time)")
    print(
        f"  ratio {np.median(ratios):.2f}× (three runs: {min(ratios):.2f}–{max(ratios):.2f}×; target ≤ 1.3×)"
    )


def lag_substeps(lag: float = 3e-3) -> None:
    """Part 3: the lag's energy and the aware payment's residual against the substeps, for each lag model."""
    print(f"PVFC at ω_d = 3 rad/s, 12 s on Section VI's arm, actuator lag {lag * 1e3:g} ms [J]")
    for model in LAG_HOLDS:
        actuation = Actuation(lag=lag, lag_hold=model)
        print(f"  lag_hold = {model!r}")
        for substeps in (1, 5, 20):
            plain = report(Sensing(), actuation, substeps=substeps)
            aware = report(Sensing(), actuation, delay_aware=True, substeps=substeps)
            print(
                f"    {substeps:2d} substeps: lag's energy {plain['effect_lag']:+.6e}, "
                f"beyond the ledger {plain['plant_clipping']:+.4e}; aware payment: "
                f"beyond the ledger {aware['plant_clipping']:+.4e}"
            )
    actuation = Actuation(lag=lag, lag_hold="substep")
    print("  lag_hold = 'substep', aware payment, 20 substeps, against the period:")
    for rate in (1000.0, 2000.0, 4000.0):
        aware = report(Sensing(), actuation, delay_aware=True, substeps=20, control_rate=rate)
        print(f"    {rate:6.0f} Hz: beyond the ledger {aware['plant_clipping']:+.4e}")


def main() -> None:
    arguments = sys.argv[1:]
    if "--lag" in arguments:
        lag_substeps()
        return
    if "--energy" not in arguments:
        timing()
    if "--timing" in arguments:
        return
    effects = {
        "none": (Sensing(), Actuation()),
        "encoder 2^17 counts/rev": (Sensing(counts_per_revolution=2**17), Actuation()),
        "velocity: difference + 50 Hz low-pass": (Sensing(velocity_cutoff=50.0), Actuation()),
        "delay 1 sample": (Sensing(), Actuation(delay_samples=1)),
        "actuator lag 2 ms": (Sensing(), Actuation(lag=2e-3)),
        "torque quantization 0.025 N·m": (Sensing(), Actuation(torque_step=100.0 / 4096)),
        "ripple 0.3 N·m, 32/rev": (Sensing(), Actuation(ripple=0.3, ripple_periods=32)),
        "all (the hardware setting)": (HARDWARE.sensing, HARDWARE.actuation),
    }
    print(
        "PVFC at ω_d = 3 rad/s, 12 s on Section VI's arm: energy the actuators put in beyond the ledger [J]"
    )
    reports = {label: report(sensing, actuation) for label, (sensing, actuation) in effects.items()}
    for label, energy in reports.items():
        print(f"  {label:40s} {energy['plant_clipping']:+.4e}")
    split = {}
    for label, (sensing, actuation) in (
        ("delay 1 sample, aware payment", effects["delay 1 sample"]),
        ("all, delay- and lag-aware payment", effects["all (the hardware setting)"]),
    ):
        split[label] = report(sensing, actuation, delay_aware=True)
        print(f"  {label:40s} {split[label]['plant_clipping']:+.4e}")
    split["all (the hardware setting)"] = reports["all (the hardware setting)"]
    print("the same, split by effect (the report's effect_* entries; the payment is the rest) [J]:")
    for label, energy in split.items():
        if "effect_payment" not in energy:
            print(f"  {label}: no split (the plant's effect_work did not reach the report)")
            continue
        print(f"  {label}")
        for key, name in EFFECT_LINES.items():
            if energy[key] != 0.0 or key == "effect_payment":
                print(f"    {name:38s} {energy[key]:+.4e}")
    lag_substeps()


if __name__ == "__main__":
    main()
