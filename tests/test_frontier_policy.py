"""The frontier-choosing policy: the candidate table, the env's ``candidates`` design, the
permutation-equivariant Q-network, its masked Double-DQN target, its replay, and a tiny
train-and-eval through the CLI (docs/frontier-policy.md)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.agents.dqn import double_dqn_target
from beexp.agents.network import INVALID_Q, CandidateQNetwork
from beexp.agents.policy import architecture, build_network, greedy_action
from beexp.agents.replay import ReplayBuffer
from beexp.errors import BeexpError
from beexp.experiment.methods import Method, load_method
from beexp.experiment.rollout import make_env, run_episode
from beexp.sim.candidates.features import (
    CONTEXT_FEATURES,
    candidate_feature_names,
    candidate_table,
    candidate_table_columns,
)
from beexp.sim.env import ExplorationEnv
from support.agents import TINY_ENV, TINY_TRAIN
from support.jobs import compose_job

SMALL = {"map_rows": 60, "map_cols": 60}


class NaNFreeInfo(gym.Wrapper):
    """The env with its NaN info values (``alpha`` and ``utility`` of a candidate decision)
    as None: gymnasium's determinism check compares floats with ``==``, and NaN never equals
    itself. Everything else is the env's."""

    @staticmethod
    def _clean(info):
        return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in info.items()}

    def reset(self, *, seed=None, options=None):
        observation, info = self.env.reset(seed=seed, options=options)
        return observation, self._clean(info)

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        return observation, reward, terminated, truncated, self._clean(info)


# ------------------------------------------------------------------- the candidate table
@settings(max_examples=40, deadline=None)
@given(n=st.integers(0, 12), rows=st.integers(1, 8), seed=st.integers(0, 2**16))
def test_table_keeps_the_nearest_rows_in_path_order_and_marks_them_valid(n, rows, seed):
    rng = np.random.default_rng(seed)
    features = rng.random((n, 5)).astype(np.float32)
    path_m = rng.integers(0, 4, n).astype(np.float64)  # ties: kept in candidate order
    context = np.arange(len(CONTEXT_FEATURES), dtype=np.float32) + 1
    table, order = candidate_table(features, context, path_m, rows)
    kept = min(n, rows)
    assert table.shape == (rows, 5 + len(CONTEXT_FEATURES) + 1)
    assert len(order) == kept
    expected = sorted(range(n), key=lambda i: (path_m[i], i))[:kept]
    assert order.tolist() == expected
    np.testing.assert_array_equal(table[:kept, :5], features[order])
    np.testing.assert_array_equal(table[:kept, 5:-1], np.tile(context, (kept, 1)))
    np.testing.assert_array_equal(table[:, -1], [1.0] * kept + [0.0] * (rows - kept))
    assert not table[kept:].any()


def test_candidates_design_spaces_and_check_env():
    env = ExplorationEnv(observation="candidates", candidate_rows=24, **SMALL)
    width = len(candidate_table_columns(env.config.analysis_alphas))
    assert width == len(candidate_feature_names(env.config.analysis_alphas)) + 5
    assert env.action_space == gym.spaces.Discrete(24)
    assert env.observation_space.shape == (24, width)
    check_env(NaNFreeInfo(env), skip_render_check=True)


def test_a_row_drives_to_its_candidate_and_a_row_without_one_to_the_nearest():
    env = ExplorationEnv(observation="candidates", **SMALL)
    table, info = env.reset(seed=4)
    n = len(env.candidates)
    assert n > 2
    assert info["action_mask"].tolist() == [1] * n + [0] * (env.config.candidate_rows - n)
    order = np.argsort(env.unwrapped._decision.path_m, kind="stable")
    for row in (0, n - 1, n, env.config.candidate_rows - 1):
        chosen, reference = env.clone(), env.clone()
        _, reward, *_, info = chosen.step(row)
        target = order[row] if row < n else order[0]
        _, expected_reward, *_, expected = reference.step_to_candidate(int(target))
        assert info["decision"].chosen == expected["decision"].chosen
        assert reward == expected_reward and info["steps"] == expected["steps"]
        assert info["decision"].action_valid == (row < n) and info["decision"].action == row
        assert info["decision"].scorer == "candidate"


