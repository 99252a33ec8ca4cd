"""How much memory an env needs, estimated before it allocates anything, and the limit.

An env process holds per-map grids (belief, costmap, search, frontier and visibility
scratch, the ground truth's reachable and observable cells, the observation frames) and the
LiDAR's ray trie, which grows with beams × range. :func:`env_estimate` adds these up from the
settings alone; :class:`beexp.sim.settings.EnvConfig` refuses settings whose estimate is above
:func:`memory_limit` (the largest generated map, the tries, the visibility padding, the
frames and an observation window, the costmap's disc of offsets), and the map loaders refuse
a map file whose image or grid would be (its cells are known only there). The limit is per
episode process: ``workers=N`` runs N of them.

The constants are measured peaks (``ru_maxrss`` of a reset and a decision on free maps of
400² to 1200² cells, 2 m and 5–100 m ranges; the disc's and the window's with tracemalloc),
rounded up, so the estimate is an upper bound of the same order, never an exact count.
"""

from __future__ import annotations

import logging
import math
import os

from beexp.errors import BeexpError

LIMIT_VARIABLE = "BEEXP_MAX_MEMORY_GB"
DEFAULT_LIMIT_GB = 4.0
GB = 1e9
BYTES_PER_CELL = 256  # every per-map grid of the env and its set-up, frames aside (~250 measured)
BYTES_PER_PIXEL = 32  # decoding, classifying and cropping a map image (~25 measured)
BYTES_PER_RAY_CELL = 160  # a ray-trie node while it is built and used (~156 measured)
BYTES_PER_PADDED_CELL = 40  # the information gain's padded copies of the belief (33 allocated)
BYTES_PER_FRAME_VALUE = 8  # float32, held in the frame stack and in the stacked observation
BYTES_PER_DISC_CELL = 48  # the costmap's offsets within its radius, a (2k+1)² square (~42 measured)
BYTES_PER_WINDOW_CELL = 12  # an observation window's map cells and block means (~9 measured)
# A map file's cell, checked when it is loaded: the grids and the thesis' whole-map frames
# (2 channels, frame_stack 3), which the loader cannot know better.
BYTES_PER_FILE_MAP_CELL = BYTES_PER_CELL + 2 * 3 * BYTES_PER_FRAME_VALUE
LARGE_MAP_CELLS = 1_000_000  # a map whose set-up is announced (INFO) before it starts

log = logging.getLogger("beexp")


def memory_limit() -> float:
    """The limit in bytes: ``BEEXP_MAX_MEMORY_GB`` (a number of GB > 0), 4 GB by default."""
    text = os.environ.get(LIMIT_VARIABLE, "").strip()
    if not text:
        return DEFAULT_LIMIT_GB * GB
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise BeexpError(f"{LIMIT_VARIABLE}={text!r}: must be a number of GB > 0")
    return value * GB


def ray_cells(beams: int, range_cells: float) -> int:
    """The most nodes a ray trie of ``beams`` beams of ``range_cells`` cells can have (each
    beam adds at most one node per cell it crosses, the origin is shared)."""
    return int(beams) * math.ceil(range_cells) + 1


def env_estimate(
    shape: tuple[int, int],
    rays: list[tuple[int, float]],
    frame_values: int,
    radius_cells: float = 0.0,
    window_cells: int = 0,
) -> dict[str, float]:
    """Bytes an env needs, by part: ``map`` (its grids on a map of ``shape``; (0, 0) when
    the map is not known yet), ``rays`` (one trie per (beams, range in cells) of ``rays``),
    ``padding`` (the border by which the information gain pads its belief copies: the
    longest range on each side; the copies' map cells are in ``map``), ``frames``
    (``frame_values`` observation values, stacked, plus the ``window_cells`` × ``window_cells``
    map cells an egocentric window crops) and ``disc`` (the costmap's offsets within
    ``radius_cells``, the larger of the robot and inflation radii in cells).

    The settings' ranges (:data:`beexp.sim.setting_checks.RANGES`) keep every count finite."""
    rows, cols = (int(v) for v in shape)
    pad = 2 * (math.ceil(max(r for _, r in rays)) + 1)
    side = 2 * math.ceil(radius_cells) + 1
    return {
        "map": float(rows) * cols * BYTES_PER_CELL,
        "rays": float(sum(ray_cells(b, r) for b, r in rays)) * BYTES_PER_RAY_CELL,
        "padding": (float(rows + pad) * (cols + pad) - float(rows) * cols) * BYTES_PER_PADDED_CELL,
        "frames": float(frame_values) * BYTES_PER_FRAME_VALUE
        + float(window_cells) ** 2 * BYTES_PER_WINDOW_CELL,
        "disc": float(side) ** 2 * BYTES_PER_DISC_CELL,
    }


