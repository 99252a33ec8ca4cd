"""beexp.sim.uncertainty: when the robot's sensing or pose is uncertain, where it truly is,
how the pose error drifts (only onto cells it can stand on), and that the episode's draws come
from the episode seed's own streams."""

from __future__ import annotations

import numpy as np
import pytest

from beexp.sim.navigation.pose import PoseError
from beexp.sim.settings import EnvConfig
from beexp.sim.uncertainty import NOISE_STREAM, POSE_STREAM, UNCERTAINTY_SETTINGS, Uncertainty

DRIFT = {"odometry_noise_m": 0.05, "odometry_noise_rad": 0.02}


@pytest.mark.parametrize(
    ("settings", "sensor", "odometry"),
    [({}, False, False), ({"beam_dropout": 0.1}, True, False), (DRIFT, False, True),
     ({"range_noise_m": 0.02, **DRIFT}, True, True)],
)  # fmt: skip
def test_it_is_enabled_exactly_when_a_setting_is_not_zero(settings, sensor, odometry):
    uncertainty = Uncertainty(EnvConfig(**settings))
    assert (uncertainty.sensor is not None, uncertainty.odometry is not None) == (sensor, odometry)
    assert uncertainty.enabled == (sensor or odometry)
    assert set(settings) <= set(UNCERTAINTY_SETTINGS)


def test_the_true_cell_is_the_believed_one_less_the_pose_error_in_cells():
    uncertainty = Uncertainty(EnvConfig(resolution_m=0.1, **DRIFT))
    assert uncertainty.true_cell((10, 20)) == (10, 20)  # zero error at first
    error = PoseError(row_m=0.21, col_m=-0.14, heading=0.0)
    assert uncertainty.true_cell((10, 20), error) == (8, 21)


def test_the_pose_drifts_only_onto_cells_the_robot_can_stand_on():
    uncertainty = Uncertainty(EnvConfig(**DRIFT))
    uncertainty.reset(3, np.random.default_rng(0))
    nowhere = np.zeros((50, 50), bool)
    for _ in range(20):
        uncertainty.moved((25, 25), 0.1, nowhere)
    assert uncertainty.pose == PoseError()
    anywhere = np.ones((50, 50), bool)
    for _ in range(20):
        uncertainty.moved((25, 25), 0.1, anywhere)
    assert uncertainty.pose.position_m > 0.0
    uncertainty.reset(3, np.random.default_rng(0))
    assert uncertainty.pose == PoseError()  # back to zero for the next episode


def test_a_known_pose_never_drifts():
    uncertainty = Uncertainty(EnvConfig(beam_dropout=0.1))
    uncertainty.reset(1, np.random.default_rng(0))
    uncertainty.moved((5, 5), 1.0, np.ones((10, 10), bool))
    assert uncertainty.pose == PoseError()


def test_the_draws_come_from_the_episode_seed_s_own_streams():
    uncertainty = Uncertainty(EnvConfig(beam_dropout=0.1, **DRIFT))
    uncertainty.reset(7, np.random.default_rng(123))
    sensor = uncertainty._sensor_rng.random(4)
    pose = uncertainty._pose_rng.random(4)
    np.testing.assert_array_equal(sensor, np.random.default_rng([7, NOISE_STREAM]).random(4))
    np.testing.assert_array_equal(pose, np.random.default_rng([7, POSE_STREAM]).random(4))
    # an episode without a seed takes one from the env's generator, the same for the same one
    uncertainty.reset(None, np.random.default_rng(5))
    first = uncertainty._sensor_rng.random(4)
    uncertainty.reset(None, np.random.default_rng(5))
    np.testing.assert_array_equal(first, uncertainty._sensor_rng.random(4))
