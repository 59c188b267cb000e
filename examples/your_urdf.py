"""Your URDF under PVFC: a joint-space circle on its first two joints, a push, Theorem 1's balance.

python examples/your_urdf.py --urdf my_arm.urdf --duration 10
"""

from __future__ import annotations

import argparse

import numpy as np

import pvfc
from pvfc.control import gamma_for_rate
from pvfc.fields import JointCircleField
from pvfc.simulation import push, simulate

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--urdf", default=pvfc.robots.urdf_path("rrpc_arm"), help="your robot's URDF")
parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
args = parser.parse_args()

try:
    robot = pvfc.Robot.from_urdf(args.urdf)  # checked as the dynamics sees it: a refusal names the element
except pvfc.PVFCError as error:
    parser.exit(2, f"{parser.prog}: error: {error}\n")
if robot.nv < 2:
    parser.exit(
        2, f"{parser.prog}: error: {args.urdf}: {robot.nv} joint; this example draws a circle in two\n"
    )
finite = np.isfinite(robot.lower) & np.isfinite(robot.upper)
center = np.zeros(robot.nv)
center[finite] = 0.5 * (robot.lower[finite] + robot.upper[finite])  # mid-range [rad], 0 where unlimited
# V(q): a circle of radius 0.5 rad in (q1, q2) at 1 rad/s around `center`, the other joints held there
field = JointCircleField(
    robot.nv, joints=(0, 1), center=center[:2], radius=0.5, speed=1.0, normal_gain=2.0, rest=center[2:]
)
low, high = center - 1.0, center + 1.0  # the region the run stays in [rad]
energy = pvfc.suggest_energy(robot, field, low, high).energy  # Ē above ½VᵀMV there (eq. 11)
# γ from the rate ē_β decays at near the field, 2γβĒ [1/s] at β = 1 (Theorem 1): γ itself would not
# carry over from one robot's scale to another's (γ = 1 on an arm with Ē = 0.12 J converges at 0.25/s)
gamma = gamma_for_rate(4.0, energy)
controller = pvfc.PVFC(robot, field, energy=energy, gamma=gamma, gravity_compensation=True)

q0 = center.copy()
q0[0] += 0.5  # on the circle
run = simulate(
    controller,
    q0,
    np.zeros(robot.nv),
    args.duration,
    flywheel_velocity=controller.flywheel_velocity_on_field(q0),  # all of Ē in the flywheel
    forces=[push(min(2.0, args.duration / 2), np.full(robot.nv, 0.1), duration=0.1)],
    progress=False,
)
gain = run.energy[-1] - run.energy[0]
print(f"{robot.name}: {robot.nv} joints, Ē = {energy:.3g} J")
print(f"k̄ gained {gain:.6f} J; the push did {run.external_work[-1]:.6f} J (Theorem 1: equal)")
print(f"|q1,2| − 0.5 at the end: {np.linalg.norm(run.q[-1, :2] - center[:2]) - 0.5:+.4f} rad")