def test_always_row_zero_is_the_nearest_frontier_episode():
    for seed in (0, 5):
        rows = make_env(load_method("model_frontier"), **SMALL)
        nearest = make_env(load_method("nearest_frontier"), **SMALL)
        rows.reset(seed=seed)
        nearest.reset(seed=seed)
        done = False
        while not done:
            _, r1, t1, u1, a = rows.step(0)
            _, r2, t2, u2, b = nearest.step(0)
            assert a["decision"].chosen == b["decision"].chosen and r1 == r2
            done = t1 or u1
            assert (t1, u1) == (t2, u2)
        assert a["steps"] == b["steps"]
        assert not a["action_mask"].any()  # the episode's end: no candidate left


@pytest.mark.parametrize("rows", [0, -3, 10_001, 10**9])
def test_a_table_of_no_rows_or_of_too_many_is_refused_in_one_line(rows):
    with pytest.raises(BeexpError, match=rf"candidate_rows={rows}: must lie in \[1, 10000\]"):
        ExplorationEnv(observation="candidates", candidate_rows=rows)


def test_a_map_larger_than_the_table_keeps_the_nearest_candidates():
    env = ExplorationEnv(observation="candidates", candidate_rows=3, **SMALL)
    table, info = env.reset(seed=2)
    assert len(env.candidates) > 3
    assert table[:, -1].tolist() == [1, 1, 1]
    nearest = np.sort(env.unwrapped._decision.path_m)[:3]
    np.testing.assert_allclose(table[:, 0], nearest, rtol=1e-6)


# ------------------------------------------------------------------------ the network
def _tables(batch, rows, width, valid_counts, seed=0):
    rng = np.random.default_rng(seed)
    table = rng.random((batch, rows, width)).astype(np.float32) * 5
    table[..., -1] = 0
    for b, n in enumerate(valid_counts):
        table[b, :n, -1] = 1
        table[b, n:, :-1] = 0
    return torch.as_tensor(table)


@pytest.mark.parametrize("dueling", [True, False])
def test_q_is_permutation_equivariant_and_ignores_padding(dueling):
    torch.manual_seed(0)
    net = CandidateQNetwork(9, hidden=16, dueling=dueling)
    table = _tables(3, 6, 9, [6, 4, 1])
    q = net(table)
    perm = torch.randperm(6)
    np.testing.assert_allclose(net(table[:, perm]).detach(), q[:, perm].detach(), atol=1e-5)
    padded = torch.cat([table, torch.zeros(3, 5, 9)], dim=1)  # more empty rows
    np.testing.assert_allclose(net(padded)[:, :6].detach(), q.detach(), atol=1e-5)
    assert (q[1, 4:] == INVALID_Q).all() and (q[2, 1:] == INVALID_Q).all()
    assert bool(torch.isfinite(q).all())


def test_dueling_advantages_average_to_the_value_over_the_candidates_only():
    torch.manual_seed(1)
    net = CandidateQNetwork(9, hidden=16, dueling=True)
    table = _tables(2, 7, 9, [7, 3], seed=2)
    q = net(table).detach()
    from beexp.agents.network import masked_mean

    with torch.no_grad():
        x = table[..., :-1]
        h = net.embed(torch.sign(x) * torch.log1p(x.abs()))
        valid = table[..., -1] > 0.5
        for own, pooled in zip(net.own, net.pooled, strict=True):
            h = torch.relu(own(h) + pooled(masked_mean(h, valid))[:, None, :])
        value = net.value(masked_mean(h, valid)).squeeze(1)
    for b, n in enumerate([7, 3]):
        assert float(q[b, :n].mean()) == pytest.approx(float(value[b]), abs=1e-5)


