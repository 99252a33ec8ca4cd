"""What the robot can get wrong (docs/noise.md): the noisy LiDAR
(:mod:`beexp.sim.perception.noise`) and the drifting pose (:mod:`beexp.sim.navigation.pose`),
with the episode's draws for both.

Each has a generator of its own, seeded from the episode seed and a stream constant
(``default_rng([seed, NOISE_STREAM])``, ``default_rng([seed, POSE_STREAM])``): the same seed
gives the same noisy episode, and the draws are the same for every method on that seed (a
random scorer draws from the env's own stream), so paired comparisons stay paired. With every
setting at 0 nothing here runs and the env is the thesis' env, bit for bit.
"""

from __future__ import annotations

import numpy as np

from beexp.sim.navigation.pose import POSE_SETTINGS, OdometryNoise, PoseError
from beexp.sim.perception.noise import NOISE_SETTINGS, SensorNoise, draws
from beexp.sim.perception.sensing import Lidar

# Every setting of the sensor noise and the pose error; all 0: the thesis' robot.
UNCERTAINTY_SETTINGS = (*NOISE_SETTINGS, *POSE_SETTINGS)
NOISE_STREAM = 0x5E45  # the noisy LiDAR's generator: (episode seed, NOISE_STREAM)
POSE_STREAM = 0x905E  # the odometry's generator: (episode seed, POSE_STREAM)


class Uncertainty:
    """The sensor noise and pose error of one env, and their state in the current episode.

    Attributes:
        sensor: the LiDAR's noise, or None for the thesis' exact sensor.
        odometry: the odometry's drift, or None for a known pose.
        pose: the current :class:`~beexp.sim.navigation.pose.PoseError` (zero at reset).
    """

    def __init__(self, config):
        sensor, odometry = SensorNoise.of(config), OdometryNoise.of(config)
        self.sensor = sensor if sensor.enabled else None
        self.odometry = odometry if odometry.enabled else None
        self.resolution_m = config.resolution_m
        self.pose = PoseError()
        self._scan_noise = self.sensor or SensorNoise()  # a drifting pose alone: no event
        self._no_draws: tuple[np.ndarray, np.ndarray] | None = None  # made on the first scan

    @property
    def enabled(self) -> bool:
        """Whether anything is uncertain (the env then drives in its stepwise loop)."""
        return self.sensor is not None or self.odometry is not None

    def reset(self, seed: int | None, np_random: np.random.Generator) -> None:
        """The generators of an episode: from ``seed``, or one draw of ``np_random`` when the
        episode has none; the pose error back to zero."""
        self.pose = PoseError()
        if not self.enabled:
            return
        episode = int(np_random.integers(2**63) if seed is None else seed)
        self._sensor_rng = np.random.default_rng([episode, NOISE_STREAM])
        self._pose_rng = np.random.default_rng([episode, POSE_STREAM])

    def true_cell(self, believed: tuple[int, int], pose: PoseError | None = None):
        """Where the robot is in the world when it believes itself on ``believed`` with the
        pose error ``pose`` (None: the current one)."""
        d_row, d_col = (pose or self.pose).offset(self.resolution_m)
        return believed[0] - d_row, believed[1] - d_col

    def moved(self, believed: tuple[int, int], distance_m: float, standable: np.ndarray) -> None:
        """Drift the pose error over a motion step of ``distance_m`` that ended on the
        believed cell ``believed``; kept as it was when the drifted true cell is not one the
        robot can stand on (``standable``, the ground truth)."""
        if self.odometry is None:
            return
        drifted = self.pose.drifted(self.odometry, self._pose_rng.standard_normal(3), distance_m)
        row, col = self.true_cell(believed, drifted)
        rows, cols = standable.shape
        if 0 <= row < rows and 0 <= col < cols and standable[row, col]:
            self.pose = drifted

    def scan(self, lidar: Lidar, occupied: np.ndarray, log_odds: np.ndarray,
             believed: tuple[int, int]) -> float:  # fmt: skip
        """One scan measured at the true pose and fused at the believed one
        (:meth:`~beexp.sim.perception.sensing.Lidar.scan_noisy`); the map-entropy change."""
        n_beams = lidar.trie.n_beams
        if self.sensor is not None:
            uniform, normal = draws(self._sensor_rng, n_beams)
        else:
            if self._no_draws is None:
                self._no_draws = np.ones((n_beams, 4)), np.zeros(n_beams)  # no event fires
            uniform, normal = self._no_draws
        return lidar.scan_noisy(
            occupied, log_odds, *self.true_cell(believed), self._scan_noise, uniform, normal,
            at=believed, shift=self.pose.beam_shift(n_beams),
        )  # fmt: skip
