"""A ground-truth map with what the metrics need (:class:`World`)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np
from scipy import ndimage

from beexp.errors import BeexpError
from beexp.sim.maps.observable import observable_cells
from beexp.sim.navigation.distance import obstacle_distance
from beexp.sim.perception.sensing import Lidar
from beexp.sim.settings import EnvConfig


@numba.njit(cache=True, nogil=True)
def update_known(log_odds, cells, known, counted, unknown_lo, unknown_hi) -> int:
    """Refresh ``known`` (flat bool: log odds outside the unknown band) at ``cells`` (flat
    indices, e.g. those a scan changed); returns the change in the number of known cells
    among those ``counted`` (flat bool), so a coverage count needs no pass over the map."""
    change = 0
    for j in cells:
        lo = log_odds[j]
        now = lo < unknown_lo or lo > unknown_hi
        if now != known[j]:
            known[j] = now
            if counted[j]:
                change += 1 if now else -1
    return change


START_TILE_M, START_MARGIN_M = 2.0, 0.5  # start_split's checkerboard


def start_split(starts: np.ndarray, resolution_m: float) -> dict[str, np.ndarray]:
    """The start cells ``starts`` ((m, 2) int64) split into two disjoint sets at least 1 m
    apart, for training and for evaluation on the same map (``EnvConfig.starts``).

    The map is tiled into a checkerboard of ``START_TILE_M`` = 2 m squares; a start belongs to
    ``train`` on the even tiles and to ``eval`` on the odd ones if its cell centre lies at
    least ``START_MARGIN_M`` = 0.5 m inside its tile, and to neither otherwise. A train and an
    eval start lie in different tiles, each 0.5 m inside its own, so they are at least 1 m
    apart. Returns ``{"all": starts, "train": …, "eval": …}``."""
    centre = (starts + 0.5) * resolution_m
    tile = np.floor(centre / START_TILE_M)
    inside = centre - tile * START_TILE_M
    kept = np.all((inside >= START_MARGIN_M) & (inside <= START_TILE_M - START_MARGIN_M), axis=1)
    even = tile.sum(axis=1) % 2 == 0
    return {"all": starts, "train": starts[kept & even], "eval": starts[kept & ~even]}


@dataclass(frozen=True)
class World:
    """A ground-truth map with what the metrics need, computed once per map.

    Attributes:
        occupied: (rows, cols) bool ground truth.
        reachable: (rows, cols) bool, cells the robot can stand on in the main free
            component (farther than the robot radius from obstacles, 4-connected, which is
            the planner's connectivity since diagonal moves may not cut corners).
        observable: (k,) int64 flat indices of free cells visible from some reachable cell;
            coverage is the known share of these (docs/simulation.md).
        starts: (m, 2) int64 candidate start cells.
        name: where the map came from: ``fixed:<fixed_map>``, ``generated:<layout>`` (with
            the episode seed; ``:<rows>x<cols>`` after it with ``map_sides_m``) or
            ``file:<file name>``.
    """

    occupied: np.ndarray
    reachable: np.ndarray
    observable: np.ndarray
    starts: np.ndarray
    name: str = ""

    @cached_property
    def observable_mask(self) -> np.ndarray:
        """(rows * cols,) bool, the ``observable`` cells."""
        mask = np.zeros(self.occupied.size, np.bool_)
        mask[self.observable] = True
        return mask

    @cached_property
    def digest(self) -> str:
        """16 hex digits of SHA-1 over the ground truth's shape and cells: the map's identity
        (two maps share it only if every cell is the same)."""
        h = hashlib.sha1(np.asarray(self.occupied.shape, np.int64).tobytes())
        h.update(np.packbits(self.occupied).tobytes())
        return h.hexdigest()[:16]

    def map_accuracy(self, log_odds: np.ndarray, unknown_lo: float, unknown_hi: float) -> dict:
        """A belief against this ground truth over its known cells — log odds outside
        [``unknown_lo``, ``unknown_hi``], as the coverage counts them (docs/noise.md):
        ``unsafe_free``, the share of them on the free side (log odds < 0) that are truly
        occupied (the safety figure); ``false_occupied``, the share on the occupied side that
        are truly free; ``misclassified``, their sum; ``correct_coverage``, the share of the
        observable cells known on the free side (the coverage, counting only correct cells)."""
        flat = log_odds.reshape(-1)
        known = (flat < unknown_lo) | (flat > unknown_hi)
        truth = self.occupied.reshape(-1)
        free_side = known & (flat < 0.0)
        n_known = int(np.count_nonzero(known))
        unsafe = np.count_nonzero(free_side & truth) / n_known if n_known else 0.0
        false = np.count_nonzero(known & (flat > 0.0) & ~truth) / n_known if n_known else 0.0
        n = len(self.observable)
        correct = np.count_nonzero(free_side[self.observable]) / n if n else 1.0
        return {"unsafe_free": unsafe, "false_occupied": false, "misclassified": unsafe + false,
                "correct_coverage": correct}  # fmt: skip

    @classmethod
    def build(cls, occupied: np.ndarray, config: EnvConfig, lidar: Lidar, name: str = "") -> World:
        res = config.resolution_m
        dist = obstacle_distance(occupied)
        standable = ~occupied & (dist > config.robot_radius_m / res)
        labels, n = ndimage.label(standable)
        if n == 0:
            raise BeexpError(
                f"map has no cell farther than robot_radius_m={config.robot_radius_m} from "
                "obstacles: nowhere to start"
            )
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        reachable = labels == int(np.argmax(sizes))
        observable = observable_cells(occupied, reachable, lidar.trie)
        clear = reachable & (dist >= config.start_clearance_m / res)
        starts = np.argwhere(clear if clear.any() else reachable).astype(np.int64)
        return cls(occupied, reachable, observable, starts, name)