def test_an_empty_table_gives_finite_q_and_a_terminal_target_of_the_reward():
    torch.manual_seed(0)
    net = CandidateQNetwork(9, hidden=8)
    empty = torch.zeros(2, 5, 9)
    q = net(empty)
    assert bool(torch.isfinite(q).all())
    y = double_dqn_target(q, q, torch.tensor([1.5, -2.0]), torch.ones(2), 0.99)
    np.testing.assert_allclose(y.detach(), [1.5, -2.0])


@settings(max_examples=30, deadline=None)
@given(counts=st.lists(st.integers(1, 6), min_size=1, max_size=4), seed=st.integers(0, 999))
def test_the_double_dqn_target_bootstraps_from_a_candidate_row(counts, seed):
    torch.manual_seed(seed)
    online, target = CandidateQNetwork(9, hidden=8), CandidateQNetwork(9, hidden=8)
    table = _tables(len(counts), 6, 9, counts, seed)
    with torch.no_grad():
        q_online, q_target = online(table), target(table)
        zeros = torch.zeros(len(counts))
        y = double_dqn_target(q_online, q_target, zeros, zeros, 1.0)
    for b, n in enumerate(counts):
        best = int(q_online[b, :n].argmax())
        assert float(y[b]) == pytest.approx(float(q_target[b, best]), abs=1e-6)


def test_greedy_action_picks_a_candidate_row():
    env = ExplorationEnv(observation="candidates")
    table, info = env.reset(seed=0)
    arch = architecture(env.observation_space.shape, 0, 128, True, "candidates")
    assert arch["shape"] == [table.shape[1]] and arch["n_actions"] == 0
    net = build_network(arch)
    assert isinstance(net, CandidateQNetwork)
    action = greedy_action(net, table, torch.device("cpu"))
    assert info["action_mask"][action] == 1


# ------------------------------------------------------------------------ the replay
def test_replay_keeps_candidate_tables_exactly():
    buffer = ReplayBuffer(20, (4, 3), 1, prioritized=False, quantized=False)
    first = np.full((4, 3), 12.345, np.float32)
    second = np.arange(12, dtype=np.float32).reshape(4, 3) / 7
    buffer.start_episode(first)
    buffer.add(2, 1.0, False, second)
    buffer.add(0, 0.5, True, first)
    buffer.end_episode()
    np.testing.assert_array_equal(buffer.stack(0), first)
    np.testing.assert_array_equal(buffer.stack(1), second)
    batch = buffer.sample(4, 1.0, np.random.default_rng(0))
    assert batch["obs"].shape == (4, 4, 3) and batch["obs"].dtype == np.float32


# ------------------------------------------------------------------------ the method
def test_the_method_brings_its_observation_design_and_refuses_another():
    method = load_method("model_frontier")
    assert method.observation == "candidates" and method.policy == "model"
    assert method.env_kwargs({})["observation"] == "candidates"
    assert method.env_kwargs({"observation": "none"})["observation"] == "candidates"
    with pytest.raises(BeexpError, match="env.observation=window: method 'model_frontier'"):
        method.env_kwargs({"observation": "window"})
    with pytest.raises(BeexpError, match="observation 'grid', allowed"):
        Method("x", ("nearest",), "model", "grid")
    assert load_method("nearest_frontier").observation is None


def test_generated_maps_of_several_sizes_take_the_candidate_design():
    env = make_env(load_method("model_frontier"), layout="random", map_sides_m=[4.5, 6.0])
    shapes = set()
    for seed in range(4):
        table, _ = env.reset(seed=seed)
        shapes.add(env.unwrapped.shape)
        assert table.shape == env.observation_space.shape
    assert len(shapes) == 2


FRONTIER_TRAIN = ("method=model_frontier", "ablation=dueling_coverage", *TINY_TRAIN)


