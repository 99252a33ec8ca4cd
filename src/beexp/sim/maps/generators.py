"""Synthetic layouts (thesis §5.1, Fig. 5.1): offices, classrooms and the fixed offices."""

from __future__ import annotations

import functools
import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from beexp.errors import MapError
from beexp.sim.maps.checks import layout_problems, validate_ground_truth

LAYOUTS = ("office", "classroom")
_MIN_SIDE_CELLS = 40  # smallest generated map side
_DOOR_CELLS = (8, 12)  # door width, inclusive
_CORRIDOR_CELLS = (12, 16)  # corridor width, inclusive
_GAP_CELLS = 6  # free cells around furniture: 0.6 m, twice the 0.3 m robot diameter
_MIN_ROOM_CELLS = 16  # narrowest room: a door, its jambs and one furniture block fit
_MIN_BAND_CELLS = 12  # shallowest row of office rooms beside a corridor
_MAX_DRAWS = 200
_Rect = namedtuple("_Rect", "r0 r1 c0 c1")  # free interior [r0, r1) x [c0, c1) of a room, cells


def generate(layout: str, rng: np.random.Generator, shape=(100, 100)) -> np.ndarray:
    """Draw a ground truth of ``layout`` ("office" or "classroom"), bool (rows, cols).

    Raises:
        MapError: unknown layout, or a shape side < 40.
    """
    builders = {"office": generate_office, "classroom": generate_classroom}
    if layout not in builders:
        raise MapError(f"map layout {layout!r}: allowed {', '.join(LAYOUTS)}")
    return builders[layout](rng, shape)


@dataclass(frozen=True)
class OfficeStyle:
    """How an office is built: inner wall thickness, solid blocks, furniture.

    Attributes:
        wall_cells: (least, most) thickness of the walls between rooms and corridors, cells.
        solid_p: chance that a run of rooms leaves its room at the outer wall solid.
        furnished: rooms hold a grid of solid furniture blocks.
        max_free_fraction: the generator re-draws maps with more free space than this.
    """

    wall_cells: tuple[int, int] = (1, 2)
    solid_p: float = 0.2
    furnished: bool = True
    max_free_fraction: float = 0.85


FURNISHED = OfficeStyle()
OPEN = OfficeStyle(wall_cells=(1, 1), solid_p=0.0, furnished=False, max_free_fraction=0.97)

# The fixed maps (``layout=fixed``, ``fixed_map=NAME``): generator seed and style. The thesis'
# Fig. 5.1 map is not published; both stand in for it (docs/calibration.md says which is the
# default and why).
FIXED_OFFICES = {"furnished": (5, FURNISHED), "open": (11, OPEN)}


def generate_office(
    rng: np.random.Generator, shape=(100, 100), style: OfficeStyle = FURNISHED
) -> np.ndarray:
    """Draw an office (thesis Fig. 5.1): corridors with rooms along them.

    A main corridor 12-16 cells wide crosses the map; on half of the maps wide enough a second
    one branches off at right angles (a T or a cross). Rooms, >= 16 cells wide and split by
    walls 1-2 cells thick, line both sides; each has a door 8-12 cells wide onto a corridor, some
    a second one to a neighbour. In one in five runs of rooms the room at the outer wall is
    left solid (a closed core, or a non-rectangular building). Rooms hold a grid of furniture
    blocks (4-8 x 6-12 cells, one in ten left out) with >= 6 free cells to walls and each other.
    The layout is randomly transposed and flipped. ``style`` changes the wall thickness, the
    solid blocks and the furniture (:data:`OPEN`: 1-cell walls, neither blocks nor furniture).

    Args:
        rng: the only source of randomness.
        shape: (rows, cols), each >= 40.
        style: :class:`OfficeStyle`.

    Returns:
        bool array ``shape``, True = occupied, with a 1-cell outer wall.
    """
    return _draw(functools.partial(_office_once, style=style), rng, shape, style.max_free_fraction)


def generate_classroom(rng: np.random.Generator, shape=(100, 100)) -> np.ndarray:
    """Draw a classroom block: 2-4 large rooms with rows of desks.

    Rooms come as 2-3 strips, a 2x2 grid, or 1-2 rooms on each side of a corridor; doors 8-12
    cells wide join every room onto the corridor and along a random spanning tree, plus a few
    extra. Desks are 3-5 x 5-10 cells in a grid with 6-7 free cells between desks and to the
    walls; one in ten is left out.

    Args:
        rng: the only source of randomness.
        shape: (rows, cols), each >= 40.

    Returns:
        bool array ``shape``, True = occupied, with a 1-cell outer wall.
    """
    return _draw(_classroom_once, rng, shape)


