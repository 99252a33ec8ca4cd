"""RGB pictures of an episode: ground truth, belief with frontiers, occupancy (thesis Fig. 2.1)."""

from __future__ import annotations

import numpy as np

ROBOT = (220, 30, 30)
FRONTIER = (0, 200, 220)
PATH = (40, 90, 230)
GOAL = (230, 0, 200)


def _gray(values: np.ndarray) -> np.ndarray:
    level = np.clip(values * 255.0, 0, 255).astype(np.uint8)
    return np.repeat(level[..., None], 3, axis=2)


def _mark(image, cells, colour):
    cells = np.asarray(cells, np.int64).reshape(-1, 2)
    image[cells[:, 0], cells[:, 1]] = colour


def render_panels(occupied, probability, frontier, robot, path, goal, scale: int = 4):
    """Three panels side by side as one (rows·scale, 3·cols·scale + gaps, 3) uint8 image.

    Left: ground truth (white free, black occupied) and the robot. Middle: the belief
    (white free, grey unknown, black occupied) with frontier cells, the current path, goal and
    robot. Right: occupancy probability, brighter = more likely occupied.

    Args:
        occupied: (rows, cols) bool ground truth.
        probability: (rows, cols) float occupancy belief.
        frontier: (rows, cols) bool frontier mask.
        robot: (row, col); path: (k, 2) cells; goal: (row, col) or None.
        scale: pixels per cell.
    """
    truth = _gray(~occupied)
    _mark(truth, [robot], ROBOT)
    belief = _gray(1.0 - probability)
    belief[frontier] = FRONTIER
    if len(path):
        _mark(belief, path, PATH)
    if goal is not None:
        _mark(belief, [goal], GOAL)
    _mark(belief, [robot], ROBOT)
    occupancy = _gray(probability)
    gap = np.full((occupied.shape[0], 2, 3), 255, np.uint8)
    image = np.concatenate([truth, gap, belief, gap, occupancy], axis=1)
    return np.repeat(np.repeat(image, scale, axis=0), scale, axis=1)