def test_train_then_eval_the_frontier_policy(tmp_path):
    from beexp.experiment.runner import run_eval
    from beexp.experiment.train import run_train

    root = tmp_path / "runs"
    job = compose_job("train", *FRONTIER_TRAIN, f"store.root={root}")
    assert job.env_kwargs["observation"] == "candidates"
    table = run_train(job)
    assert len(table) == 4 and table["updates"].iloc[-1] > 0
    ev = compose_job(
        "eval",
        "method=model_frontier",
        *TINY_ENV,
        "episodes=3",
        "workers=1",
        "progress=false",
        f"store.root={root}",
    )
    assert ev.model.train_run == job.run_id  # found by its observation design
    episodes = run_eval(ev)
    assert len(episodes) == 3 and (episodes["method"] == ev.label).all()
    env = make_env(ev.method, **ev.env_kwargs)
    result = run_episode(env, ev.method, 123, ev.checkpoint)
    assert {d.scorer for d in result.decisions} == {"candidate"}
    from beexp.analysis.snapshot import replay_episode
    from beexp.experiment.store import Store

    run = Store(root).load("runs").set_index("run_id").loc[ev.run_id]
    first = episodes.sort_values("episode").iloc[0]
    snap = replay_episode(run, first)  # the figures' replay, with the method's design
    assert snap.steps == snap.stored_steps == first["steps"]


# ------------------------------------------------------------- the rollout algorithm
def test_candidate_returns_are_each_rows_episode_finished_by_the_nearest():
    from beexp.experiment.train import candidate_returns

    env = ExplorationEnv(observation="candidates", **SMALL)
    env.reset(seed=3)
    env.step(0)
    returns = candidate_returns(env)
    n = int(env.action_mask().sum())
    assert np.isfinite(returns[:n]).all() and np.isnan(returns[n:]).all()
    for row in (0, n - 1):
        trial = env.clone()  # observing: the table is built at every step
        _, total, terminated, truncated, info = trial.step(row)
        while not (terminated or truncated):
            _, reward, terminated, truncated, info = trial.step(0)
            total += reward
        assert returns[row] == pytest.approx(total, rel=1e-6)


def test_a_clone_that_does_not_observe_steps_the_same():
    env = ExplorationEnv(observation="candidates", **SMALL)
    env.reset(seed=6)
    seeing, blind = env.clone(), env.clone(observe=False)
    done = False
    while not done:
        a = seeing.step(0)
        b = blind.step(0)
        assert a[4]["decision"].chosen == b[4]["decision"].chosen and a[1] == b[1]
        assert b[0].size == 0 and "action_mask" not in b[4]
        done = a[2] or a[3]
    assert b[2] == a[2] and b[4]["steps"] == a[4]["steps"]


def test_labelled_tables_ring_and_persistence():
    from beexp.agents.replay import LabelledTables

    store = LabelledTables(3, (2, 4))
    for k in range(5):
        store.add(np.full((2, 4), k, np.float32), np.array([k, np.nan], np.float32))
    assert len(store) == 3 and store.position == 2
    assert sorted(store.tables[:, 0, 0].tolist()) == [2.0, 3.0, 4.0]
    batch = store.sample(8, np.random.default_rng(0))
    assert batch["obs"].shape == (8, 2, 4) and np.isnan(batch["returns"][:, 1]).all()
    twin = LabelledTables(3, (2, 4))
    twin.load_state_arrays(store.state_arrays())
    np.testing.assert_array_equal(twin.tables, store.tables)
    assert (twin.position, twin.size) == (store.position, store.size)
    with pytest.raises(BeexpError, match="do not fit"):
        LabelledTables(3, (5, 4)).load_state_arrays(store.state_arrays())


def test_rollout_update_fits_the_returns_of_the_candidate_rows_only():
    from beexp.agents.config import DQNConfig
    from beexp.agents.dqn import make_optimizer, rollout_update

    torch.manual_seed(0)
    net = CandidateQNetwork(9, hidden=16)
    config = DQNConfig(lr=3e-3, bf16=False, fused_adam=False)
    optimizer = make_optimizer(net, config, torch.device("cpu"))
    tables = _tables(4, 5, 9, [5, 3, 2, 1]).numpy()
    returns = np.where(tables[..., -1] > 0, tables[..., 0] - tables[..., 1], np.nan)
    batch = {"obs": tables, "returns": returns.astype(np.float32)}
    first = rollout_update(net, optimizer, batch, config, torch.device("cpu"))["loss"]
    for _ in range(300):
        last = rollout_update(net, optimizer, batch, config, torch.device("cpu"))["loss"]
    assert np.isfinite(first) and last < first / 20
    with torch.no_grad():
        q = net(torch.as_tensor(tables)).numpy()
    valid = np.isfinite(returns)
    np.testing.assert_allclose(q[valid], returns[valid], atol=0.15)


