"""The wall task in MuJoCo: contact forces checked against Newton's law, PVFC's bound, contact loss."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

import pvfc  # noqa: E402
from pvfc.experiments.wall import (  # noqa: E402
    ENERGY,
    GAMMA,
    REMOVE_AT,
    force_bound,
    run_wall,
    wall_field,
    wall_pvfc,
    wall_robot,
    wall_start,
    wall_tracker,
)
from pvfc.experiments.wall_scene import Wall, WallPlant  # noqa: E402
from pvfc.simulation.mujoco_plant import MuJoCoPlant  # noqa: E402

#: MuJoCo's mass matrix is Pinocchio's to 1e-12 (test_mujoco_plant); the balance is float arithmetic
BALANCE_TOLERANCE = 1e-6  # [N], on forces of up to ~400 N
#: PVFC's sampled flywheel pays each held torque's work exactly: created energy at rounding level
CREATED_TOLERANCE = 1e-9  # relative to Ē
#: the tracker's contact force must exceed PVFC's by this factor to count as "grows past it"
MARGIN = 3.0


@pytest.fixture(scope="module")
def robot():
    return wall_robot()


@pytest.fixture(scope="module")
def runs(robot):
    """PVFC and the tracker at two gains, against each wall (short runs: 1.4 s, the wall gone at 0.8 s)."""
    controllers = {
        "pvfc": lambda: wall_pvfc(robot),
        "tracker": lambda: wall_tracker(robot),
        "stiff tracker": lambda: wall_tracker(robot, position_gain=1600.0, velocity_gain=80.0),
    }
    return {
        (wall, name): run_wall(make(), robot, wall=wall)
        for wall in ("rigid", "soft")
        for name, make in controllers.items()
    }


@pytest.mark.parametrize("wall", ["rigid", "soft"])
def test_contact_force_is_what_moved_the_robot(runs, robot, wall):
    """MuJoCo's contact force (mj_contactForce) against Pinocchio's dynamics of the same substep.

    MuJoCo's Euler step: M(q)(q̇' − q̇)/h = τ − nle(q, q̇) + Jᵀf, f = −F x̂ on the tip (the wall's
    face is normal to x, frictionless): the force read from MuJoCo is the one the joints felt.
    """
    record = runs[(wall, "pvfc")].contacts
    h = record.t[1] - record.t[0]
    touching = np.flatnonzero(record.force > 0.0)
    assert touching.size > 100
    errors = []
    for k in touching[:: max(1, touching.size // 60)]:
        q, v = record.q[k], record.v[k]
        measured = (
            robot.mass_matrix(q) @ (record.v_next[k] - v) / h
            - record.tau[k]
            + robot.inverse_dynamics(q, v, np.zeros(2))
        )
        J = robot.frame_jacobian(q, "tool")
        expected = J.T @ np.array([-record.force[k], 0.0, 0.0])
        errors.append(np.abs(measured - expected).max())
    np.testing.assert_allclose(errors, 0.0, atol=BALANCE_TOLERANCE)


def test_soft_wall_force_is_the_plates_spring_damper_and_inertia(runs):
    """The plate's own Newton's law: m_p(ẋ' − ẋ)/h = F − kx − bẋ' (Euler, damping implicit)."""
    run = runs[("soft", "tracker")]
    record, wall = run.contacts, run.wall
    h = record.t[1] - record.t[0]
    x_before, v_before = record.plate[:-1], record.plate_velocity[:-1]  # the state at each substep's start
    force, v_after = record.force[1:], record.plate_velocity[1:]
    predicted = (
        wall.plate_mass * (v_after - v_before) / h + wall.stiffness * x_before + wall.damping * v_after
    )
    assert force.max() > 50.0
    np.testing.assert_allclose(force, predicted, atol=BALANCE_TOLERANCE)
    np.testing.assert_allclose(np.diff(record.plate), h * v_after, atol=1e-12)


def test_pvfc_force_on_the_soft_wall_is_within_what_its_energy_allows(runs):
    """½kx² ≤ Ē + W_c, so kx ≤ √(2kĒ); PVFC's contact force, plate inertia included, stays under it."""
    run = runs[("soft", "pvfc")]
    wall, result = run.wall, run.result
    assert abs(result.control_work).max() <= CREATED_TOLERANCE * ENERGY
    spring = wall.stiffness * run.contacts.plate.max()
    budget = result.energy[0] + max(0.0, result.control_work.max())
    np.testing.assert_allclose(result.energy[0], ENERGY, rtol=1e-12)  # started on the field: k̄(0) = Ē
    assert 0.5 * wall.stiffness * run.contacts.plate.max() ** 2 <= budget
    assert spring <= force_bound(wall, budget)
    assert run.peak_contact_force <= force_bound(wall, ENERGY)
    assert run.contact_time > 0.5


def test_every_controller_is_held_by_its_own_energy_budget_on_the_soft_wall(runs):
    """The inequality is the wall's, not PVFC's: a tracker's force fits its own k̄(0) + max W_c, which grows with its gain."""
    for name in ("pvfc", "tracker", "stiff tracker"):
        run = runs[("soft", name)]
        spring = run.wall.stiffness * run.contacts.plate.max()
        assert spring <= run.energy_bound
    soft, stiff = runs[("soft", "tracker")], runs[("soft", "stiff tracker")]
    assert stiff.created_energy > soft.created_energy > 0.5  # the tracker makes the energy it pushes with
    assert (
        stiff.peak_contact_force
        > soft.peak_contact_force
        > MARGIN * runs[("soft", "pvfc")].peak_contact_force
    )


def test_rigid_wall_impact_and_push(runs, robot):
    """Rigid: the impact impulse ≤ 2 m_n v_n ≤ 2√(2 m_n Ē); then PVFC pushes with ≤ 2γĒ|(J⁻ᵀMV)ₓ|, the tracker harder."""
    run = runs[("rigid", "pvfc")]
    record = run.contacts
    h = record.t[1] - record.t[0]
    first = int(np.argmax(record.force > 0.0))
    impact = slice(first, first + int(round(0.02 / h)))
    q, v = record.q[first], record.v[first]
    J = robot.frame_jacobian(q, "tool")[:2]
    normal_mass = 1.0 / (J @ np.linalg.solve(robot.mass_matrix(q), J.T))[0, 0]
    impulse = record.force[impact].sum() * h
    assert impulse <= 2.0 * normal_mass * (J @ v)[0] <= 2.0 * math.sqrt(2.0 * normal_mass * ENERGY)
    field = wall_field(robot)
    pushes = []
    for q in record.q[record.force > 0.0]:
        J = robot.frame_jacobian(q, "tool")[:2]
        pushes.append(
            abs(np.linalg.solve(J.T, 2.0 * GAMMA * ENERGY * robot.mass_matrix(q) @ field.value(q))[0])
        )
    after_impact = record.force[first + int(round(0.05 / h)) :]
    after_impact = after_impact[after_impact > 0.0]
    assert after_impact.max() <= max(pushes)
    assert run.mean_contact_force <= max(pushes)
    tracker, stiff = runs[("rigid", "tracker")], runs[("rigid", "stiff tracker")]
    assert stiff.mean_contact_force > tracker.mean_contact_force > MARGIN * run.mean_contact_force
    assert stiff.mean_contact_force > max(pushes)


@pytest.mark.parametrize("wall", ["rigid", "soft"])
def test_contact_is_lost_when_the_wall_goes(runs, wall):
    for name in ("pvfc", "tracker"):
        run = runs[(wall, name)]
        record = run.contacts
        h = record.t[1] - record.t[0]
        gone = record.t >= REMOVE_AT - 1e-6 * h  # the plant's clock sums its substeps
        assert not record.wall_on[gone].any() and record.wall_on[~gone].all()
        assert np.all(record.force[gone] == 0.0)
        assert record.force[~gone][-1] > 0.0  # in contact up to the end
        np.testing.assert_allclose(run.loss_time, REMOVE_AT, atol=h)


@pytest.mark.parametrize("wall", ["rigid", "soft"])
def test_pvfc_does_not_snap_the_tracker_jumps_to_its_reference(runs, robot, wall):
    """After the loss PVFC goes on along its field (past the plane no further than the path, at the path's speed);
    the tracker jumps to where its reference now is, faster."""
    pvfc_run, tracker = runs[(wall, "pvfc")], runs[(wall, "tracker")]
    field = wall_field(robot)
    angles = np.linspace(0.0, 2.0 * math.pi, 720, endpoint=False)
    path_speed = max(
        np.linalg.norm(robot.frame_jacobian(q, "tool") @ field.value(q))
        for q in np.column_stack([np.cos(angles), np.sin(angles)])
    )
    assert pvfc_run.overshoot <= pvfc_run.path_depth
    assert pvfc_run.peak_speed_after_loss <= 1.05 * path_speed
    result = pvfc_run.result
    after = result.t >= pvfc_run.loss_time
    robot_energy = np.array(
        [robot.kinetic_energy(q, v) for q, v in zip(result.q[after], result.v[after], strict=True)]
    )
    assert robot_energy.max() <= ENERGY + result.control_work.max()
    assert tracker.peak_speed_after_loss > 1.5 * pvfc_run.peak_speed_after_loss
    reference = tracker_reference(tracker.result.t)
    error = np.linalg.norm(tracker.result.q - reference, axis=1)
    at_loss = int(np.searchsorted(tracker.result.t, tracker.loss_time))
    later = int(np.searchsorted(tracker.result.t, tracker.loss_time + 0.3))
    assert error[at_loss] > 0.1  # held back by the wall, its reference went on
    assert error[later] < 0.1 * error[at_loss]  # and it jumped to it


def tracker_reference(t):
    from pvfc.experiments.wall import START_ANGLE

    return np.column_stack([np.cos(t + START_ANGLE), np.sin(t + START_ANGLE)])


def test_wall_stays_without_remove_at(robot):
    run = run_wall(wall_tracker(robot), robot, wall="rigid", remove_at=None, duration=0.5)
    assert run.contacts.wall_on.all()
    assert run.contacts.force[-1] > 0.0
    assert math.isnan(run.loss_time) and math.isnan(run.overshoot) and math.isnan(run.peak_speed_after_loss)
    assert run.contact_time > 0.2 and run.mean_contact_force > 0.0
    q0, v0 = wall_start(robot)
    np.testing.assert_allclose(run.result.q[0], q0)
    np.testing.assert_allclose(run.result.v[0], v0)


def test_contacts_are_an_option_of_the_mujoco_plant(robot):
    import mujoco

    contact = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    assert MuJoCoPlant(robot).model.opt.disableflags & contact
    assert not MuJoCoPlant(robot, contacts=True).model.opt.disableflags & contact
    assert not WallPlant(robot).model.opt.disableflags & contact


@pytest.mark.parametrize(
    ("call", "named"),
    [
        (lambda r: run_wall(wall_pvfc(r), r, wall="glass"), "wall = 'glass'"),
        (lambda r: run_wall(wall_pvfc(r), r, remove_at=math.nan), "remove_at"),
        (lambda r: run_wall(wall_pvfc(r), r, duration=-1.0), "duration"),
        (lambda r: run_wall(wall_pvfc(r), r, dt=2.0, duration=1.0), "dt = 2"),
        (lambda r: run_wall(wall_pvfc(r), r, substeps=0), "substeps"),
        (lambda r: Wall(stiffness=-1.0), "stiffness = -1.0"),
        (lambda r: Wall(kind="foam"), "wall = 'foam'"),
        (
            lambda r: Wall(tip_frame="hand").kind and WallPlant(r, wall=Wall(tip_frame="hand")),
            "tip_frame = 'hand'",
        ),
        (lambda r: wall_field(pvfc.robots.rrpc_arm()), "2 joints"),
    ],
)
def test_bad_input_is_refused_by_name(robot, call, named):
    with pytest.raises(pvfc.PVFCError, match=named.replace("(", r"\(")):
        call(robot)


@pytest.mark.parametrize("derive", ["nominal", "inertia", "payload"])
def test_the_scene_has_the_plant_robots_inertia(robot, derive):
    """A derived robot keeps its URDF as source: the scene takes the masses from Pinocchio's model, not the file."""
    import mujoco

    plant_robot = {
        "nominal": robot,
        "inertia": robot.with_scaled_inertia([1.2, 0.8]),
        "payload": robot.with_payload(1.5, [0.35, 0.0, 0.0]),
    }[derive]
    plant = WallPlant(plant_robot, wall=Wall(kind="soft"))
    data = mujoco.MjData(plant.model)
    for q in ([0.0, 0.0], [0.3, 1.1], [-2.0, 2.5]):
        data.qpos[:2] = q
        mujoco.mj_forward(plant.model, data)
        M = np.zeros((plant.model.nv, plant.model.nv))
        mujoco.mj_fullM(plant.model, data, M)
        np.testing.assert_allclose(M[:2, :2], plant_robot.mass_matrix(np.array(q)), atol=1e-12)
        np.testing.assert_allclose(M[2, 2], Wall().plate_mass, rtol=1e-12)


def test_pvfc_started_at_rest_holds_its_energy_in_the_flywheel(robot):
    run = run_wall(wall_pvfc(robot), robot, at_rest=True, duration=0.05)
    np.testing.assert_allclose(run.result.v[0], 0.0)
    np.testing.assert_allclose(run.result.energy[0], ENERGY, rtol=1e-12)
    np.testing.assert_allclose(run.result.state_velocity["flywheel"][0], math.sqrt(2.0 * ENERGY), rtol=1e-12)


def test_the_comparison_pages_wall_example_runs():
    """docs/comparison.md's example of the wall section, as a reader would run it."""
    import re
    from pathlib import Path

    page = (Path(__file__).resolve().parents[2] / "docs" / "comparison.md").read_text()
    section = page[page.index("## The wall") :]
    block = re.search(r"```python\n(.*?)```", section, flags=re.S)
    assert block is not None
    namespace: dict = {}
    exec(compile(block.group(1), "comparison.md, the wall", "exec"), namespace)
    assert namespace["pvfc_run"].peak_contact_force < namespace["tracker_run"].peak_contact_force


def test_the_wall_scenario_reports_each_run_and_draws_them(tmp_path):
    from pvfc.experiments.wall import SCENARIO_CONTROLLERS, wall_scenario

    out = wall_scenario(duration=0.85, progress=False)
    assert out.name == "wall"
    for wall in ("rigid", "soft"):
        for label in SCENARIO_CONTROLLERS:
            assert out.metrics[f"{wall}_{label}_loss_time"] == pytest.approx(REMOVE_AT, abs=1e-3)
    assert out.metrics["soft_pvfc_peak_contact_force"] < out.metrics["soft_tracker_peak_contact_force"]
    np.testing.assert_allclose(out.result.t[-1], 0.85)
    assert "rigid_tracker_q" in out.extras and "soft_pvfc_q" not in out.extras
    (figure,) = out.plot(tmp_path)
    assert figure.name == "wall.png" and figure.stat().st_size > 10_000
    assert len(out.summary) == 3 + 2 * len(SCENARIO_CONTROLLERS)


def test_the_trackers_force_grows_with_the_depth_it_is_asked_pvfcs_stays_bounded(robot):
    """The plane moved from 0.64 to 0.60 m (the path 5.8 → 9.8 cm past it), on the soft wall."""
    peaks = {}
    for plane in (0.64, 0.60):
        wall = Wall(kind="soft", plane=plane)
        for name, make in (("pvfc", wall_pvfc), ("tracker", wall_tracker)):
            peaks[(name, plane)] = run_wall(
                make(robot), robot, wall=wall, remove_at=0.5, duration=0.5
            ).peak_contact_force
    assert peaks[("tracker", 0.60)] > 1.2 * peaks[("tracker", 0.64)]
    bound = force_bound(Wall(kind="soft"), ENERGY)
    assert max(peaks[("pvfc", 0.60)], peaks[("pvfc", 0.64)]) <= 0.2 * bound


def test_a_push_mid_period_is_stepped_in_pieces_and_paid(robot):
    """A push whose edges cut control periods: the record's substeps follow the pieces, the clock stays whole."""
    from pvfc.simulation import push

    window = push(0.1003, [0.5, 0.0], duration=0.0504)
    run = run_wall(wall_pvfc(robot), robot, wall="soft", forces=[window], duration=0.9)
    record = run.contacts
    np.testing.assert_allclose(record.t[1:], np.cumsum(record.dt)[:-1], atol=1e-12)
    np.testing.assert_allclose(record.t[-1] + record.dt[-1], 0.9, atol=1e-12)
    assert record.dt.min() < 0.9 * record.dt.max()  # the pieces at the window's edges
    np.testing.assert_allclose(run.loss_time, REMOVE_AT, atol=record.dt.max())
    # Theorem 1 in sampled form: k̄'s change is the push's work and the wall's, nothing created
    assert abs(run.result.control_work[-1]) <= CREATED_TOLERANCE * ENERGY
    assert run.result.external_work[-1] != 0.0


@pytest.mark.parametrize("name", ["pvfc", "tracker", "stiff tracker"])
def test_the_walls_energy_is_what_the_robot_and_controller_gave_up(runs, name):
    """The bound's step: ½kx² + ½m_pẋ² ≤ k̄(0) + W_c(t) − k̄(t), at every sample.

    Up to what MuJoCo's stiff tip–plate contact holds in its own compliance, at most F·δ_c (its
    force times its penetration; 1e-5 J is seen at the impact).
    """
    run = runs[("soft", name)]
    result, record, wall = run.result, run.contacts, run.wall
    period_ends = np.searchsorted(record.t + record.dt, result.t[1:] - 1e-12)
    wall_energy = 0.5 * wall.stiffness * record.plate[period_ends] ** 2
    wall_energy += 0.5 * wall.plate_mass * record.plate_velocity[period_ends] ** 2
    given_up = result.energy[0] + result.control_work[1:] - result.energy[1:]
    compliance = float(np.max(record.force * record.penetration))
    assert compliance < 0.1
    assert np.all(wall_energy <= given_up + compliance)
    assert wall_energy.max() > 0.02  # the wall did take energy


@pytest.mark.parametrize("wall", ["rigid", "soft"])
def test_the_energy_report_books_the_walls_work_as_the_environments(runs, robot, wall):
    """The contacts are inside the MuJoCo plant: their work was the report's "discretization".

    Independent check: Σ (Jᵀf)ᵀΔq over the recorded substeps, f = −F x̂ the contact force on the tip
    (as test_contact_force_is_what_moved_the_robot reads it), is the report's environment less the
    force windows' work; what remains for the integrator is a small part of k̄'s change.
    """
    run = runs[(wall, "pvfc")]
    record, report = run.contacts, run.result.meta["energy_report"]
    contact = 0.0
    for k in np.flatnonzero(record.force > 0.0):
        J = robot.frame_jacobian(record.q[k], "tool")
        contact += float((J.T @ np.array([-record.force[k], 0.0, 0.0])) @ (record.q_next[k] - record.q[k]))
    scene = report["environment"] - run.result.external_work[-1]
    np.testing.assert_allclose(scene, contact, rtol=1e-6, atol=1e-9)
    assert scene < 0.0  # the wall took energy
    assert abs(report["discretization"]) < abs(scene)
