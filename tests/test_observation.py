"""Observation designs (beexp.sim.observation), the map-scaled budget, the identity of added
settings, and a policy over three scorers."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.agents.checkpoint import check_compatible, load_checkpoint
from beexp.agents.policy import GreedyQPolicy
from beexp.errors import BeexpError
from beexp.sim.env import ExplorationEnv
from beexp.sim.identity import identity_settings
from beexp.sim.observation import BlockMean, WindowObservation, block_mean, draw_robot_mask
from beexp.sim.settings import NEUTRAL_SETTINGS, EnvConfig
from support.agents import window_checkpoint


def reference_block_mean(grid, rows, cols):
    """Plain loops over the definition of :func:`block_mean`."""
    h, w = grid.shape
    out = np.empty((rows, cols))
    for i in range(rows):
        r0, r1 = i * h // rows, (i + 1) * h // rows
        r1 = max(r1, r0 + 1)
        for j in range(cols):
            c0, c1 = j * w // cols, (j + 1) * w // cols
            c1 = max(c1, c0 + 1)
            out[i, j] = grid[r0:r1, c0:c1].mean()
    return out


@settings(deadline=None)  # the plain-loop reference is slow, not the kernel
@given(
    st.integers(1, 40),
    st.integers(1, 40),
    st.integers(1, 50),
    st.integers(1, 50),
    st.integers(0, 2**32 - 1),
)
def test_block_mean_matches_its_definition(h, w, rows, cols, seed):
    grid = np.random.default_rng(seed).random((h, w))
    np.testing.assert_allclose(block_mean(grid, rows, cols), reference_block_mean(grid, rows, cols))


@settings(max_examples=40, deadline=None, database=None)
@given(
    st.integers(1, 60),
    st.integers(1, 60),
    st.integers(1, 30),
    st.integers(1, 30),
    st.integers(0, 2**32 - 1),
)
def test_kept_block_means_equal_fresh_ones_bit_for_bit_call_after_call(h, w, rows, cols, seed):
    """A :class:`BlockMean` reuses its sums' buffers: each call gives exactly the block means
    of a fresh computation (``np.add.reduceat`` into new arrays, divided by the counts), for
    any earlier grids."""
    rng = np.random.default_rng(seed)
    kept = BlockMean((h, w), rows, cols)
    for _ in range(3):
        grid = rng.random((h, w))
        out = grid
        for axis, n in ((0, rows), (1, cols)):
            if n != out.shape[axis]:
                starts = (np.arange(n) * out.shape[axis]) // n
                counts = np.maximum(np.diff(starts, append=out.shape[axis]), 1)
                out = np.add.reduceat(out, starts, axis=axis)
                out = out / (counts[:, None] if axis == 0 else counts[None, :])
        np.testing.assert_array_equal(kept(grid), out)


def test_block_mean_closed_forms():
    grid = np.random.default_rng(0).random((12, 8))
    np.testing.assert_allclose(block_mean(grid, 4, 2), grid.reshape(4, 3, 2, 4).mean(axis=(1, 3)))
    assert block_mean(grid, 12, 8) is not None and np.array_equal(block_mean(grid, 12, 8), grid)
    np.testing.assert_allclose(block_mean(np.full((7, 9), 0.3), 5, 13), np.full((5, 13), 0.3))
    # Upsampling by an integer factor repeats each cell.
    np.testing.assert_array_equal(block_mean(grid, 24, 16), np.kron(grid, np.ones((2, 2))))


def frames_of(env: ExplorationEnv, obs: np.ndarray) -> np.ndarray:
    """The observation as (k, channels, rows, cols)."""
    k = env.config.frame_stack
    return obs.reshape(k, obs.shape[0] // k, *obs.shape[1:])


def test_full_observation_is_the_thesis_frame():
    env = ExplorationEnv(map_rows=40, map_cols=40)
    obs, info = env.reset(seed=3)
    assert obs.shape == env.observation_space.shape == (6, 40, 40)
    newest = frames_of(env, obs)[-1]
    np.testing.assert_array_equal(newest[0], env._belief.probability.astype(np.float32))
    mask = np.zeros((40, 40), np.float32)
    draw_robot_mask(mask, env.robot_footprint, info["robot"])
    np.testing.assert_array_equal(newest[1], mask)


@pytest.mark.parametrize("size", [40, 150])
def test_window_observation_shapes_and_contents(size):
    """Maps smaller (40², 4 m) and larger (150², 15 m) than the 10 m window."""
    env = ExplorationEnv(map_rows=size, map_cols=size, observation="window")
    assert env.observation_space.shape == (9, 100, 100)
    obs, info = env.reset(seed=5)
    assert obs.shape == (9, 100, 100) and obs.dtype == np.float32
    for _ in range(2):
        obs, *_, info = env.step(0)
    probability = env._belief.probability
    window, overview, robot = frames_of(env, obs)[-1]
    r, c = info["robot"]
    # The window at 0.1 m is the map's cells one to one, centred on the robot; 1 off the map.
    expected = np.ones((100, 100))
    for i in range(100):
        for j in range(100):
            rr, cc = r - 50 + i, c - 50 + j
            if 0 <= rr < size and 0 <= cc < size:
                expected[i, j] = probability[rr, cc]
    np.testing.assert_array_equal(window, expected.astype(np.float32))
    assert window[50, 50] == np.float32(probability[r, c])
    np.testing.assert_allclose(overview, reference_block_mean(probability, 100, 100), atol=1e-6)
    assert robot.sum() == 1 and robot[r * 100 // size, c * 100 // size] == 1


def test_window_observation_passes_the_env_checker():
    check_env(
        ExplorationEnv(map_rows=60, map_cols=60, observation="window"), skip_render_check=True
    )


def test_window_frame_does_not_depend_on_the_resolution():
    """The same metric belief at 0.1 m and at 0.05 m (each cell split in 2 × 2) gives the same
    frame: both grids are block means over the same metric squares (for the overview, when
    the map's sides are multiples of the grid's; otherwise block edges round differently)."""
    rng = np.random.default_rng(2)
    coarse = rng.random((100, 200))
    fine = np.kron(coarse, np.ones((2, 2)))
    at_01 = WindowObservation(coarse.shape, 0.1, 10.0, 100)
    at_005 = WindowObservation(fine.shape, 0.05, 10.0, 100)
    for robot in [(0, 0), (60, 45), (99, 3), (30, 180)]:
        np.testing.assert_allclose(
            at_005.frame(fine, (2 * robot[0], 2 * robot[1])),
            at_01.frame(coarse, robot),
            atol=1e-6,
        )


def test_observation_settings_are_validated():
    for bad, match in (
        ({"observation": "egocentric"}, "observation 'egocentric': allowed full, window"),
        ({"observation_cells": 20}, "observation_cells=20"),
        ({"window_m": 0.0}, "window_m=0.0"),
        ({"max_steps_per_m2": -1.0}, "max_steps_per_m2=-1.0"),
    ):
        with pytest.raises(BeexpError, match=match):
            EnvConfig(**bad)


# ------------------------------------------------------------------------- budgets
def test_budget_rule():
    assert EnvConfig(max_steps=500).budget(10_000) == 500  # 0 steps per m²: max_steps
    c = EnvConfig(max_steps=500, max_steps_per_m2=2.0, resolution_m=0.1)
    assert c.budget(10_000) == 500  # 100 m² · 2 = 200 < 500
    assert c.budget(90_000) == 1800  # 900 m² · 2
    assert EnvConfig(max_steps=1, max_steps_per_m2=2.0, resolution_m=0.05).budget(1001) == 6


def test_env_truncates_at_the_map_scaled_budget():
    env = ExplorationEnv(map_rows=60, map_cols=60, max_steps=2, max_steps_per_m2=0.25)
    obs, info = env.reset(seed=1)
    budget = env.config.budget(len(env._world.observable))
    assert info["budget"] == budget and budget > 2
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(0)
        done = terminated or truncated
    assert truncated and info["steps"] == budget


# ------------------------------------------------------------------- maps of several sizes
def test_maps_of_several_sizes_one_drawn_per_episode_seed():
    """map_sides_m: each episode's square map has a side drawn from the list (both occur),
    the window frame keeps one shape on all of them, the same seed gives the same map, and an
    episode runs to its end on each size."""
    env = ExplorationEnv(
        layout="random", map_sides_m=[4.5, 7.0], observation="window", max_steps_per_m2=5.4
    )
    shapes = {}
    for seed in range(8):
        obs, info = env.reset(seed=seed)
        assert obs.shape == env.observation_space.shape == (9, 100, 100)
        assert env._log_odds.shape == env.shape and env._world.occupied.shape == env.shape
        shapes[seed] = (env.shape, info["map_digest"])
        assert info["map"].endswith(f":{env.shape[0]}x{env.shape[1]}")  # the size in its name
    assert {shape for shape, _ in shapes.values()} == {(45, 45), (70, 70)}
    obs, info = env.reset(seed=3)
    assert (env.shape, info["map_digest"]) == shapes[3]
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(0)
        assert obs.shape == (9, 100, 100)
        done = terminated or truncated
    assert info["outcome"] in ("success", "incomplete", "truncated")
    check_env(ExplorationEnv(layout="office", map_sides_m=[4.5, 6.0], observation="window"),
              skip_render_check=True)  # fmt: skip


def test_map_sizes_change_nothing_when_not_asked_for():
    # An empty list draws nothing: the episodes of the default configs are the same.
    plain, listed = ExplorationEnv(layout="office"), ExplorationEnv(layout="office", map_sides_m=[])
    for env in (plain, listed):
        env.reset(seed=5)
    np.testing.assert_array_equal(plain._world.occupied, listed._world.occupied)
    assert identity_settings({"map_rows": 100, "map_sides_m": []}) == {"map_rows": 100}


def test_map_sizes_are_validated():
    for bad, match in (
        ({"map_sides_m": [10.0], "observation": "window"}, "needs layout office, classroom"),
        ({"map_sides_m": [10.0], "layout": "office"}, "with observation=full"),
        ({"map_sides_m": [3.0], "layout": "office", "observation": "none"}, "3.0 m is 30 cells"),
    ):
        with pytest.raises(BeexpError, match=match):
            EnvConfig(**bad)


# ------------------------------------------------------------------------- identity
def test_identity_leaves_out_added_settings_at_their_neutral_value():
    before = {"map_rows": 100, "max_steps": 500}
    assert identity_settings({**before, **NEUTRAL_SETTINGS}) == before
    assert identity_settings({**before, **NEUTRAL_SETTINGS, "observation": "window"}) == {
        **before,
        "observation": "window",
    }
    # The neutral value is each default, but metric lengths and layout cells (neutral at the
    # map's resolution).
    for name, neutral in NEUTRAL_SETTINGS.items():
        if name not in ("cells_at_resolution_m", "layout_cell_m"):
            assert getattr(EnvConfig(), name) == neutral


# ------------------------------------------------------------- checkpoints and designs
def test_a_checkpoint_refuses_another_observation_design(tmp_path):
    arch = window_checkpoint(tmp_path / "w.pt")
    payload = load_checkpoint(tmp_path / "w.pt")
    with pytest.raises(BeexpError, match="observation='window'.*env.observation=window") as info:
        check_compatible(payload, {**arch, "observation": "full"}, payload["scorers"], "w.pt")
    assert "\n" not in str(info.value)
    # A checkpoint from before the designs (no "observation") is a whole-map one.
    old = {**payload, "architecture": {k: v for k, v in arch.items() if k != "observation"}}
    with pytest.raises(BeexpError, match="observation='full'"):
        check_compatible(old, arch, payload["scorers"], "old.pt")
    check_compatible(old, {**arch, "observation": "full"}, payload["scorers"], "old.pt")


def test_window_policy_runs_on_any_map_size(tmp_path):
    window_checkpoint(tmp_path / "w.pt")
    for size in (60, 200):
        env = ExplorationEnv(map_rows=size, map_cols=size, observation="window", max_steps=20)
        scorers = [str(s) for s in env.config.scorers]
        policy = GreedyQPolicy(tmp_path / "w.pt", env.observation_space.shape, scorers, "window")
        obs, info = env.reset(seed=0)
        assert policy(obs, info) in (0, 1)


def test_a_mixed_action_policy_chooses_among_three_scorers(tmp_path):
    """A learned policy over {BE 0.2, BE 5.0, nearest} goes through the same env loop: the
    action a network favours is the scorer the env applies, nearest included."""
    from beexp.experiment.methods import Method
    from beexp.experiment.rollout import make_env, run_episode

    scorers = ("behavioral:0.2", "behavioral:5.0", "nearest")
    method = Method("model_mixed", scorers, "model")
    seen = {}
    for favour in range(3):
        window_checkpoint(tmp_path / f"m{favour}.pt", scorers, favour)
        env = make_env(method, map_rows=60, map_cols=60, observation="window")
        result = run_episode(env, method, seed=4, checkpoint=tmp_path / f"m{favour}.pt")
        seen[favour] = {d.scorer for d in result.decisions}
        env.close()
    assert seen == {0: {"behavioral:0.2"}, 1: {"behavioral:5.0"}, 2: {"nearest"}}


def test_the_newest_training_run_is_chosen_among_those_of_the_actions_and_design(
    tmp_path, monkeypatch
):
    """Runs of other actions or another observation design can never serve a method: the
    newest of the right ones is taken, and a shipped model only of the right design."""
    import pandas as pd

    import beexp.experiment.model_source as source
    from beexp.agents.shipped import shipped_checkpoint

    base = ["behavioral:0.2", "behavioral:5.0"]
    runs = [  # newest first, as training_runs gives them
        ("train-a-0000000003", [*base, "nearest"], "env:\n  observation: full\n"),
        ("train-a-0000000002", base, "env:\n  observation: window\n"),
        ("train-a-0000000001", base, "env:\n  layout: fixed\n"),  # before the designs: full
    ]
    for run_id, _, _ in runs:
        best = source.best_checkpoint(tmp_path, run_id)
        best.parent.mkdir(parents=True)
        best.write_bytes(b"x")
    table = pd.DataFrame(runs, columns=["run_id", "scorers", "config"]).assign(ablation="a")
    monkeypatch.setattr(source, "training_runs", lambda root: table)
    newest = source.newest_best_checkpoint
    assert newest(tmp_path)[1] == "train-a-0000000003"
    assert newest(tmp_path, scorers=base)[1] == "train-a-0000000002"
    assert newest(tmp_path, scorers=base, observation="full")[1] == "train-a-0000000001"
    with pytest.raises(BeexpError, match="for actions .* on observation=window"):
        newest(tmp_path, scorers=[*base, "nearest"], observation="window")
    # A shipped model serves only its own design: `model` the whole map, `model_window` the
    # window (although method=model prefers the one named `model`).
    assert shipped_checkpoint(base, prefer="model")[1] == "model"
    assert shipped_checkpoint(base, prefer="model", observation="window")[1] == "model_window"
    assert shipped_checkpoint([*base, "nearest"], observation="window") is None


def test_no_observation_changes_no_episode_and_passes_the_env_checker():
    """observation=none (what beexp eval runs fixed and random scorers with) gives empty
    observations and the same episodes."""

    def run(**kwargs):
        env = ExplorationEnv(map_rows=60, map_cols=60, **kwargs)
        obs, _ = env.reset(seed=2)
        done, trace = False, []
        while not done:
            obs, reward, terminated, truncated, info = env.step(1)
            done = terminated or truncated
            trace.append((info["robot"], info["steps"], reward, info["coverage"]))
        return obs, trace

    empty, trace = run(observation="none")
    assert empty.shape == (0, 60, 60) and trace == run()[1]
    check_env(ExplorationEnv(map_rows=60, map_cols=60, observation="none"), skip_render_check=True)


def test_heuristic_evals_run_without_observation_and_models_with():
    from support.jobs import compose_job

    heuristic = compose_job("eval", "method=alpha_0.2", "episodes=1")
    assert heuristic.episode_env_kwargs["observation"] == "none"
    assert heuristic.env_kwargs["observation"] == "full"  # the identity keeps the neutral value
    model = compose_job("eval", "method=model", "episodes=1")
    assert model.episode_env_kwargs == model.env_kwargs


def test_training_refuses_no_observation():
    from support.jobs import compose_job

    with pytest.raises(BeexpError, match="env.observation=none: a learned policy needs"):
        compose_job("train", "method=model", "env.observation=none")
