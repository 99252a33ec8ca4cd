"""Pose uncertainty (beexp.sim.navigation.pose, beexp.sim.uncertainty): the drift against its
closed form, a scan fused at a believed pose against the true scan moved there, and the env
with a drifting pose (same seed, same episode; the true robot always on a cell it can stand
on; the error within its bound)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.errors import BeexpError
from beexp.sim.env import ExplorationEnv
from beexp.sim.navigation.pose import OdometryNoise, PoseError
from beexp.sim.perception.noise import SensorNoise, draws, noisy_scan_cells_plain
from beexp.sim.perception.rays import build_ray_trie
from support.scans import RANGE, kernel_cells, noises, world

DRIFT = dict(odometry_noise_m=0.05, odometry_noise_rad=0.05)


def test_the_drift_is_a_random_walk_in_the_distance_and_stays_in_its_bounds():
    noise = OdometryNoise(sigma_m=0.05, sigma_rad=0.02)
    error = PoseError().drifted(noise, np.array([1.0, -2.0, 0.5]), 4.0)  # sqrt(4 m) = 2
    assert (error.row_m, error.col_m, error.heading) == pytest.approx((0.1, -0.2, 0.02))
    assert error.position_m == pytest.approx(math.hypot(0.1, 0.2))
    assert error.drifted(noise, np.array([3.0, 3.0, 3.0]), 0.0) == error  # no distance
    bounded = OdometryNoise(sigma_m=0.05, sigma_rad=0.02, max_m=0.1, max_rad=0.01)
    capped = PoseError().drifted(bounded, np.array([3.0, 4.0, -5.0]), 1.0)
    assert (capped.row_m, capped.col_m, capped.heading) == pytest.approx((0.06, 0.08, -0.01))
    # on the grid: whole cells and whole beams
    assert PoseError(0.14, -0.16, 0.0).offset(0.1) == (1, -2)
    assert PoseError(heading=math.radians(2.6)).beam_shift(360) == 3


@settings(deadline=None, max_examples=40)
@given(st.integers(0, 2**31), noises, st.integers(-3, 3), st.integers(-3, 3), st.integers(-9, 9))
def test_the_kernel_fused_at_a_believed_pose_equals_the_plain_twin(seed, noise, dr, dc, shift):
    occupied, robot = world(seed)
    trie = build_ray_trie(45, RANGE)
    uniform, normal = draws(np.random.default_rng(seed), 45)
    rows, cols = occupied.shape
    at = (min(max(robot[0] + dr, 0), rows - 1), min(max(robot[1] + dc, 0), cols - 1))
    want = noisy_scan_cells_plain(occupied, *robot, trie, RANGE, noise, uniform, normal, at, shift)
    assert kernel_cells(occupied, robot, trie, noise, uniform, normal, at, shift) == want


def open_room(size: int = 61) -> np.ndarray:
    occupied = np.zeros((size, size), bool)
    occupied[[0, -1], :] = occupied[:, [0, -1]] = True
    occupied[20:24, 35:38] = True  # something to hit inside the room
    return occupied


@pytest.mark.parametrize("offset", [(0, 0), (2, -1), (-3, 4)])
def test_a_scan_fused_at_a_shifted_position_is_the_true_scan_moved_there(offset):
    occupied, robot, trie = open_room(), (30, 30), build_ray_trie(90, RANGE)
    uniform, normal = np.ones((90, 4)), np.zeros(90)
    true = kernel_cells(occupied, robot, trie, SensorNoise(), uniform, normal)
    at = (robot[0] + offset[0], robot[1] + offset[1])
    moved = kernel_cells(occupied, robot, trie, SensorNoise(), uniform, normal, at)
    cols = occupied.shape[1]
    d = offset[0] * cols + offset[1]
    assert moved == {j + d: hit for j, hit in true.items()}
    assert any(moved.values())


def test_a_scan_fused_a_quarter_turn_off_is_the_true_scan_turned():
    """Shifted by n/4 beams the believed beam a has the cells (-col, row) of the true beam b."""
    occupied, robot, trie = open_room(), (30, 30), build_ray_trie(360, RANGE)
    uniform, normal = np.ones((360, 4)), np.zeros(360)
    true = kernel_cells(occupied, robot, trie, SensorNoise(), uniform, normal)
    turned = kernel_cells(occupied, robot, trie, SensorNoise(), uniform, normal, shift=90)
    cols = occupied.shape[1]

    def turn(j):
        r, c = divmod(j, cols)
        dr, dc = r - robot[0], c - robot[1]
        return (robot[0] - dc) * cols + robot[1] + dr

    assert turned == {turn(j): hit for j, hit in true.items()}
    assert kernel_cells(occupied, robot, trie, SensorNoise(), uniform, normal, shift=360) == true


def play(env, seed):
    env.reset(seed=seed)
    trace, errors, done = [], [], False
    while not done:
        _, reward, terminated, truncated, info = env.step(0)
        trace.append((info["decision"].chosen, info["steps"], reward, info["collisions"]))
        errors.append(info["pose_error_m"])
        done = terminated or truncated
    return trace, errors


def test_a_drifting_pose_is_the_same_episode_per_seed_and_the_truth_holds_the_robot():
    env = ExplorationEnv(scorers=["nearest"], max_steps=200, **DRIFT)
    poses = []
    scan = env._scan

    def recording_scan():  # the true cell of every scan: a cell the robot can stand on
        true = env._uncertainty.true_cell(env._state.robot)
        poses.append(bool(env._world.reachable[true]))
        return scan()

    env._scan = recording_scan
    first, errors = play(env, 5)
    again, _ = play(ExplorationEnv(scorers=["nearest"], max_steps=200, **DRIFT), 5)
    exact, exact_errors = play(ExplorationEnv(scorers=["nearest"], max_steps=200), 5)
    assert first == again and first != exact
    assert all(poses) and max(errors) > 0.05 and max(exact_errors) == 0.0
    slam = ExplorationEnv(scorers=["nearest"], max_steps=200, pose_error_max_m=0.1, **DRIFT)
    assert max(play(slam, 5)[1]) <= 0.1 + 1e-12


def test_a_drifting_pose_misplaces_the_map_and_the_plain_env_refuses_it():
    env = ExplorationEnv(scorers=["nearest"], max_steps=300, **DRIFT)
    play(env, 2)
    accuracy = env.map_accuracy()
    assert accuracy["misclassified"] > 0.0 and accuracy["correct_coverage"] < env._state.coverage
    from beexp.sim.plain import PlainExplorationEnv

    with pytest.raises(BeexpError, match="exact sensor and known pose"):
        PlainExplorationEnv(odometry_noise_m=0.01)
    with pytest.raises(BeexpError, match=r"odometry_noise_rad=4.0: must lie in \[0, "):
        ExplorationEnv(odometry_noise_rad=4.0)


def test_a_pose_preset_names_its_settings_and_known_changes_nothing():
    from support.jobs import compose_job

    exact = compose_job("eval", "method=nearest_frontier")
    assert compose_job("eval", "method=nearest_frontier", "pose=known").run_id == exact.run_id
    slam = compose_job("eval", "method=nearest_frontier", "pose=slam")
    assert slam.run_id != exact.run_id
    assert slam.env_label == (
        "default[odometry_noise_m=0.02,odometry_noise_rad=0.02,pose_error_max_m=0.1,"
        "pose_error_max_rad=0.05]"
    )