def _gb(n: float) -> str:
    return f"{n / GB:.3g} GB"


def map_file_estimate(pixels: int, cells: int) -> dict[str, float]:
    """Bytes to load a map image of ``pixels`` pixels (``image``) and to run an env on its
    ``cells`` cells (``map``, :data:`BYTES_PER_FILE_MAP_CELL`)."""
    return {
        "image": float(pixels) * BYTES_PER_PIXEL,
        "map": float(cells) * BYTES_PER_FILE_MAP_CELL,
    }


def _raised(total: float) -> str:
    """A limit that lets ``total`` bytes through, in whole GB (or 2 digits when absurd)."""
    gb = total / GB
    return str(max(1, math.ceil(gb))) if gb < 1e6 else f"{gb:.2g}"


def check(parts: dict[str, float], what: str, lower: str, error=BeexpError) -> None:
    """Refuse (a one-line ``error``) when the parts' sum is above :func:`memory_limit`.

    Args:
        parts: bytes by part (:func:`env_estimate`, :func:`map_file_estimate`).
        what: the settings or file the estimate is for, named in the message.
        lower: which settings bring it down, named in the message.
        error: the exception class (a loader raises :class:`beexp.errors.MapError`).
    """
    total, limit = sum(parts.values()), memory_limit()
    if total <= limit:
        return
    shown = ", ".join(f"{k} {_gb(v)}" for k, v in parts.items() if v >= 0.01 * total)
    raise_it = (
        f", or raise the limit with {LIMIT_VARIABLE}={_raised(total)}"
        if math.isfinite(total)
        else ""
    )
    raise error(
        f"{what} needs about {_gb(total)} of memory ({shown}), above the limit of "
        f"{_gb(limit)} per episode process: {lower}{raise_it}"
    )


def announce_map(shape: tuple[int, int], source: str = "") -> bool:
    """Log one INFO line (logger ``beexp``) before a map of more than 1 M cells is set up
    (its reachable and observable cells take long to compute on a large map); returns
    whether it did."""
    rows, cols = (int(v) for v in shape)
    if rows * cols <= LARGE_MAP_CELLS:
        return False
    name = f"map {source}" if source else "map"
    log.info(
        "%s: %d x %d cells (%.1f M): setting it up (reachable and observable cells) takes a while",
        name,
        rows,
        cols,
        rows * cols / 1e6,
    )
    return True


def config_estimate(c) -> tuple[dict, str, str]:
    """(bytes by part, what, what lowers it) of an :class:`~beexp.sim.settings.EnvConfig`:
    the arguments of :func:`check`. The map part is the largest generated map; a map file's
    cells are checked when it is loaded (:mod:`beexp.sim.maps.loaders`)."""
    shape = (0, 0) if c.map_path is not None else c.largest_generated_shape()
    rays = [(c.beams(c.n_beams), c.sensor_range_m / c.resolution_m)]
    if (c.visibility_beams, c.visibility_range_m) != (c.n_beams, c.sensor_range_m):
        rays.append((c.beams(c.visibility_beams), c.visibility_range_m / c.resolution_m))
    if c.observation == "full":
        frame_values = 2 * shape[0] * shape[1]
    elif c.observation == "window":
        frame_values = 3 * c.observation_cells**2
    else:
        frame_values = 0
    window = max(1, round(c.window_m / c.resolution_m)) if c.observation == "window" else 0
    radius = max(c.robot_radius_m, c.inflation_radius_m) / c.resolution_m
    parts = env_estimate(
        shape, rays, frame_values * c.frame_stack, radius_cells=radius, window_cells=window
    )
    largest = max(parts, key=parts.get)
    map_part = f"map {shape[0]} x {shape[1]} cells, " if c.map_path is None else ""
    what = (
        f"the env ({map_part}n_beams={c.n_beams} and sensor_range_m="
        f"{c.sensor_range_m}, visibility_beams={c.visibility_beams} and "
        f"visibility_range_m={c.visibility_range_m} at resolution_m={c.resolution_m}, "
        f"frame_stack={c.frame_stack})"
    )
    lower = {
        "map": "use a smaller map (map_rows, map_cols, map_sides_m) or a coarser resolution_m",
        "rays": "lower sensor_range_m, visibility_range_m, n_beams or visibility_beams",
        "padding": "lower sensor_range_m or visibility_range_m",
        "frames": "lower frame_stack or observation_cells, or use observation=window"
        if c.observation != "window"
        else "lower frame_stack, observation_cells or window_m, or use a coarser resolution_m",
        "disc": "lower inflation_radius_m and robot_radius_m, or use a coarser resolution_m",
    }[largest]
    return parts, what, lower
