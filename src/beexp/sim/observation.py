"""What the policy sees: one observation *frame* per decision, k of them stacked (thesis §4.4).

Three designs, chosen by ``EnvConfig.observation``:

``full`` (the thesis, default)
    Per frame 2 channels on the whole map: the occupancy probability P(m | z) and the robot
    mask (the cells within the robot radius). Its shape is the map's, so a network trained
    on one map size cannot read another.
``window``
    Per frame 3 channels of ``observation_cells`` × ``observation_cells``, on any map size:
    (0) an egocentric window of ``window_m`` × ``window_m`` metres centred on the robot
    (cells beyond the map read 1: occupied, nothing to explore there); (1) the whole map's
    probability, block-averaged to the same grid (an overview); (2) the robot's cell on that
    overview. Both grids are resampled by block means, so the same metric map at another
    resolution gives nearly the same frame; at 0.1 m with the defaults the window is the
    map's cells one to one.
``candidates``
    Not a grid: the table of the decision's frontier candidates, one row of metric features
    each (:mod:`beexp.sim.candidates.features`), for a policy that chooses the frontier
    itself; the action is then a row of the table (:class:`beexp.sim.env.ExplorationEnv`).
    No frames are built.
``none``
    No channels (an empty (0, rows, cols) array): for policies that read no observation (the
    fixed and random scorers). ``beexp eval`` runs their episodes so, which spares building
    and stacking whole-map frames at every decision and changes nothing else.

A frame is a deterministic function of the belief and the robot cell, so the replay buffer
stores frames (quantised) and never needs the map.
"""

from __future__ import annotations

import gymnasium as gym
import numba
import numpy as np

from beexp.errors import BeexpError
from beexp.sim.candidates.features import candidate_table_columns

OBSERVATIONS = ("full", "window", "candidates", "none")
# The env settings that choose the design: what a policy sees, not how the world behaves.
OBSERVATION_SETTINGS = ("observation", "window_m", "observation_cells", "candidate_rows")


def draw_robot_mask(plane: np.ndarray, footprint: np.ndarray, cell) -> None:
    """Set to 1 the cells of ``plane`` (rows, cols) that the robot at ``cell`` covers: the
    robot channel of an observation frame. ``footprint``: (k, 2) offsets
    (:attr:`ExplorationEnv.robot_footprint`); offsets off the grid are dropped."""
    _draw_robot_mask(plane, footprint, int(cell[0]), int(cell[1]))


@numba.njit(cache=True, nogil=True)
def _draw_robot_mask(plane, footprint, row, col):
    rows, cols = plane.shape
    for k in range(footprint.shape[0]):
        r, c = row + footprint[k, 0], col + footprint[k, 1]
        if 0 <= r < rows and 0 <= c < cols:
            plane[r, c] = 1