def test_the_rollout_algorithm_trains_only_a_candidate_policy_and_keeps_old_run_ids(tmp_path):
    with pytest.raises(BeexpError, match="train.algorithm=rollout .* not 'model'"):
        compose_job("train", "method=model", "train.algorithm=rollout")
    with pytest.raises(BeexpError, match="ablation=dueling_per_coverage has prioritized replay"):
        compose_job("train", "method=model_frontier", "train.algorithm=rollout")
    default = compose_job("train", "method=model")
    explicit = compose_job("train", "method=model", "train.algorithm=dqn", "train.label_share=0.25")
    assert default.run_id == explicit.run_id
    rollout = compose_job("train", *FRONTIER_TRAIN, "train.algorithm=rollout")
    assert rollout.run_id != compose_job("train", *FRONTIER_TRAIN).run_id


ROLLOUT_TRAIN = (*FRONTIER_TRAIN, "train.algorithm=rollout", "train.label_share=0.5",
                 "train.learning_starts=2", "train.batch_size=4")  # fmt: skip


def test_rollout_training_resumes_to_the_same_network(tmp_path):
    from beexp.experiment.train import run_train

    whole = compose_job("train", *ROLLOUT_TRAIN, f"store.root={tmp_path / 'a'}")
    reference = run_train(whole)
    assert reference["updates"].iloc[-1] > 0 and reference["loss"].notna().any()
    half = compose_job("train", *ROLLOUT_TRAIN, "train.episodes=2", f"store.root={tmp_path / 'b'}")
    run_train(half)
    resumed = compose_job("train", *ROLLOUT_TRAIN, f"store.root={tmp_path / 'b'}")
    table = run_train(resumed)
    assert resumed.run_id == whole.run_id
    import pandas as pd

    pd.testing.assert_frame_equal(
        table.drop(columns="wall_s").reset_index(drop=True),
        reference.drop(columns="wall_s").reset_index(drop=True),
    )
    from beexp.agents.checkpoint import load_checkpoint

    mine = load_checkpoint(resumed.checkpoint_dir() / "latest.pt")["network"]
    theirs = load_checkpoint(whole.checkpoint_dir() / "latest.pt")["network"]
    for name, tensor in theirs.items():
        assert torch.equal(mine[name], tensor), name


# -------------------------------------------------------------------- the shipped network
def test_the_shipped_network_plays_maps_of_any_size_and_resolution(tmp_path):
    from beexp.experiment.model_source import locate_checkpoint

    method = load_method("model_frontier")
    source = locate_checkpoint(tmp_path / "runs", method.name, method.scorers,
                               observation="candidates")  # fmt: skip
    assert source.tag == "shipped" and source.path.endswith("model_frontier.pt")
    for sizes in ({"resolution_m": 0.05, "map_sides_m": [6.0]}, {"map_sides_m": [14.0]}):
        env = make_env(method, layout="office", **sizes)
        result = run_episode(env, method, 7, source.path)
        assert env.unwrapped.shape in ((120, 120), (140, 140))
        assert result.outcome == "success"
        assert {d.scorer for d in result.decisions} == {"candidate"}


def test_a_replay_above_the_memory_limit_is_refused_before_training():
    with pytest.raises(BeexpError, match=r"train.buffer_capacity=10000000 of 8.96 kB slots needs"):
        compose_job("train", *FRONTIER_TRAIN, "train.buffer_capacity=10000000")
    with pytest.raises(BeexpError, match=r"train.buffer_capacity=9000000 of 20 kB slots needs"):
        compose_job("train", "method=model", "train.buffer_capacity=9000000")
    compose_job("train", "method=model")  # the thesis' 100 000 slots: 2 GB, within the limit