def fixed_office(name: str = "open", shape=(100, 100)) -> np.ndarray:
    """A fixed office used for training and evaluation (stand-ins for thesis Fig. 5.1).

    ``generate_office(np.random.default_rng(seed), shape, style)`` with the seed and style of
    ``FIXED_OFFICES[name]``; numpy's PCG64 stream is the same on every machine.

    * ``furnished`` (seed 5): a horizontal and a vertical corridor crossing near the centre,
      two rooms in each quarter, 14 solid furniture blocks, walls 1–2 cells.
    * ``open`` (seed 11, :data:`OPEN`): side rooms off a shared corridor, 1-cell walls, no
      furniture and no solid blocks, so nearly every cell can be observed.

    Returns:
        read-only bool array ``shape``, True = occupied; cached, the same object every call.
    """
    if name not in FIXED_OFFICES:
        raise MapError(f"fixed map {name!r}: allowed {', '.join(FIXED_OFFICES)}")
    return _fixed_office(name, _check_shape(shape))


@functools.lru_cache(maxsize=8)
def _fixed_office(name: str, shape: tuple[int, int]) -> np.ndarray:
    seed, style = FIXED_OFFICES[name]
    grid = generate_office(np.random.default_rng(seed), shape, style)
    grid.flags.writeable = False
    return grid


def _check_shape(shape) -> tuple[int, int]:
    try:
        rows, cols = (int(side) for side in shape)
    except (TypeError, ValueError):
        rows = cols = 0
    if min(rows, cols) < _MIN_SIDE_CELLS:
        raise MapError(f"map shape {shape!r}: need (rows, cols), each an int >= {_MIN_SIDE_CELLS}")
    return rows, cols


def _draw(build, rng: np.random.Generator, shape, max_free_fraction=0.85) -> np.ndarray:
    """``build(rng, rows, cols)`` until its map has no :func:`layout_problems` (few re-draws)."""
    rows, cols = _check_shape(shape)
    for _ in range(_MAX_DRAWS):
        grid = build(rng, rows, cols)
        if not layout_problems(grid, max_free_fraction):
            return validate_ground_truth(grid)
    raise MapError(f"no valid layout of shape {shape!r} in {_MAX_DRAWS} draws")


def _office_once(rng: np.random.Generator, rows: int, cols: int, style: OfficeStyle):
    if rng.random() < 0.5:  # main corridor along the columns: build transposed
        return _orient(rng, _office_bands(rng, cols, rows, style).T)
    return _orient(rng, _office_bands(rng, rows, cols, style))


