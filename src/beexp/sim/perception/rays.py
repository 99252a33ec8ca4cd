"""LiDAR rays on a grid (thesis §3.2, §4.3.2): the Bresenham cells of every beam of a scan
merged into one tree (:func:`build_ray_trie`, a *ray trie*, nodes stored parents-first), and
the visible cells it gives from a cell (:func:`trace_visible`): one linear pass over the
nodes, about a third of the work of marching every beam separately. Traced on the ground
truth it is the scan (:mod:`beexp.sim.perception.sensing`); traced on the belief, the
occlusion-aware visible set of a frontier candidate (:mod:`beexp.sim.scoring.information`).

Arrays are indexed ``(row, col)``; flat indices are ``row * cols + col``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from beexp.errors import BeexpError


def bresenham(d_row: int, d_col: int) -> list[tuple[int, int]]:
    """Cells of the Bresenham line from ``(0, 0)`` to ``(d_row, d_col)``, both ends included."""
    cells = []
    r, c = 0, 0
    dr, dc = abs(d_row), abs(d_col)
    sr, sc = (1 if d_row >= 0 else -1), (1 if d_col >= 0 else -1)
    err = dc - dr
    while True:
        cells.append((r, c))
        if r == d_row and c == d_col:
            return cells
        e2 = 2 * err
        if e2 > -dr:
            err -= dr
            c += sc
        if e2 < dc:
            err += dc
            r += sr


def beam_endpoints(n_beams: int, range_cells: float) -> list[tuple[int, int]]:
    """Endpoint offsets ``(d_row, d_col)`` of ``n_beams`` beams spread uniformly over 360°."""
    angles = 2.0 * math.pi * np.arange(n_beams) / n_beams
    return [
        (int(round(-range_cells * math.sin(a))), int(round(range_cells * math.cos(a))))
        for a in angles
    ]


@dataclass(frozen=True)
class RayTrie:
    """All beams of a scan as one tree of cell offsets, parents stored before children.

    Attributes:
        d_row: (n,) int64, row offset of each node from the origin; node 0 is the origin.
        d_col: (n,) int64, column offset of each node.
        parent: (n,) int64, index of the parent node (``-1`` for the origin).
        n_beams: number of beams merged into the trie.
        range_cells: beam length in cells.
    """

    d_row: np.ndarray
    d_col: np.ndarray
    parent: np.ndarray
    n_beams: int
    range_cells: float

    @property
    def beams(self) -> list[list[tuple[int, int]]]:
        """The Bresenham cell sequence of every beam (the definition the trie merges)."""
        return [bresenham(r, c) for r, c in beam_endpoints(self.n_beams, self.range_cells)]


def build_ray_trie(n_beams: int, range_cells: float) -> RayTrie:
    """Merge the Bresenham rays of ``n_beams`` beams of length ``range_cells`` into a trie."""
    if n_beams < 1:
        raise BeexpError(f"n_beams={n_beams}: a scan needs at least 1 beam")
    if not range_cells > 0:
        raise BeexpError(f"sensor range {range_cells} cells: must be > 0")
    d_row, d_col, parent = [0], [0], [-1]
    children: dict[tuple[int, int, int], int] = {}
    for end_row, end_col in beam_endpoints(n_beams, range_cells):
        node = 0
        for cell in bresenham(end_row, end_col)[1:]:
            key = (node, cell[0], cell[1])
            child = children.get(key)
            if child is None:
                child = len(d_row)
                children[key] = child
                d_row.append(cell[0])
                d_col.append(cell[1])
                parent.append(node)
            node = child
    return RayTrie(
        np.array(d_row, np.int64),
        np.array(d_col, np.int64),
        np.array(parent, np.int64),
        n_beams,
        float(range_cells),
    )


@numba.njit(cache=True, nogil=True)
def trace_visible(blocked, row, col, d_row, d_col, parent, include_blocker, stamp, token, out):
    """Occlusion-aware visible set from ``(row, col)`` (Eq. 3.2 ray casting, §4.3.2 visibility).

    A beam passes a cell that is not ``blocked``; it stops at the first blocked cell, at the
    grid border, or at a diagonal step between two blocked cells touching at a corner. Each
    cell is reported once (``stamp`` marks reported cells with ``token``).

    Args:
        blocked: (rows, cols) bool, cells that stop a beam.
        row, col: origin cell.
        d_row, d_col, parent: the :class:`RayTrie` arrays.
        include_blocker: report the blocking cell itself (a LiDAR hit) or not (§4.3.2).
        stamp: (rows * cols,) int64 scratch, cells already reported carry ``token``.
        token: a value not yet present in ``stamp``.
        out: (>= n_nodes,) int64, receives flat indices of the visible cells.

    Returns:
        Number of visible cells written to ``out``.
    """
    rows, cols = blocked.shape
    n = d_row.shape[0]
    passes = np.empty(n, np.bool_)
    count = 0
    for i in range(n):
        p = parent[i]
        if p >= 0 and not passes[p]:
            passes[i] = False
            continue
        r = row + d_row[i]
        c = col + d_col[i]
        if r < 0 or r >= rows or c < 0 or c >= cols:
            passes[i] = False
            continue
        if p >= 0 and d_row[i] != d_row[p] and d_col[i] != d_col[p]:
            # A diagonal step between two blocked cells that touch at a corner is sealed.
            if blocked[row + d_row[p], c] and blocked[r, col + d_col[p]]:
                passes[i] = False
                continue
        is_blocked = blocked[r, c]
        passes[i] = not is_blocked
        if is_blocked and not include_blocker:
            continue
        flat = r * cols + c
        if stamp[flat] != token:
            stamp[flat] = token
            out[count] = flat
            count += 1
    return count


def trace_visible_plain(blocked, row, col, trie: RayTrie, include_blocker: bool) -> set[int]:
    """Plain per-beam twin of :func:`trace_visible`: march every beam cell by cell."""
    rows, cols = blocked.shape
    visible = set()
    for beam in trie.beams:
        previous = None
        for d_r, d_c in beam:
            r, c = row + d_r, col + d_c
            if not (0 <= r < rows and 0 <= c < cols):
                break
            if previous is not None and previous[0] != r and previous[1] != c:
                if blocked[previous[0], c] and blocked[r, previous[1]]:
                    break  # sealed diagonal corner
            previous = (r, c)
            if blocked[r, c]:
                if include_blocker:
                    visible.add(r * cols + c)
                break
            visible.add(r * cols + c)
    return visible


@dataclass(frozen=True)
class SubtreeTrie:
    """A :class:`RayTrie`'s nodes in depth-first preorder, so that every node's descendants
    follow it contiguously: ``end[i]`` is one past the last of node ``i``'s subtree. A pass
    over them can skip a whole subtree at once where a beam stops (:func:`visible_union`).

    Attributes:
        d_row, d_col, parent: as in :class:`RayTrie`, renumbered (node 0 is the origin).
        end: (n,) int64, one past the last descendant of each node.
    """

    d_row: np.ndarray
    d_col: np.ndarray
    parent: np.ndarray
    end: np.ndarray

    @classmethod
    def of(cls, trie: RayTrie) -> SubtreeTrie:
        order, end, parent = preordered(trie.parent)
        return cls(trie.d_row[order], trie.d_col[order], parent, end)

    def boxes(self) -> np.ndarray:
        """(n, 4) int64: the bounding box of each node's subtree, (least row offset, largest
        row offset, least column offset, largest column offset)."""
        every = np.ones(len(self.parent), np.bool_)
        return subtree_boxes(self.d_row, self.d_col, self.parent, every)

    @property
    def reach(self) -> int:
        """The largest row or column offset of a node."""
        return int(max(np.abs(self.d_row).max(), np.abs(self.d_col).max()))

    def flat_offsets(self, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(offset, side_a, side_b, diagonal) of :func:`visible_union` on a grid ``width``
        cells wide."""
        return step_offsets(self.d_row, self.d_col, self.parent, width)