def _blocks(size: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(first input index, input count as float64) of each of the ``n`` blocks of ``size``."""
    starts = (np.arange(n) * size) // n
    return starts, np.maximum(np.diff(starts, append=size), 1).astype(np.float64)


class BlockMean:
    """Block means of grids of one ``shape`` resampled to (``rows``, ``cols``): output cell
    (i, j) is the mean of input rows ⌊i·H/rows⌋ … ⌊(i+1)·H/rows⌋ − 1 and the same for
    columns; where the output is finer than the input, a block is the single input cell
    ⌊i·H/rows⌋ (nearest neighbour).

    The blocks' sums are taken rows first, then columns (``np.add.reduceat``), into buffers
    kept from call to call, and divided in place: the same bits as fresh arrays, without an
    allocation per frame (docs/benchmarks.md, "The window observation"). A call's result is a
    buffer that the next call overwrites (the grid itself when the shapes are equal)."""

    def __init__(self, shape, rows: int, cols: int):
        self.shape = (int(shape[0]), int(shape[1]))
        self.stages = []  # (axis, block starts, counts shaped to divide, sums buffer)
        height, width = self.shape
        if rows != height:
            starts, counts = _blocks(height, rows)
            self.stages.append((0, starts, counts[:, None], np.empty((rows, width))))
            height = rows
        if cols != width:
            starts, counts = _blocks(width, cols)
            self.stages.append((1, starts, counts[None, :], np.empty((height, cols))))

    def __call__(self, grid: np.ndarray) -> np.ndarray:
        out = np.asarray(grid, np.float64)
        for axis, starts, counts, sums in self.stages:
            out = np.add.reduceat(out, starts, axis=axis, out=sums)
            out /= counts
        return out


def block_mean(grid: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """``grid`` resampled to (rows, cols) by block means (:class:`BlockMean`), a new array
    (``grid`` itself when the shapes are equal)."""
    return BlockMean(np.shape(grid), rows, cols)(grid)


class FullMapObservation:
    """The thesis frame: probability and robot mask over the whole map (§4.4)."""

    name = "full"
    channels = 2

    def __init__(self, map_shape, footprint: np.ndarray):
        self.shape = tuple(map_shape)
        self.footprint = footprint

    def frame(self, probability: np.ndarray, robot) -> np.ndarray:
        out = np.zeros((2, *self.shape), np.float32)
        out[0] = probability
        draw_robot_mask(out[1], self.footprint, robot)
        return out


class WindowObservation:
    """An egocentric window, a whole-map overview and the robot on it (module docstring)."""

    name = "window"
    channels = 3

    def __init__(self, map_shape, resolution_m: float, window_m: float, cells: int):
        self.map_shape = tuple(map_shape)
        self.shape = (cells, cells)
        self.window = max(1, round(window_m / resolution_m))  # the window's side in map cells
        self._window_cells = np.empty((self.window, self.window))  # rewritten every frame
        self._window_means = BlockMean((self.window, self.window), cells, cells)
        self._overview_means = BlockMean(self.map_shape, cells, cells)

    def frame(self, probability: np.ndarray, robot) -> np.ndarray:
        n = self.shape[0]
        rows, cols = self.map_shape
        out = np.empty((3, n, n), np.float32)
        out[0] = self._window_means(self._window(probability, robot))
        out[1] = self._overview_means(probability)
        out[2] = 0.0
        out[2, robot[0] * n // rows, robot[1] * n // cols] = 1.0
        return out

    def _window(self, probability: np.ndarray, robot) -> np.ndarray:
        """The ``window`` × ``window`` cells centred on the robot; 1 beyond the map (a
        buffer that the next call overwrites)."""
        w = self.window
        top, left = robot[0] - w // 2, robot[1] - w // 2
        out = self._window_cells
        out.fill(1.0)
        r0, r1 = max(top, 0), min(top + w, self.map_shape[0])
        c0, c1 = max(left, 0), min(left + w, self.map_shape[1])
        if r0 < r1 and c0 < c1:
            out[r0 - top : r1 - top, c0 - left : c1 - left] = probability[r0:r1, c0:c1]
        return out


class NoObservation:
    """No channels: the observation of a policy that reads none (module docstring)."""

    name = "none"
    channels = 0

    def __init__(self, map_shape):
        self.shape = tuple(map_shape)

    def frame(self, probability: np.ndarray, robot) -> np.ndarray:
        return np.zeros((0, *self.shape), np.float32)


def make_observation(config, map_shape, footprint: np.ndarray):
    """The frame design of an :class:`beexp.sim.settings.EnvConfig` on a map of ``map_shape``."""
    if config.observation == "full":
        return FullMapObservation(map_shape, footprint)
    if config.observation in ("none", "candidates"):  # the candidate table is the env's
        return NoObservation(map_shape)
    if config.observation == "window":
        return WindowObservation(
            map_shape, config.resolution_m, config.window_m, config.observation_cells
        )
    raise BeexpError(
        f"observation {config.observation!r}: allowed {', '.join(OBSERVATIONS)}"
    )  # pragma: no cover (EnvConfig validates it first)


def env_spaces(config, observer) -> tuple[gym.spaces.Discrete, gym.spaces.Box]:
    """(action space, observation space) of an env of ``config`` whose frames ``observer``
    (:func:`make_observation`) builds: a scorer per action and ``frame_stack`` frames, or with
    ``observation=candidates`` a row of the candidate table per action and the table."""
    if config.observation == "candidates":
        width = len(candidate_table_columns(config.analysis_alphas))
        table = gym.spaces.Box(0.0, np.inf, (config.candidate_rows, width), np.float32)
        return gym.spaces.Discrete(config.candidate_rows), table
    shape = (observer.channels * config.frame_stack, *observer.shape)
    return gym.spaces.Discrete(len(config.scorers)), gym.spaces.Box(0.0, 1.0, shape, np.float32)
