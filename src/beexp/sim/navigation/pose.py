"""Pose uncertainty (docs/noise.md, "Pose uncertainty"): the robot's believed pose drifts from
its true pose as its odometry integrates noisy motion.

The env's robot cell is the *believed* one: the planner, the candidates and the observation
start from it, and the scan is fused there. The robot moves and senses in the true world, at
the believed pose minus the pose error ``e = believed − true`` (row and column in metres,
heading in radians). ``e`` is a random walk in the distance driven: after a motion step of
``d`` metres each of its three parts grows by a normal step of standard deviation
``σ · √d`` (σ = ``odometry_noise_m`` for the position axes, ``odometry_noise_rad`` for the
heading), so the error after ``D`` metres has σ√D per part. A SLAM back end's corrections keep
the error bounded: with ``pose_error_max_m`` > 0 the position error is scaled back onto that
radius when it leaves it, with ``pose_error_max_rad`` > 0 the heading error is clipped.

On the grid the error acts whole: the true cell is the believed cell minus the rounded
position error (:meth:`PoseError.offset`) and the scan's beams turn by the heading error
rounded to the beam spacing (:meth:`PoseError.beam_shift`). A drift that would put the true
robot on a cell it cannot stand on is not applied (the robot stays where the ground truth lets
it be; the draws are used either way, so the stream stays aligned with the motion steps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

# The env settings of the pose uncertainty (beexp.sim.settings.EnvConfig); all 0: the thesis'
# known pose.
POSE_SETTINGS = ("odometry_noise_m", "odometry_noise_rad", "pose_error_max_m",
                 "pose_error_max_rad")  # fmt: skip


@dataclass(frozen=True)
class OdometryNoise:
    """The odometry's drift (module docstring): σ of the position error per axis and of the
    heading error after one metre driven, and their bounds (0: unbounded)."""

    sigma_m: float = 0.0
    sigma_rad: float = 0.0
    max_m: float = 0.0
    max_rad: float = 0.0

    @classmethod
    def of(cls, config) -> OdometryNoise:
        """The drift of an :class:`~beexp.sim.settings.EnvConfig`."""
        return cls(config.odometry_noise_m, config.odometry_noise_rad, config.pose_error_max_m,
                   config.pose_error_max_rad)  # fmt: skip

    @property
    def enabled(self) -> bool:
        return self.sigma_m > 0 or self.sigma_rad > 0


@dataclass(frozen=True)
class PoseError:
    """Believed minus true pose: ``row_m``, ``col_m`` (metres) and ``heading`` (radians)."""

    row_m: float = 0.0
    col_m: float = 0.0
    heading: float = 0.0

    def offset(self, resolution_m: float) -> tuple[int, int]:
        """The position error in whole cells: true cell = believed cell − offset."""
        return round(self.row_m / resolution_m), round(self.col_m / resolution_m)

    def beam_shift(self, n_beams: int) -> int:
        """The heading error in whole beams of a scan of ``n_beams``."""
        return round(self.heading / (2.0 * math.pi / n_beams))

    @property
    def position_m(self) -> float:
        """The distance between the believed and the true position, metres."""
        return math.hypot(self.row_m, self.col_m)

    def drifted(self, noise: OdometryNoise, normal: np.ndarray, distance_m: float) -> PoseError:
        """The error after driving ``distance_m`` with the three standard normals ``normal``
        (row, col, heading), bounded as ``noise`` says."""
        scale = math.sqrt(max(distance_m, 0.0))
        row = self.row_m + noise.sigma_m * scale * float(normal[0])
        col = self.col_m + noise.sigma_m * scale * float(normal[1])
        heading = self.heading + noise.sigma_rad * scale * float(normal[2])
        norm = math.hypot(row, col)
        if noise.max_m > 0 and norm > noise.max_m:
            row, col = row * noise.max_m / norm, col * noise.max_m / norm
        if noise.max_rad > 0:
            heading = min(max(heading, -noise.max_rad), noise.max_rad)
        return replace(self, row_m=row, col_m=col, heading=heading)