def step_offsets(d_row, d_col, parent, width):
    """Each node's flat offset, its step's two side cells (the parent's row and the node's
    column, the node's row and the parent's column) and whether the step is diagonal."""
    above = np.maximum(parent, 0)
    p_row, p_col = d_row[above], d_col[above]
    diagonal = (parent >= 0) & (d_row != p_row) & (d_col != p_col)
    return d_row * width + d_col, p_row * width + d_col, d_row * width + p_col, diagonal


def preordered(parent: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(order, end, parent) of a parents-first tree renumbered in depth-first preorder
    (:func:`_preorder`): ``order[j]`` the old index of new node j, ``end[j]`` one past its
    subtree, ``parent`` the new parents (``-1`` for the root)."""
    order, end, new_index = _preorder(parent)
    above = parent[order]
    return order, end, np.where(above >= 0, new_index[np.maximum(above, 0)], -1).astype(np.int64)


@numba.njit(cache=True, nogil=True)
def _preorder(parent):
    """(order, end, new index) of a parents-first trie's depth-first preorder: ``order[j]``
    is the old index of new node j, ``end[j]`` one past its subtree, ``new_index[old]``."""
    n = parent.shape[0]
    counts = np.zeros(n + 1, np.int64)  # children per node, as offsets into ``children``
    for node in range(1, n):
        counts[parent[node] + 1] += 1
    for node in range(n):
        counts[node + 1] += counts[node]
    children = np.empty(max(n - 1, 1), np.int64)
    fill = counts[:n].copy()
    for node in range(1, n):  # in index order, so children keep the trie's order
        children[fill[parent[node]]] = node
        fill[parent[node]] += 1
    order, end, new_index = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
    stack, leaving = np.empty(2 * n, np.int64), np.empty(2 * n, np.bool_)
    stack[0], leaving[0] = 0, False
    top, placed = 1, 0
    while top > 0:  # iterative; a node's end is set on its way out
        top -= 1
        node = stack[top]
        if leaving[top]:
            end[new_index[node]] = placed
            continue
        new_index[node] = placed
        order[placed] = node
        placed += 1
        stack[top], leaving[top] = node, True
        top += 1
        for j in range(counts[node + 1] - 1, counts[node] - 1, -1):  # first child on top
            stack[top], leaving[top] = children[j], False
            top += 1
    return order, end, new_index


@numba.njit(cache=True, nogil=True)
def subtree_boxes(d_row, d_col, parent, counted):
    """(n, 4) int64: the bounding box of the ``counted`` nodes of each node's subtree (the node
    itself included) of a parents-first tree, as :meth:`SubtreeTrie.boxes`; ``(0, -1, 0, -1)``,
    an empty box, where the subtree has none."""
    n = parent.shape[0]
    box = np.zeros((n, 4), np.int64)
    box[:, 1] = box[:, 3] = -1
    some = counted.copy()
    for i in range(n):
        if counted[i]:
            box[i, 0] = box[i, 1] = d_row[i]
            box[i, 2] = box[i, 3] = d_col[i]
    for i in range(n - 1, 0, -1):  # children after parents: fold each into its parent
        if not some[i]:
            continue
        p = parent[i]
        if not some[p]:
            box[p] = box[i]
            some[p] = True
            continue
        box[p, 0] = min(box[p, 0], box[i, 0])
        box[p, 1] = max(box[p, 1], box[i, 1])
        box[p, 2] = min(box[p, 2], box[i, 2])
        box[p, 3] = max(box[p, 3], box[i, 3])
    return box


OUTSIDE = 2  # visible_union's padded grid: 0 free, 1 occupied, 2 beyond the map


def padded_grid(occupied: np.ndarray, margin: int) -> np.ndarray:
    """(rows + 2 margin, cols + 2 margin) uint8: ``occupied`` (0 free, 1 occupied) framed by
    ``margin`` cells of :data:`OUTSIDE`, so that no ray of that length leaves the array."""
    grid = np.full((occupied.shape[0] + 2 * margin, occupied.shape[1] + 2 * margin), OUTSIDE,
                   np.uint8)  # fmt: skip
    grid[margin : margin + occupied.shape[0], margin : margin + occupied.shape[1]] = occupied
    return grid


@numba.njit(cache=True, nogil=True, inline="always")
def box_count(table, row0, col0, box):
    """The cells a summed-area ``table`` counts in ``box`` (least row offset, largest, least
    column offset, largest: :meth:`SubtreeTrie.boxes`) placed at ``(row0, col0)``."""
    r0, r1 = row0 + box[0], row0 + box[1] + 1
    c0, c1 = col0 + box[2], col0 + box[3] + 1
    return table[r1, c1] - table[r0, c1] - table[r1, c0] + table[r0, c0]


@numba.njit(cache=True, nogil=True)
def visible_union(grid, width, origins, offset, side_a, side_b, diagonal, end, box, check,
                  unseen, seen):  # fmt: skip
    """Mark in ``seen`` the LiDAR-visible cells from every origin that can still matter.

    The visible set from each origin is :func:`trace_visible`'s (``include_blocker``), traced
    over a :class:`SubtreeTrie` on a :func:`padded_grid`: where a beam stops at a node, the
    node's subtree is skipped; the frame replaces the border test, a node is one flat offset.
    Only the *wanted* cells not yet seen matter (the free cells a ray can reach, in
    :mod:`beexp.sim.maps.observable`): at a node where ``check``, a subtree whose bounding
    box holds none of them is skipped too, since nothing in it can add one. ``unseen`` is a
    summed-area table of them; one built before some of them were seen counts too many and
    only skips less. So the wanted cells marked are exactly the union's wanted cells; other
    cells may be left unmarked.

    Args:
        grid: flat padded grid (:func:`padded_grid`, margin beyond the trie's reach).
        width: the padded grid's columns.
        origins: (m,) int64 flat indices of the robot cells in ``grid``.
        offset, side_a, side_b, diagonal: :meth:`SubtreeTrie.flat_offsets` of ``width``.
        end, box: :class:`SubtreeTrie` subtree ends and :meth:`SubtreeTrie.boxes`.
        check: (n,) bool, the nodes where a subtree's box is tested.
        unseen: (rows + 1, cols + 1) integer summed-area table of the padded grid's unseen
            wanted cells (``unseen[r, c]``: those above row r and left of column c).
        seen: (grid.size,) bool, set True at visible cells.
    """
    n = offset.shape[0]
    for k in range(origins.shape[0]):
        base = origins[k]
        row0 = base // width
        col0 = base - row0 * width
        i = 0
        while i < n:  # a node is visited only if its parent passes
            if check[i] and box_count(unseen, row0, col0, box[i]) == 0:
                i = end[i]
                continue
            cell = base + offset[i]
            value = grid[cell]
            if value == 2:  # OUTSIDE
                i = end[i]
                continue
            if diagonal[i] and grid[base + side_a[i]] == 1 and grid[base + side_b[i]] == 1:
                i = end[i]  # a diagonal step between two blocked cells touching at a corner
                continue
            seen[cell] = True
            i = end[i] if value == 1 else i + 1
