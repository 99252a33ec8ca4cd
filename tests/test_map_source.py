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
