"""Where a sampled run's energy came from: one number per source [J].

For a run of [`pvfc.simulation.simulate`][pvfc.simulation.simulate] in sampled mode with a
[`PVFC`][pvfc.PVFC], the change of the augmented kinetic energy k̄ splits exactly into

- the coupling law (16) — zero for a lossless controller (the energy-consistent update, up to
  rounding); the explicit Euler update creates energy here, at first order in the period;
- speed regulation and friction compensation, which put energy in (or take it out) on purpose;
- gravity compensation against the plant's potential energy (the held g(q) and any model mismatch);
- the plant's actuators: clipping the torque (when the plant saturates below the controller's limit)
  and, on a [`HardwarePlant`][pvfc.simulation.HardwarePlant], what delay, lag, quantization, ripple and the
  sensors did — the energy the controller's ledger, on measured positions, cannot see;
- the environment (external forces, and the contacts of the plant's own scene:
  [`Plant.scene_work`][pvfc.simulation.plant.Plant.scene_work]) and the plant's friction;
- discretization: what the plant integrator (RK4 at the given substeps) adds, the remainder.

A tank controller's report ([`TankLedger`][pvfc.control.tank.TankLedger]: `PassiveDS`,
`EnergyTankImpedance`) has the same lines: its ``coupling`` is the controller's net work on k̄
(Σ τ_ctrlᵀΔq plus the tank's change, ≤ 0), and the report adds ``tank_dissipated`` (≥ 0, what the
controller took out for good) and ``tank_created`` (their sum: 0 to rounding for the
energy-consistent update), which `format_energy_report` shows in the tank's words.

The plant's line is ``Σ τ_appliedᵀΔq − Σ τ_paidᵀΔq_m``: the work the actuators did on the true
motion less what the controller paid for, on the positions it measured. With τ_cmd the torque the
plant was given, it splits, exactly, into

    Σ (τ_applied − τ_cmd)ᵀΔq      each actuation stage against the true motion: delay, lag, ripple,
                                  torque quantization
  + Σ τ_cmdᵀ(Δq − Δq_m)           the sensors: with q_m = q + e + n, the encoder −Σ τ_kᵀ(e_{k+1} − e_k)
                                  and the position noise −Σ τ_kᵀ(n_{k+1} − n_k)
  + Σ (τ_cmd − τ_paid)ᵀΔq_m       the controller's payment against the command: the plant's clipping,
                                  and the correction of a delay- and lag-aware payment

Given the plant's [`effect_work`][pvfc.simulation.plant.Plant.effect_work], the report has one ``effect_*``
entry per effect of the first two sums and the third, ``effect_payment``, as what remains of the line.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from ..errors import InvalidParameterError

if TYPE_CHECKING:
    from ..control.fixed_rate import EnergyLedger
    from .plant import Plant
    from .result import SimulationResult

__all__ = [
    "EFFECT_LINES",
    "REPORT_LINES",
    "TANK_LINES",
    "energy_report",
    "format_energy_report",
    "run_energy_report",
]

#: report key → how the summary names it
REPORT_LINES = {
    "coupling": "created by the coupling law (16)",
    "regulation": "speed regulation (on purpose)",
    "friction_compensation": "friction compensation (44) (on purpose)",
    "gravity_compensation": "gravity compensation vs the plant's potential",
    "plant_clipping": "plant actuators (clipping; delay, lag, quantization…)",
    "environment": "environment (external forces, the plant's contacts)",
    "plant_friction": "plant friction",
    "discretization": "discretization (plant integration)",
    "kinetic_energy_change": "= change of k̄",
}
#: a tank controller's words for the lines that differ (`TankLedger`): its coupling is the net of what it stores and dissipates
TANK_LINES = {
    "coupling": "controller's net work (stored − dissipated)",
    "tank_dissipated": "dissipated by the controller (≥ 0)",
    "tank_created": "created by the controller (net + dissipated)",
}
#: the plant line's split (``effect_`` + a :data:`~pvfc.simulation.hardware.EFFECTS` name) → its name
EFFECT_LINES = {
    "effect_encoder": "encoder quantization",
    "effect_position_noise": "position noise",
    "effect_delay": "computation delay",
    "effect_lag": "actuator lag",
    "effect_ripple": "torque ripple",
    "effect_torque_quantization": "torque quantization",
    "effect_payment": "controller's payment vs command",
}


def energy_report(
    ledger: EnergyLedger,
    *,
    energy_change: float,
    external_work: float,
    friction_work: float,
    control_work: float,
    potential_change: float,
    effects: Mapping[str, float] | None = None,
) -> dict[str, float]:
    """The split of ``energy_change`` = k̄(T) − k̄(0); see the module docstring.

    ``control_work`` is the simulator's own ``Σ τ_appliedᵀΔq + ΔE_F − ΔU_plant`` and ``ledger``
    the controller's `pvfc.fixed_rate.EnergyLedger`. ``effects``, the plant's
    [`effect_work`][pvfc.simulation.plant.Plant.effect_work] by effect, adds ``effect_<name>`` for each and
    ``effect_payment`` = ``plant_clipping`` − their sum; none or empty adds nothing. A tank
    controller's ledger ([`TankLedger`][pvfc.control.tank.TankLedger]) adds ``tank_dissipated`` and
    ``tank_created``.
    """
    from ..control.tank import TankLedger  # here: the report module stays light to import

    gravity = ledger.gravity_compensation - potential_change
    intended = ledger.coupling + ledger.regulation + ledger.friction_compensation + gravity
    report = {
        "coupling": ledger.coupling,
        "regulation": ledger.regulation,
        "friction_compensation": ledger.friction_compensation,
        "gravity_compensation": gravity,
        "plant_clipping": control_work - intended,
        "environment": external_work,
        "plant_friction": friction_work,
    }
    report["discretization"] = energy_change - sum(report.values())
    report["kinetic_energy_change"] = energy_change
    report["flywheel_debt"] = ledger.debt
    report["flywheel_max_debt"] = ledger.max_debt
    report["scaled_samples"] = ledger.scaled_samples
    if isinstance(ledger, TankLedger):
        report["tank_dissipated"] = ledger.dissipated
        report["tank_created"] = ledger.created
    if effects:  # a split of plant_clipping, after the sources: the sources' sum stays k̄'s change
        for name, work in effects.items():
            report[f"effect_{name}"] = work
        report["effect_payment"] = report["plant_clipping"] - sum(effects.values())
    return {key: float(value) for key, value in report.items()}


def run_energy_report(
    result: SimulationResult,
    ledger: EnergyLedger,
    plant: Plant | None = None,
    *,
    potential_change: float | None = None,
    effects: Mapping[str, float] | None = None,
) -> dict[str, float]:
    """[`energy_report`][pvfc.simulation.energy_report.energy_report] of a recorded run: k̄'s change and the works from ``result``.

    A simulated run names its ``plant``: the potential energy's change is then the plant's between
    the run's first and last q, and the hardware effects are the plant's
    [`effect_work`][pvfc.simulation.plant.Plant.effect_work] (none for an exact plant). A run without a
    plant (a robot's record, `pvfc.realtime.energy_report_of`) gives
    ``potential_change`` itself, and ``effects`` where it measured any; each one given overrides
    the plant's.

    Args:
        result: the recorded run (``energy``, ``external_work``, ``friction_work``,
            ``control_work`` and ``q`` read at its first and last sample).
        ledger: the controller's ledger at the run's end.
        plant: the plant the run was simulated on, or None.
        potential_change: U(q_end) − U(q_0) [J]; None takes the plant's.
        effects: work by hardware effect [J]; None takes the plant's (none without a plant).

    Returns:
        The report, key → J (and the ledger's debt and scaled-sample count).

    Raises:
        InvalidParameterError: neither ``plant`` nor ``potential_change`` is given.
    """
    if potential_change is None:
        if plant is None:
            raise InvalidParameterError(
                "run_energy_report: plant = None and potential_change = None; expected the run's plant "
                "or the potential energy's change over the run [J]"
            )
        potential_change = plant.potential_energy(result.q[-1]) - plant.potential_energy(result.q[0])
    if effects is None and plant is not None:
        effects = plant.effect_work()
    return energy_report(
        ledger,
        energy_change=float(result.energy[-1] - result.energy[0]),
        # the force windows' work, and the plant's own scene's (a MuJoCo wall's contacts)
        external_work=float(result.external_work[-1]) + (plant.scene_work() if plant is not None else 0.0),
        friction_work=float(result.friction_work[-1]),
        control_work=float(result.control_work[-1]),
        potential_change=float(potential_change),
        effects=effects,
    )


def format_energy_report(report: Mapping[str, float], update: str) -> list[str]:
    """Summary lines for a report; the plant line's split, where the report has one, indented under it.

    Effects that did nothing (exactly 0: off) are left out; the payment remainder is always shown.
    A tank controller's report (one with ``tank_dissipated``) is worded for its tank, and shows
    what the controller dissipated and created under its net work.
    """
    tank = "tank_dissipated" in report
    store = "tank" if tank else "flywheel"
    lines = [f"  energy report ({update} {store} update) [J]:"]
    for key, label in REPORT_LINES.items():
        lines.append(f"    {TANK_LINES.get(key, label) if tank else label:48s} {report[key]:+.3e}")
        if key == "coupling" and tank:
            for part in ("tank_dissipated", "tank_created"):
                lines.append(f"      {TANK_LINES[part]:46s} {report[part]:+.3e}")
        if key == "plant_clipping":
            split = [
                (name, report[effect])
                for effect, name in EFFECT_LINES.items()
                if effect in report and (report[effect] != 0.0 or effect == "effect_payment")
            ]
            for i, (name, value) in enumerate(split):
                lines.append(f"      {'of which:' if i == 0 else '':9s} {name:36s} {value:+.3e}")
    lines.append(
        f"    {store} on credit: at most {report['flywheel_max_debt']:.3e} J, owed at the end "
        f"{report['flywheel_debt']:.3e} J; torque scaled in {int(report['scaled_samples'])} samples"
    )
    return lines
