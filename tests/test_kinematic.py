"""Kinematic vehicles (``dynamics="kinematic"``): the shaper's limits, the PyBulletFleet
interface, and the same mission metrics as PyBullet on ``quick`` within stated bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavsim.errors import ConfigError
from uavsim.mission.loop import Mission
from uavsim.models.quadrotor import GRAVITY, RECON, quat_to_matrix
from uavsim.scenario import load_scenario
from uavsim.sim._pybullet import pb
from uavsim.sim.fleet import PyBulletFleet, VehicleSpec
from uavsim.sim.kinematic import KinematicFleet, _attitude
from uavsim.sim.protocols import Fleet
from uavsim.sim.registry import DYNAMICS
from uavsim.sim.world import World


def _fly_step(fleet: KinematicFleet, goal: list[float], ticks: int, per_tick: int = 48):
    fleet.set_setpoints([goal])
    pos, vel = [fleet.positions()[0]], [fleet.velocities()[0]]
    for _ in range(ticks):
        fleet.step(per_tick)
        pos.append(fleet.positions()[0])
        vel.append(fleet.velocities()[0])
    return np.array(pos), np.array(vel)


def test_a_kinematic_vehicle_flies_a_step_within_the_shapers_limits() -> None:
    with World(physics_hz=240) as world:
        fleet = KinematicFleet(world, [VehicleSpec(RECON, (10.0, 10.0, 100.0))])
        pos, vel = _fly_step(fleet, [60.0, 10.0, 100.0], ticks=60)  # 12 s
        speed = np.linalg.norm(vel, axis=1)
        assert speed.max() <= RECON.max_speed + 1e-9
        accel = np.linalg.norm(np.diff(vel, axis=0), axis=1) / 0.2
        assert accel.max() <= RECON.max_accel + 1e-9
        assert pos[:, 0].max() <= 60.0 + 1e-6  # never past the goal
        assert np.allclose(pos[-1], [60.0, 10.0, 100.0], atol=1e-3)
        assert np.all(pos[:, 1:] == [10.0, 100.0])  # straight, level
        assert world.time == pytest.approx(12.0)


def test_a_tick_ends_at_the_ticks_time_however_the_steps_split() -> None:
    # 48 physics steps: nine 5-step segments and one of 3; the clock and the reference
    # are at the tick's end either way, and at rest the vehicle stays put
    with World(physics_hz=240) as world:
        fleet = KinematicFleet(world, [VehicleSpec(RECON, (0.0, 0.0, 50.0))])
        assert fleet.segment_steps == 5
        fleet.step(48)
        assert np.array_equal(fleet.positions()[0], [0.0, 0.0, 50.0])
        fleet.set_setpoint(0, (5.0, 0.0, 50.0))
        fleet.step(48)
        fleet.step(0)
        assert world.time == pytest.approx(0.4)
        assert 0.0 < fleet.positions()[0, 0] < 5.0


@pytest.mark.parametrize("acc", [(0.0, 0.0, 0.0), (3.0, 0.0, 0.0), (-2.0, 4.0, 1.0)])
@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5])
def test_the_attitude_points_the_thrust_along_the_acceleration(acc, yaw) -> None:
    q = _attitude(*acc, yaw)
    assert math.isclose(float(np.linalg.norm(q)), 1.0, rel_tol=1e-12)
    r = quat_to_matrix(q)
    thrust = np.array([acc[0], acc[1], acc[2] + GRAVITY])
    assert np.allclose(r[:, 2], thrust / np.linalg.norm(thrust), atol=1e-12)
    if acc == (0.0, 0.0, 0.0):  # level: the body x axis is the heading
        assert np.allclose(r[:, 0], [math.cos(yaw), math.sin(yaw), 0.0], atol=1e-12)


def test_tilts_follow_the_reference_acceleration() -> None:
    with World(physics_hz=240) as world:
        fleet = KinematicFleet(world, [VehicleSpec(RECON, (0.0, 0.0, 100.0))])
        fleet.set_setpoint(0, (200.0, 0.0, 100.0))
        fleet.step(24)  # accelerating
        acc = fleet.shapers[0].acc
        expected = math.atan2(math.hypot(acc[0], acc[1]), GRAVITY + acc[2])
        assert fleet.tilts()[0] == pytest.approx(expected, abs=1e-12)
        assert 0.0 < fleet.tilts()[0] < RECON.max_tilt


def test_the_kinematic_fleet_has_the_fleet_interface_and_no_bodies() -> None:
    specs = [VehicleSpec(RECON, (10.0, 10.0, 100.0)), VehicleSpec(RECON, (30.0, 10.0, 80.0))]
    with World(physics_hz=240) as world:
        bodies_before = pb.getNumBodies(physicsClientId=world.client)
        kin = KinematicFleet(world, specs)
        assert pb.getNumBodies(physicsClientId=world.client) == bodies_before
        for name in ("positions", "velocities", "quaternions", "tilts", "references"):
            assert getattr(kin, name)().shape[0] == 2
        assert kin.rotor_speeds().shape == (2, 4)
        assert np.allclose(kin.rotor_speeds(), RECON.hover_rotor_speed)
        assert len(kin.states()) == 2 and kin.n == 2
        with pytest.raises(ConfigError, match="setpoints must have shape"):
            kin.set_setpoints([[0.0, 0.0, 1.0]])
        with pytest.raises(ConfigError, match="finite"):
            kin.set_setpoints([[0.0, 0.0, math.nan], [0.0, 0.0, 1.0]])
        with pytest.raises(ValueError, match="n_steps"):
            kin.step(-1)
    # every public name of the rigid-body fleet but its compiled loop's benchmark hook
    public = {n for n in dir(PyBulletFleet) if not n.startswith("_")} - {"compiled_step"}
    assert public <= set(dir(KinematicFleet))
    assert isinstance(kin, Fleet)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"shaped": False}, "shaped"),
        ({"vehicle_collisions": True}, "vehicle_collisions"),
        ({"control_hz": 7}, "control_hz"),
    ],
)
def test_kinematic_fleet_options_it_cannot_honour_are_refused(kwargs, message) -> None:
    with World(physics_hz=240) as world, pytest.raises(ConfigError, match=message):
        KinematicFleet(world, [VehicleSpec(RECON, (0.0, 0.0, 10.0))], **kwargs)


def test_unknown_controller_and_empty_fleet_are_refused() -> None:
    with World(physics_hz=240) as world:
        with pytest.raises(ConfigError, match="controller: unknown 'bang'"):
            KinematicFleet(world, [VehicleSpec(RECON, (0.0, 0.0, 10.0), "bang")])
        with pytest.raises(ConfigError, match="at least one vehicle"):
            KinematicFleet(world, [])


def test_mission_dynamics_is_chosen_from_the_registry_and_validated() -> None:
    assert DYNAMICS.names() == ("pybullet", "kinematic")
    scenario = load_scenario("quick").with_settings({"timing.duration_s": 1.0})
    with pytest.raises(ConfigError, match=r"dynamics: unknown 'rigid'; known: pybullet"):
        Mission(scenario, dynamics="rigid")
    with Mission(scenario, dynamics="kinematic") as mission:
        mission.reset()
        assert isinstance(mission.fleet, KinematicFleet)
    with Mission(scenario) as mission:
        mission.reset()
        assert isinstance(mission.fleet, PyBulletFleet)


def test_kinematic_missions_are_reproducible() -> None:
    scenario = load_scenario("quick").with_settings({"timing.duration_s": 4.0})
    runs = []
    for _ in range(2):
        with Mission(scenario, dynamics="kinematic") as mission:
            runs.append(mission.run(progress=False).ticks)
    assert np.array_equal(runs[0].positions, runs[1].positions)
    assert np.array_equal(runs[0].waypoints, runs[1].waypoints)


#: How close the kinematic mission's metrics are to PyBullet's on ``quick`` (20 s):
#: coverage within 0.08 and target hold within 0.05 (absolute), mean idleness and path
#: length within 5 %, detections within 10 %. Measured (PyBullet / kinematic), aif:
#: coverage 0.642 / 0.705, idleness 4.10 / 4.01 s, hold 0.347 / 0.347, path 128.9 /
#: 128.4 m, detections 105 / 105; efe's one-step rule: coverage 0.900 / 0.898, idleness
#: 2.95 / 3.00 s, hold 0.783 / 0.783, path 114.5 / 112.7 m, detections 237 / 237. aif's
#: coverage is the most sensitive: it chases the argmin of F, so the tracking lag the
#: kinematic vehicle lacks shifts where its footprints fall. efe's default plans of three
#: moves branch on such small differences and amplify them (idleness 2.73 / 2.94 s, path
#: 131 / 116 m on quick): the flight stacks are compared with its one-step rule, at the
#: unweighted sum of its terms (priority 0.5; at the default 0.7, which weighs the targets
#: more, the two stacks' runs part further: a metric 15 % apart on quick, measured).
TOLERANCES = {
    "coverage_fraction": ("abs", 0.08),
    "target_hold_fraction": ("abs", 0.05),
    "mean_idleness_s": ("rel", 0.05),
    "detection_ticks": ("rel", 0.10),
}


@pytest.mark.parametrize(
    "settings",
    [
        {"planner.name": "aif"},
        # the efe this test was written for: one move, the knob at 1/2 and no idleness budget
        # (the budget's share follows the speed the team shows, so it turns the two vehicles'
        # small differences into different choices: 5 % apart in path length on this mission)
        {
            "planner.name": "efe",
            "planner.options.depth": 1,
            "planner.options.priority": 0.5,
            "planner.options.budget": False,
        },
    ],
    ids=["aif", "efe"],
)
def test_kinematic_and_pybullet_missions_agree_on_quick(settings: dict) -> None:
    scenario = load_scenario("quick").with_settings(settings)
    metrics = {}
    for dynamics in ("pybullet", "kinematic"):
        with Mission(scenario, dynamics=dynamics) as mission:
            metrics[dynamics] = mission.run(progress=False).metrics
    ref, kin = metrics["pybullet"], metrics["kinematic"]
    for key, (kind, tol) in TOLERANCES.items():
        if kind == "abs":
            assert abs(kin[key] - ref[key]) <= tol, (key, kin[key], ref[key])
        else:
            assert abs(kin[key] - ref[key]) <= tol * abs(ref[key]), (key, kin[key], ref[key])
    total = ("path_length_m", "total")
    assert kin[total[0]][total[1]] == pytest.approx(ref[total[0]][total[1]], rel=0.05)
    assert kin["agents_lost"] == ref["agents_lost"] == 0
    # a point mass on its reference holds its altitude exactly
    assert kin["max_altitude_error_m"] == 0.0