def _office_bands(rng: np.random.Generator, rows: int, cols: int, style: OfficeStyle):
    """An office whose main corridor runs along the rows, with an optional vertical branch."""
    walls = (style.wall_cells[0], style.wall_cells[1] + 1)
    width = _corridor_width(rng)
    t_top, t_bot = (int(t) for t in rng.integers(*walls, size=2))
    lo, hi = 1 + _MIN_BAND_CELLS + t_top, rows - 1 - _MIN_BAND_CELLS - t_bot - width
    if hi >= lo:  # rooms on both sides, corridor in the middle half of the free range
        top = int(rng.integers(lo + (hi - lo) // 4, hi - (hi - lo) // 4 + 1))
        bands = [(1, top - t_top), (top + width + t_bot, rows - 1)]
    else:  # small map: corridor along the outer wall, rooms on one side
        top = 1
        bands = [(top + width + t_bot, rows - 1)]
    corridors, rooms, crossed = [_Rect(top, top + width, 1, cols - 1)], [], []
    b_width = _corridor_width(rng)
    if cols - 2 >= 2 * _MIN_ROOM_CELLS + b_width + 4 and rng.random() < 0.5:
        t_l, t_r = (int(t) for t in rng.integers(*walls, size=2))
        lo, hi = 1 + _MIN_ROOM_CELLS + t_l, cols - 1 - _MIN_ROOM_CELLS - t_r - b_width
        left = int(rng.integers(lo + (hi - lo) // 4, hi - (hi - lo) // 4 + 1))
        crossed = [band for band in bands if rng.random() < 0.6] or bands[:1]
    for r0, r1 in bands:
        segments = [(1, cols - 1)]
        if (r0, r1) in crossed:  # the branch splits this band; its wall row to the main opens
            segments = [(1, left - t_l), (left + b_width + t_r, cols - 1)]
            corridors.append(_Rect(r0, r1, left, left + b_width))
            corridors.append(_Rect(min(r1, top + width), max(r0, top), left, left + b_width))
        for c0, c1 in segments:
            most = max(1, (c1 - c0 + 2) // (_MIN_ROOM_CELLS + 2))
            count = int(rng.integers(min(math.ceil((c1 - c0) / 30), most), most + 1))
            part = [_Rect(r0, r1, a, b) for a, b in _cuts(rng, c0, c1, count, walls)]
            if len(part) >= 2 and rng.random() < style.solid_p:  # solid block at the outer wall
                part.pop(-1 if c1 == cols - 1 else 0)
            rooms += part
    grid = _carve(rows, cols, corridors + rooms)
    _connect(grid, rng, corridors, rooms, extra_p=0.3)
    for room in rooms if style.furnished else ():
        _furnish(grid, rng, room, ((4, 8), (6, 12)), along_p=1.0, skip_p=0.1, jitter=True)
    return grid


def _classroom_once(rng: np.random.Generator, rows: int, cols: int) -> np.ndarray:
    kind = ("strips", "grid", "corridor")[int(rng.integers(3))]
    transpose = rng.random() < 0.5
    if transpose:
        rows, cols = cols, rows
    corridors = []
    if kind == "strips":
        count = int(rng.integers(2, 4)) if cols >= 70 else 2
        rooms = [_Rect(1, rows - 1, a, b) for a, b in _cuts(rng, 1, cols - 1, count)]
    elif kind == "grid":
        rooms = [
            _Rect(r0, r1, c0, c1)
            for r0, r1 in _cuts(rng, 1, rows - 1, 2)
            for c0, c1 in _cuts(rng, 1, cols - 1, 2)
        ]
    else:
        width = _corridor_width(rng)
        t_top, t_bot = (int(t) for t in rng.integers(1, 3, size=2))
        top = (rows - width) // 2 + int(rng.integers(-(rows // 10), rows // 10 + 1))
        corridors, rooms = [_Rect(top, top + width, 1, cols - 1)], []
        for r0, r1 in ((1, top - t_top), (top + width + t_bot, rows - 1)):
            count = int(rng.integers(1, 3)) if cols >= 50 else 1
            rooms += [_Rect(r0, r1, a, b) for a, b in _cuts(rng, 1, cols - 1, count)]
    grid = _carve(rows, cols, corridors + rooms)
    _connect(grid, rng, corridors, rooms, extra_p=0.25)
    for room in rooms:
        _furnish(grid, rng, room, ((3, 5), (5, 10)), along_p=0.5, skip_p=0.1, jitter=False)
    return _orient(rng, grid.T if transpose else grid)


def _corridor_width(rng: np.random.Generator) -> int:
    return int(rng.integers(_CORRIDOR_CELLS[0], _CORRIDOR_CELLS[1] + 1))


def _orient(rng: np.random.Generator, grid: np.ndarray) -> np.ndarray:
    if rng.random() < 0.5:
        grid = grid[::-1]
    if rng.random() < 0.5:
        grid = grid[:, ::-1]
    return np.ascontiguousarray(grid)


def _cuts(rng: np.random.Generator, lo: int, hi: int, count: int, walls=(1, 3)):
    """Split ``[lo, hi)`` into ``count`` parts of random size (>= 16 where they fit) with
    walls between them, ``rng.integers(*walls)`` cells thick (1-2 by default)."""
    walls = [int(w) for w in rng.integers(*walls, size=count - 1)]
    spare = hi - lo - sum(walls)
    least = min(_MIN_ROOM_CELLS, spare // count)
    weights = rng.uniform(0.2, 1.0, size=count)
    sizes = least + np.floor((spare - count * least) * weights / weights.sum()).astype(int)
    sizes[-1] = spare - sizes[:-1].sum()
    parts, start = [], lo
    for size, wall in zip(sizes.tolist(), [*walls, 0], strict=True):
        parts.append((start, start + size))
        start += size + wall
    return parts


def _carve(rows: int, cols: int, rects: list[_Rect]) -> np.ndarray:
    grid = np.ones((rows, cols), dtype=bool)
    for r in rects:
        grid[r.r0 : r.r1, r.c0 : r.c1] = False
    return grid


def _shared_wall(a: _Rect, b: _Rect):
    """``(axis, wall_lo, wall_hi, span_lo, span_hi)`` of the 1-2 cell wall between a and b."""
    for p, q in ((a, b), (b, a)):
        span = max(p.c0, q.c0), min(p.c1, q.c1)
        if 1 <= q.r0 - p.r1 <= 2 and span[1] > span[0]:
            return 0, p.r1, q.r0, *span
        span = max(p.r0, q.r0), min(p.r1, q.r1)
        if 1 <= q.c0 - p.c1 <= 2 and span[1] > span[0]:
            return 1, p.c1, q.c0, *span
    return None


def _door(grid: np.ndarray, rng: np.random.Generator, a: _Rect, b: _Rect) -> bool:
    """Carve a door 8-12 cells wide, with >= 1 cell of wall each side, between a and b."""
    wall = _shared_wall(a, b)
    if wall is None:
        return False
    axis, w0, w1, lo, hi = wall
    width = min(int(rng.integers(_DOOR_CELLS[0], _DOOR_CELLS[1] + 1)), hi - lo - 2)
    if width < _DOOR_CELLS[0]:
        return False
    start = int(rng.integers(lo + 1, hi - width))
    if axis == 0:
        grid[w0:w1, start : start + width] = False
    else:
        grid[start : start + width, w0:w1] = False
    return True


def _connect(grid, rng, corridors: list[_Rect], rooms: list[_Rect], extra_p: float) -> None:
    """Doors: every room onto an adjacent corridor, then a random spanning tree, then extras
    between already-joined rooms with probability ``extra_p``."""
    rects = corridors + rooms
    parent = list(range(len(rects)))

    def find(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for i in range(1, len(corridors)):  # corridor pieces touch or overlap
        parent[find(i)] = find(0)
    for j in range(len(corridors), len(rects)):
        for i in rng.permutation(len(corridors)).tolist():
            if _door(grid, rng, rects[i], rects[j]):
                parent[find(j)] = find(i)
                break
    pairs = [
        (i, j) for j in range(len(rects)) for i in range(j) if _shared_wall(rects[i], rects[j])
    ]
    for k in rng.permutation(len(pairs)).tolist():
        i, j = pairs[k]
        if find(i) != find(j):
            if _door(grid, rng, rects[i], rects[j]):
                parent[find(i)] = find(j)
        elif i >= len(corridors) and rng.random() < extra_p:
            _door(grid, rng, rects[i], rects[j])


def _furnish(grid, rng, room: _Rect, sizes, along_p: float, skip_p: float, jitter: bool) -> None:
    """A grid of blocks in ``room`` with >= 6 free cells between blocks and to the walls.

    ``sizes`` = ((least, most), (least, most)): cells along a block's short and long side; the
    long side follows the room's long side with probability ``along_p``. Blocks grow within the
    range to fill the room; each is left out with ``skip_p``; with ``jitter`` each shrinks by up
    to 2 cells and moves inside its slot.
    """
    if (room.r1 - room.r0 > room.c1 - room.c0) == (rng.random() < along_p):
        sizes = sizes[::-1]
    axes = []
    for lo, hi, (least, most) in zip((room.r0, room.c0), (room.r1, room.c1), sizes, strict=True):
        gap, size = (
            int(rng.integers(_GAP_CELLS, _GAP_CELLS + 2)),
            int(rng.integers(least, most + 1)),
        )
        room_for = hi - lo - gap
        count = max(0, room_for // (size + gap)) or max(0, room_for // (least + gap))
        if count:  # grow the blocks into the spare room
            size = min(most, room_for // count - gap)
        first = lo + gap + (room_for - count * (size + gap)) // 2
        axes.append(([first + k * (size + gap) for k in range(count)], least, size))
    (rows, h_least, h), (cols, w_least, w) = axes
    for r in rows:
        for c in cols:
            if rng.random() < skip_p:
                continue
            bh, bw, dr, dc = h, w, 0, 0
            if jitter:
                bh = int(rng.integers(max(h_least, h - 2), h + 1))
                bw = int(rng.integers(max(w_least, w - 2), w + 1))
                dr, dc = int(rng.integers(h - bh + 1)), int(rng.integers(w - bw + 1))
            grid[r + dr : r + dr + bh, c + dc : c + dc + bw] = True
