"""Where an env's episodes get their ground truth and their start cells (:class:`MapSource`):
one fixed office or map file, built once, or a new generated map per episode seed
(docs/simulation.md, "Maps" and "Starts")."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from beexp.errors import BeexpError
from beexp.sim import maps
from beexp.sim.budget import announce_map
from beexp.sim.maps.resample import scaled_to
from beexp.sim.maps.world import START_MARGIN_M, START_TILE_M, World, start_split
from beexp.sim.perception.sensing import Lidar
from beexp.sim.settings import EnvConfig


class MapSource:
    """The maps of an env's episodes: the map file or fixed office of ``config`` (loaded and
    built once, then shared by every episode and every :meth:`ExplorationEnv.clone`), or a
    map drawn per episode from the episode's generator."""

    def __init__(self, config: EnvConfig):
        self.config = config
        self._file_map = (
            maps.load_map(config.map_path, config.resolution_m) if config.map_path else None
        )
        self._fixed_world: World | None = None
        self._starts_of: tuple = (None, None)  # (world, its start set of config.starts)

    @property
    def fixed(self) -> bool:
        """One map for every episode (a map file or the fixed office)."""
        return self._file_map is not None or self.config.layout == "fixed"

    @property
    def name(self) -> str:
        """``fixed:<fixed_map>``, ``file:<file name>`` or ``generated:<layout>`` (a new map per
        episode seed; ``random`` picks the layout)."""
        c = self.config
        if c.map_path:
            return f"file:{Path(c.map_path).name}"
        return f"fixed:{c.fixed_map}" if c.layout == "fixed" else f"generated:{c.layout}"

    def first_shape(self) -> tuple[int, int]:
        """The grid shape an env is built for: the map file's, else ``map_rows × map_cols``."""
        c = self.config
        return self._file_map.shape if self._file_map is not None else (c.map_rows, c.map_cols)

    def shape(self, rng: np.random.Generator, current: tuple[int, int]) -> tuple[int, int]:
        """The next episode's grid shape: a fixed map keeps ``current``; a generated one draws
        its side from ``map_sides_m`` with ``rng`` (one draw) when that list is not empty."""
        return current if self.fixed else self.config.map_shape(rng)

    def world(self, rng: np.random.Generator, shape: tuple[int, int], lidar: Lidar) -> World:
        """The next episode's ground truth on a grid of ``shape`` (:meth:`shape`), its
        observable set computed with ``lidar``; a generated layout draws from ``rng``."""
        c = self.config
        if self.fixed:
            if self._fixed_world is None:
                grid = (self._file_map if c.map_path
                        else scaled_to(maps.fixed_office(c.fixed_map, c.layout_shape(shape)),
                                       shape))  # fmt: skip
                announce_map(shape, self.name)
                self._fixed_world = World.build(np.asarray(grid, bool), c, lidar, self.name)
            return self._fixed_world
        layout = c.layout
        if layout == "random":
            layout = maps.LAYOUTS[int(rng.integers(len(maps.LAYOUTS)))]
        grid = scaled_to(maps.generate(layout, rng, c.layout_shape(shape)), shape)
        size = f":{shape[0]}x{shape[1]}" if c.map_sides_m else ""  # several sizes
        return World.build(grid, c, lidar, f"generated:{layout}{size}")

    def start(self, world: World, rng: np.random.Generator, given=None) -> tuple[int, int]:
        """The start cell of an episode on ``world``: ``given`` (a reachable cell, else a
        one-line error), or one drawn with ``rng`` from :meth:`starts`."""
        if given is None:
            starts = self.starts(world)
            start = starts[int(rng.integers(len(starts)))]
        else:
            start = np.asarray(given, np.int64)
            inside = start.shape == (2,) and all(
                0 <= v < n for v, n in zip(start, world.occupied.shape, strict=True)
            )
            if not (inside and world.reachable[start[0], start[1]]):
                raise BeexpError(
                    f"start {tuple(start)}: must be a reachable free cell (row, col) of the map"
                )
        return int(start[0]), int(start[1])

    def starts(self, world: World) -> np.ndarray:
        """The start cells episodes draw from on ``world`` (``EnvConfig.starts``), kept for
        the fixed map."""
        kind = self.config.starts
        if kind == "all":
            return world.starts
        if self._starts_of[0] is not world:
            self._starts_of = (world, start_split(world.starts, self.config.resolution_m)[kind])
        starts = self._starts_of[1]
        if len(starts) == 0:
            raise BeexpError(
                f"starts={kind!r}: no start cell of map {world.name} lies {START_MARGIN_M} m "
                f"inside a {START_TILE_M} m tile of that set (beexp.sim.maps.world.start_split); "
                "use starts=all"
            )
        return starts
