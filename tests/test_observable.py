"""The observable cells and their cache (beexp.sim.maps.observable): the kept answer is the
computed one, in the process and on disk, and a bad or foreign file is never trusted."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.sim.maps import observable
from beexp.sim.perception.rays import build_ray_trie, trace_visible_plain


def office(rows: int, cols: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A walled grid with random clutter; every free cell counts as reachable."""
    rng = np.random.default_rng(seed)
    occupied = rng.random((rows, cols)) < 0.08
    occupied[0, :] = occupied[-1, :] = occupied[:, 0] = occupied[:, -1] = True
    return occupied, ~occupied


@pytest.fixture(autouse=True)
def empty_memory():
    observable._kept.clear()
    yield
    observable._kept.clear()


@settings(max_examples=40, deadline=None, database=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.35), st.integers(16, 90), st.floats(2.0, 9.0),
       st.sampled_from([(), (1,), (3,), (4, 2), (64, 32, 16, 8)]))  # fmt: skip
def test_the_observable_cells_are_the_free_cells_some_reachable_cell_sees(
    seed, density, n_beams, range_cells, lattices
):
    """Against the per-beam twin from every reachable cell, whatever the forward passes leave
    to the backward search: none (every origin traced), some, or every cell (no pass)."""
    rng = np.random.default_rng(seed)
    occupied = rng.random((26, 33)) < density
    reachable = ~occupied & (rng.random(occupied.shape) < 0.3)  # scattered, as a pocket is
    trie = build_ray_trie(n_beams, range_cells)
    expected = set()
    for r, c in np.argwhere(reachable):
        expected |= trace_visible_plain(occupied, int(r), int(c), trie, True)
    expected = sorted(j for j in expected if not occupied.reshape(-1)[j])
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(observable, "LATTICES", lattices)
        assert observable.compute_observable(occupied, reachable, trie).tolist() == expected


def test_a_large_map_is_kept_on_disk_and_read_back_by_a_fresh_process(tmp_path, monkeypatch):
    occupied, reachable = office(200, 210)
    trie = build_ray_trie(40, 5.0)
    first = observable.observable_cells(occupied, reachable, trie, tmp_path)
    files = list(tmp_path.iterdir())
    assert len(files) == 1 and files[0].suffix == ".npy"
    assert not first.flags.writeable
    observable._kept.clear()  # as in a new process

    def not_again(*args):
        raise AssertionError("recomputed although the disk holds the answer")

    monkeypatch.setattr(observable, "compute_observable", not_again)
    again = observable.observable_cells(occupied, reachable, trie, tmp_path)
    np.testing.assert_array_equal(again, first)
    assert again.dtype == np.int64
    assert observable.observable_cells(occupied, reachable, trie, tmp_path) is again  # memory


def test_a_bad_file_is_recomputed_and_a_small_map_stays_off_disk(tmp_path):
    occupied, reachable = office(200, 210, seed=1)
    trie = build_ray_trie(40, 5.0)
    key = observable.map_key(occupied, reachable, trie)
    (tmp_path / f"{key}.npy").write_bytes(b"not a numpy file")
    cells = observable.observable_cells(occupied, reachable, trie, tmp_path)
    np.testing.assert_array_equal(cells, observable.compute_observable(occupied, reachable, trie))
    assert np.load(tmp_path / f"{key}.npy").shape == ((200 * 210 + 7) // 8,)  # rewritten
    small = tmp_path / "small"
    observable.observable_cells(*office(20, 20), trie, small)
    assert not small.exists()


def test_the_key_is_every_input_and_the_folder_follows_the_environment():
    occupied, reachable = office(30, 30)
    trie = build_ray_trie(40, 5.0)
    key = observable.map_key(occupied, reachable, trie)
    moved = occupied.copy()
    moved[5, 5] = not moved[5, 5]
    fewer = reachable.copy()
    fewer[5, 6] = False
    assert len({key, observable.map_key(moved, reachable, trie),
                observable.map_key(occupied, fewer, trie),
                observable.map_key(occupied, reachable, build_ray_trie(41, 5.0))}) == 4  # fmt: skip
    assert observable.cache_folder({"BEEXP_CACHE_DIR": "off"}) is None
    assert observable.cache_folder({"BEEXP_CACHE_DIR": "/x"}) == Path("/x/observable")
    assert observable.cache_folder({"XDG_CACHE_HOME": "/c"}) == Path("/c/beexp/observable")
