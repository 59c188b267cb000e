"""Hardware effects: what the wrappers cost per sample, and the energy each effect makes the coupling create.

1. The sampled two-task run (10 s at 1 kHz) on the bare Pinocchio plant and wrapped with every
   effect on (the Section VI hardware setting's sensing and actuation): target ≤ 1.3× the time.
2. PVFC on Section VI's arm at ω_d = 3 rad/s for 12 s, each effect alone: the energy the plant's
   actuators delivered beyond what the controller's ledger (on measured positions) accounted for —
   energy created that only the true states show — against the same run without the effect.

    python benchmarks/bench_hardware.py
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

import pvfc
from pvfc.experiments.section_vi import HARDWARE, SECTION_VI, ContourRig
from pvfc.fields import TwoTaskField
from pvfc.simulation import Actuation, HardwarePlant, PinocchioPlant, Sensing, simulate


def wall(plant: object, repeats: int = 3) -> list[float]:
    robot = pvfc.robots.scara()
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=20.0, gamma=0.1)
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        simulate(controller, [np.pi, 0.0], [10.0, 0.0], 10.0, mode="sampled", plant=plant, progress=False)
        times.append(time.perf_counter() - started)
    return times


def created(sensing: Sensing, actuation: Actuation, delay_aware: bool = False) -> float:
    setting = replace(SECTION_VI, sensing=sensing, actuation=actuation, delay_aware=delay_aware)
    run = ContourRig(pvfc.robots.scara(), "arm", "sampled", setting.duration, setting).regulated_run(
        "pvfc", 3.0
    )
    return float(run.meta["energy_report"]["plant_clipping"])


def main() -> None:
    robot = pvfc.robots.scara()
    bare = wall(PinocchioPlant(robot))
    wrapped = wall(HardwarePlant.around(PinocchioPlant(robot), HARDWARE.sensing, HARDWARE.actuation))
    ratios = [w / b for w, b in zip(wrapped, bare, strict=True)]
    print("sampled two-task, 10 s at 1 kHz")
    print(f"  bare plant        {min(bare):.2f} s ({10 / min(bare):.1f}× real time)")
    print(f"  every effect on   {min(wrapped):.2f} s ({10 / min(wrapped):.1f}× real time)")
    print(f"  ratio {np.median(ratios):.2f}× (three runs: {min(ratios):.2f}–{max(ratios):.2f}×)")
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
    for label, (sensing, actuation) in effects.items():
        print(f"  {label:40s} {created(sensing, actuation):+.4e}")
    for label, (sensing, actuation) in (
        ("delay 1 sample, aware payment", effects["delay 1 sample"]),
        ("all, delay- and lag-aware payment", effects["all (the hardware setting)"]),
    ):
        print(f"  {label:40s} {created(sensing, actuation, delay_aware=True):+.4e}")


if __name__ == "__main__":
    main()
