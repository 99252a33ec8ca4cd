"""Where the episodes' maps come from: a fixed map built once, a generated one per seed."""

import numpy as np
import pytest
from PIL import Image

from beexp.errors import BeexpError
from beexp.sim.env import ExplorationEnv
from beexp.sim.maps.source import MapSource
from beexp.sim.settings import EnvConfig


def test_a_fixed_map_is_built_once_and_shared_by_clones():
    env = ExplorationEnv(scorers=["nearest"])
    env.reset(seed=0)
    world = env._world
    env.reset(seed=1)
    assert env._world is world and env.map_source == "fixed:open"
    twin = env.clone()
    twin.reset(seed=2)
    assert twin._world is world


def test_a_generated_map_is_drawn_from_the_episode_seed():
    env = ExplorationEnv(scorers=["nearest"], layout="random", map_rows=40, map_cols=40)
    names = {}
    for seed in range(6):
        env.reset(seed=seed)
        names[seed] = (env._world.name, env._world.digest)
    env.reset(seed=3)
    assert (env._world.name, env._world.digest) == names[3]
    assert len({d for _, d in names.values()}) == 6
    assert all(name.startswith("generated:") for name, _ in names.values())


def test_the_source_names():
    assert MapSource(EnvConfig()).name == "fixed:open"
    assert MapSource(EnvConfig(layout="office")).name == "generated:office"
    assert not MapSource(EnvConfig(layout="office")).fixed


def test_a_map_without_an_eval_start_says_so(tmp_path):
    """A room that lies inside one even 2 m tile has training starts and no held-out ones."""
    grid = np.zeros((40, 40), np.uint8)  # occupied
    grid[5:16, 5:16] = 254  # free: 0.5-1.6 m, inside tile (0, 0)
    path = tmp_path / "room.png"
    Image.fromarray(grid).save(path)
    env = ExplorationEnv(scorers=["nearest"], map_path=str(path), starts="train")
    env.reset(seed=0)
    env = ExplorationEnv(scorers=["nearest"], map_path=str(path), starts="eval")
    with pytest.raises(BeexpError, match=r"starts='eval': no start cell of map file:room.png"):
        env.reset(seed=0)
    assert (
        MapSource(EnvConfig(map_path=str(path))).first_shape()
        == env.shape
        == env._world.occupied.shape
    )


@pytest.mark.parametrize("layout", ["office", "classroom", "fixed"])
def test_a_synthetic_layout_at_a_finer_resolution_is_the_same_layout_in_its_cells(layout):
    """Drawn in 0.1 m cells (``layout_cell_m``, the default) and scaled: the 0.1 m map of the
    same seed, each cell a 4 × 4 block at 0.025 m; ``layout_cell_m=None`` draws in the map's
    own cells, another layout."""
    coarse = ExplorationEnv(scorers=["nearest"], layout=layout, map_rows=60, map_cols=80,
                            observation="none")  # fmt: skip
    fine = ExplorationEnv(scorers=["nearest"], layout=layout, map_rows=240, map_cols=320,
                          resolution_m=0.025, observation="none")  # fmt: skip
    own = ExplorationEnv(scorers=["nearest"], layout=layout, map_rows=240, map_cols=320,
                         resolution_m=0.025, observation="none", layout_cell_m=None)  # fmt: skip
    for seed in (0, 3):
        coarse.reset(seed=seed)
        fine.reset(seed=seed)
        own.reset(seed=seed)
        blocks = np.kron(coarse._world.occupied, np.ones((4, 4), bool)).astype(bool)
        assert np.array_equal(fine._world.occupied, blocks)
        assert own._world.occupied.shape == (240, 320)
        assert not np.array_equal(own._world.occupied, blocks)


def test_a_layout_too_small_in_its_own_cells_is_refused_in_one_line():
    with pytest.raises(BeexpError, match=r"layout_cell_m=0.1: a 60 x 80 map at 0.025 m is "
                       r"15 x 20 layout cells, and a layout needs >= 40 a side"):  # fmt: skip
        EnvConfig(layout="office", map_rows=60, map_cols=80, resolution_m=0.025)
    EnvConfig(layout="office", map_rows=60, map_cols=80, resolution_m=0.025, layout_cell_m=None)
    EnvConfig(layout="file", map_path="x.png", map_rows=60, map_cols=80, resolution_m=0.025)
