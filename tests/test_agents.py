"""The DQN of thesis §4.4: sum tree, compact replay, Double DQN / dueling, TD update,
checkpoints, the training loop (tables, files, crash-resume), a learning test and CLI errors.

Everything runs on the CPU with tiny maps (40 × 40, 56 × 56 for the learning test), tiny
networks and seeded generators. Training jobs are composed exactly as ``beexp.cli._validate``
composes them; the crash-resume test runs the real command line in subprocesses.
"""

from __future__ import annotations

import copy
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from beexp.agents.checkpoint import FORMAT, check_compatible, load_checkpoint, save_checkpoint
from beexp.agents.config import DQNConfig
from beexp.agents.dqn import double_dqn_target, linear_schedule, make_optimizer, td_update
from beexp.agents.network import QNetwork, dueling_aggregate
from beexp.agents.policy import GreedyQPolicy, architecture, build_network
from beexp.agents.replay import ReplayBuffer, SumTree, quantize, quantized_observation
from beexp.errors import BeexpError
from beexp.experiment.schema import columns
from beexp.experiment.seeds import episode_seed
from beexp.experiment.store import Store
from beexp.experiment.train import Trainer, TrainJob, run_train
from beexp.sim.env import ExplorationEnv
from conftest import compose_job

REPO = Path(__file__).resolve().parents[1]
SCORERS = ["behavioral:0.2", "behavioral:5.0"]
TINY_ENV = ("env.map_rows=40", "env.map_cols=40")
# A tiny training run: 4 episodes of ~14 decisions, updates from the 10th decision on.
TINY_TRAIN = (
    *TINY_ENV,
    "train.episodes=4",
    "train.checkpoint_every=2",
    "train.hidden=16",
    "train.buffer_capacity=300",
    "train.learning_starts=10",
    "train.batch_size=8",
    "train.target_update=10",
    "train.eval_every=2",
    "train.eval_episodes=2",
    "train.train_frequency=1",
    "train.bf16=false",
    "train.threads=1",
    "train.device=cpu",
    "seed=3",
    "progress=false",
)


# ----------------------------------------------------------------------------- helpers
def compose_train(*overrides: str) -> TrainJob:
    """The validated TrainJob of ``beexp train <overrides>`` (as the CLI builds it)."""
    return compose_job("train", *overrides)


def subprocess_env() -> dict:
    env = dict(os.environ)
    env.pop("HYDRA_FULL_ERROR", None)  # would turn one-line errors into tracebacks
    env["OMP_NUM_THREADS"] = "1"
    return env


def train_cmd(root: Path, *overrides: str) -> list[str]:
    return [sys.executable, "-m", "beexp.cli", "train", *overrides, f"store.root={root}"]


def record_episodes(n: int, frame_stack: int = 3, seed: int = 11) -> tuple[ExplorationEnv, list]:
    """``n`` real 40 × 40 episodes with random actions: per episode a list of per-frame dicts
    (observation, robot cell, and the action/reward/termination that followed the frame)."""
    env = ExplorationEnv(map_rows=40, map_cols=40, frame_stack=frame_stack)
    rng = np.random.default_rng(seed)
    episodes = []
    for e in range(n):
        obs, info = env.reset(seed=episode_seed(seed, e))
        frames = [{"obs": obs, "robot": info["robot"]}]
        done = False
        while not done:
            action = int(rng.integers(2))
            obs, reward, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            frames[-1].update(action=action, reward=reward, terminal=terminated)
            frames.append({"obs": obs, "robot": info["robot"]})
        episodes.append(frames)
    return env, episodes


def new_buffer(env: ExplorationEnv, capacity: int, prioritized: bool, **kw) -> ReplayBuffer:
    c = env.config
    return ReplayBuffer(capacity, env.shape, c.frame_stack, env.robot_footprint, prioritized, **kw)


class Feeder:
    """Feeds recorded episodes into a buffer and remembers what every global write g holds.

    ``history[g]`` is the frame written by the g-th write (slot g % capacity) with its episode,
    its offset in the episode and whether a successor frame of the same episode exists.
    """

    def __init__(self, buffer: ReplayBuffer):
        self.buffer = buffer
        self.history: list[dict] = []

    def feed(self, episode: list[dict], after_write=None) -> None:
        b = self.buffer
        for t, frame in enumerate(episode):
            if t == 0:
                b.start_episode(frame["obs"][-2], frame["robot"])
            else:
                prev = episode[t - 1]
                b.add(
                    prev["action"], prev["reward"], prev["terminal"], frame["obs"][-2],
                    frame["robot"],
                )  # fmt: skip
                self.history[-1]["has_next"] = True
            self.history.append({**frame, "offset": t, "has_next": False})
            if after_write is not None:
                after_write(self)
        b.end_episode()

    @property
    def written(self) -> int:
        return len(self.history)

    def live(self) -> range:
        """Global indices of the frames still in the ring."""
        return range(max(0, self.written - self.buffer.capacity), self.written)

    def reconstructible(self, g: int) -> bool:
        """All frames the stack of write g needs are still in the ring."""
        k = self.buffer.frame_stack
        return g - min(self.history[g]["offset"], k - 1) >= self.written - self.buffer.capacity


def check_sampleable_slots(feeder: Feeder) -> None:
    """Every slot with positive priority is a real transition whose stacks are intact, and
    (frame_stack = 3) every transition whose frames g-2 .. g+1 are all live is sampleable."""
    b, cap = feeder.buffer, feeder.buffer.capacity
    live = {g % cap: g for g in feeder.live()}
    priority = b.tree.get(np.arange(cap))
    for slot in np.flatnonzero(priority > 0):
        g = live[int(slot)]
        h = feeder.history[g]
        assert h["has_next"], f"slot {slot} (write {g}) has no successor but is sampleable"
        assert feeder.reconstructible(g) and feeder.reconstructible(g + 1)
        np.testing.assert_array_equal(b.stack(slot), quantized_observation(h["obs"]))
        np.testing.assert_array_equal(
            b.stack((slot + 1) % cap), quantized_observation(feeder.history[g + 1]["obs"])
        )
        assert (b.action[slot], b.terminal[slot]) == (h["action"], h["terminal"])
        assert b.reward[slot] == np.float32(h["reward"])
    if b.frame_stack == 3:
        for g in feeder.live():
            h = feeder.history[g]
            if h["has_next"] and g - 2 >= feeder.written - cap:
                assert priority[g % cap] > 0, f"valid transition of write {g} is not sampleable"


# ---------------------------------------------------------------------------- sum tree
def internal_sums_ok(tree: SumTree) -> None:
    t, leaves = tree.tree, tree.leaves
    for i in range(1, leaves):
        assert math.isclose(t[i], t[2 * i] + t[2 * i + 1], rel_tol=1e-9, abs_tol=1e-9), i
    assert np.all(t[leaves + tree.capacity :] == 0)


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(
    capacity=st.integers(1, 40),
    sets=st.lists(
        st.tuples(
            st.integers(0, 39),
            st.one_of(st.just(0.0), st.floats(1e-3, 1e3, allow_nan=False, allow_infinity=False)),
        ),
        max_size=120,
    ),
)
def test_sum_tree_sums_after_random_sets(capacity, sets):
    tree, reference = SumTree(capacity), np.zeros(capacity)
    for index, value in sets:
        index %= capacity
        tree.set(index, value)
        reference[index] = value
    # leaves are updated by deltas too (old + (new - old)): equal up to rounding
    np.testing.assert_allclose(tree.get(np.arange(capacity)), reference, rtol=1e-9, atol=1e-9)
    assert math.isclose(tree.total, reference.sum(), rel_tol=1e-9, abs_tol=1e-9)
    internal_sums_ok(tree)


def test_sum_tree_find_is_the_prefix_search():
    rng = np.random.default_rng(0)
    for capacity in (1, 2, 3, 5, 8, 13, 64, 100):
        for _ in range(5):
            # Integer priorities: sums are exact, so masses on the boundaries are exact too.
            p = rng.integers(0, 6, capacity).astype(float)
            p[rng.random(capacity) < 0.3] = 0.0
            if p.sum() == 0:
                p[rng.integers(capacity)] = 2.0
            tree = SumTree(capacity)
            for i in rng.permutation(capacity):
                tree.set(i, 7.0)  # overwritten below: the tree must follow changes
            for i, v in enumerate(p):
                tree.set(i, v)
            cum = np.cumsum(p)
            boundaries = cum[cum < cum[-1]]
            masses = np.concatenate([[0.0], rng.random(200) * cum[-1], boundaries])
            masses = np.concatenate([masses, [np.nextafter(cum[-1], 0)]])
            for m in masses:
                found = tree.find(m)
                assert found == np.searchsorted(cum, m, side="right"), (p, m)
                assert p[found] > 0, "a zero-priority leaf was returned"


def test_sum_tree_find_with_float_priorities_away_from_boundaries():
    rng = np.random.default_rng(1)
    capacity = 37
    p = rng.random(capacity) ** 2
    p[rng.random(capacity) < 0.25] = 0.0
    tree = SumTree(capacity)
    for _ in range(3):  # several rounds of updates in random order
        for i in rng.permutation(capacity):
            tree.set(i, rng.random())
    for i, v in enumerate(p):
        tree.set(i, v)
    cum = np.cumsum(p)
    masses = rng.random(2000) * cum[-1]
    near = np.min(np.abs(masses[:, None] - cum[None, :]), axis=1) < 1e-9
    for m in masses[~near]:
        assert tree.find(m) == np.searchsorted(cum, m, side="right")


def test_sum_tree_never_returns_zero_leaf_after_cancellation():
    tree = SumTree(4)
    for index, value in [(0, 0.1), (1, 0.2), (2, 1.0), (0, 0.0), (1, 0.0)]:
        tree.set(index, value)
    # leaves (0, 0, 1, 0): every mass in [0, total) belongs to leaf 2
    assert tree.find(0.0) == 2


def test_sum_tree_sampling_frequencies_chi_square():
    rng = np.random.default_rng(2)
    capacity = 12
    p = np.array([5.0, 0.0, 1.0, 0.2, 3.0, 0.0, 0.7, 8.0, 0.05, 2.0, 0.0, 0.4])
    tree = SumTree(capacity)
    for i, v in enumerate(p):
        tree.set(i, v)
    n = 20_000
    drawn = np.array([tree.find(m) for m in rng.random(n) * tree.total])
    counts = np.bincount(drawn, minlength=capacity)
    assert counts[p == 0].sum() == 0
    positive = p > 0
    expected = n * p[positive] / p.sum()
    assert stats.chisquare(counts[positive], expected).pvalue > 1e-3
    # the test has power: a uniform expectation on these skewed priorities is rejected
    uniform = np.full(positive.sum(), n / positive.sum())
    assert stats.chisquare(counts[positive], uniform).pvalue < 1e-6


# ------------------------------------------------------------------------------- replay
@pytest.fixture(scope="module")
def recorded():
    return record_episodes(16)


def test_quantize_rounds_to_uint8_levels():
    p = np.array([0.0, 1.0, 0.5, 1 / 255, 0.499 / 255, 0.501 / 255])
    np.testing.assert_array_equal(quantize(p), [0, 255, 128, 1, 0, 1])
    obs = np.random.default_rng(0).random((6, 4, 4)).astype(np.float32)
    q = quantized_observation(obs)
    np.testing.assert_array_equal(q[1::2], obs[1::2])
    np.testing.assert_allclose(q[0::2], obs[0::2], atol=0.5 / 255 + 1e-7)
    np.testing.assert_array_equal(np.rint(q[0::2] * 255) / 255, q[0::2].astype(np.float64))


def test_replay_stacks_equal_env_observations(recorded):
    env, episodes = recorded
    feeder = Feeder(new_buffer(env, 1000, prioritized=False))
    for episode in episodes[:3]:
        feeder.feed(episode)
    b = feeder.buffer
    assert b.size == feeder.written == sum(len(e) for e in episodes[:3])
    for g, h in enumerate(feeder.history):
        np.testing.assert_array_equal(b.stack(g), quantized_observation(h["obs"]))
    # the first states repeat the first frame (the stack is clipped at the episode start)
    first = feeder.history[len(episodes[0])]  # first frame of the second episode
    assert first["offset"] == 0
    np.testing.assert_array_equal(first["obs"][0:2], first["obs"][4:6])
    # transitions: every frame but each episode's last
    assert len(b) == sum(len(e) - 1 for e in episodes[:3])
    check_sampleable_slots(feeder)


@pytest.mark.parametrize("capacity", [23, 31])
def test_replay_ring_wraps_without_stale_stacks(recorded, capacity):
    env, episodes = recorded
    feeder = Feeder(new_buffer(env, capacity, prioritized=False))
    for episode in episodes:
        feeder.feed(episode, after_write=check_sampleable_slots)
    assert feeder.written > 2 * capacity  # the ring wrapped at least twice
    b = feeder.buffer
    checked = 0
    for g in feeder.live():
        if feeder.reconstructible(g):
            np.testing.assert_array_equal(
                b.stack(g % capacity), quantized_observation(feeder.history[g]["obs"])
            )
            checked += 1
    assert checked >= capacity - 2


def test_replay_ring_wrap_with_frame_stack_4():
    env, episodes = record_episodes(4, frame_stack=4, seed=5)
    feeder = Feeder(new_buffer(env, 20, prioritized=False))
    for episode in episodes:
        feeder.feed(episode, after_write=check_sampleable_slots)


def test_replay_sample_returns_valid_transitions(recorded):
    env, episodes = recorded
    capacity = 29
    feeder = Feeder(new_buffer(env, capacity, prioritized=False))
    for episode in episodes:
        feeder.feed(episode)
    b = feeder.buffer
    live = {g % capacity: g for g in feeder.live()}
    rng = np.random.default_rng(4)
    seen = set()
    for _ in range(30):
        batch = b.sample(16, beta=0.4, rng=rng)
        np.testing.assert_array_equal(batch["weight"], np.ones(16, np.float32))
        assert batch["obs"].shape == (16, 6, 40, 40) == batch["next_obs"].shape
        for j, slot in enumerate(batch["index"]):
            g = live[int(slot)]
            h = feeder.history[g]
            assert h["has_next"], "an episode's final frame was sampled as a transition"
            assert g - 2 >= feeder.written - capacity, "a slot with overwritten history"
            np.testing.assert_array_equal(batch["obs"][j], quantized_observation(h["obs"]))
            nxt = quantized_observation(feeder.history[g + 1]["obs"])
            np.testing.assert_array_equal(batch["next_obs"][j], nxt)
            np.testing.assert_array_equal(batch["next_obs"][j], b.stack((slot + 1) % capacity))
            assert batch["action"][j] == h["action"]
            assert batch["reward"][j] == np.float32(h["reward"])
            assert batch["terminal"][j] == float(h["terminal"])
            seen.add(int(slot))
    assert len(seen) == len(b)  # uniform sampling reaches every valid transition


def test_replay_add_before_start_and_tiny_capacity_are_refused(recorded):
    env, _ = recorded
    with pytest.raises(BeexpError, match="capacity"):
        new_buffer(env, 4, prioritized=False)
    b = new_buffer(env, 10, prioritized=False)
    with pytest.raises(BeexpError, match="start_episode"):
        b.add(0, 0.0, False, np.zeros(env.shape), (1, 1))
    with pytest.raises(BeexpError, match="no complete transition"):
        b.sample(4, 0.4, np.random.default_rng(0))


def test_prioritized_new_transition_gets_max_priority(recorded):
    env, episodes = recorded
    b = new_buffer(env, 200, prioritized=True, alpha=0.6, eps=1e-3)
    feeder = Feeder(b)
    feeder.feed(episodes[0])
    valid = np.flatnonzero(b.tree.get(np.arange(200)) > 0)
    np.testing.assert_array_equal(b.tree.get(valid), 1.0)  # initial max priority
    td = np.linspace(0.0, 20.0, len(valid))
    b.update_priorities(valid, td)
    np.testing.assert_allclose(b.tree.get(valid), (np.abs(td) + 1e-3) ** 0.6, rtol=1e-12)
    assert b.max_priority == pytest.approx((20.0 + 1e-3) ** 0.6)
    before = feeder.written
    feeder.feed(episodes[1])
    new = np.arange(before, feeder.written - 1)  # the new episode's transitions
    np.testing.assert_allclose(b.tree.get(new), b.max_priority)
    # a slot that is not sampleable (an episode's final frame) is not revived by an update
    final = before - 1
    b.update_priorities(np.array([final]), np.array([5.0]))
    assert b.tree.get(final) == 0


def test_prioritized_importance_weights_by_hand(recorded):
    env, episodes = recorded
    capacity = 40
    b = new_buffer(env, capacity, prioritized=True, alpha=0.7, eps=1e-2)
    feeder = Feeder(b)
    for episode in episodes:
        feeder.feed(episode)
    rng = np.random.default_rng(5)
    valid = np.flatnonzero(b.tree.get(np.arange(capacity)) > 0)
    td = rng.exponential(2.0, len(valid))
    b.update_priorities(valid, td)
    leaves = b.tree.get(np.arange(capacity))
    n, total = np.count_nonzero(leaves), leaves.sum()
    for beta in (0.4, 1.0):
        batch = b.sample(24, beta=beta, rng=rng)
        prob = leaves[batch["index"]] / total
        w = (n * prob) ** (-beta)
        np.testing.assert_allclose(batch["weight"], w / w.max(), rtol=1e-5)
        assert batch["weight"].max() == pytest.approx(1.0)
    # a different β gives different weights (the check above can fail)
    assert not np.allclose((n * prob) ** -0.4 / ((n * prob) ** -0.4).max(), batch["weight"])


def test_prioritized_sampling_frequencies_chi_square(recorded):
    env, episodes = recorded
    capacity = 64
    b = new_buffer(env, capacity, prioritized=True, alpha=1.0, eps=0.0)
    feeder = Feeder(b)
    for episode in episodes[:2]:
        feeder.feed(episode)
    valid = np.flatnonzero(b.tree.get(np.arange(capacity)) > 0)
    td = np.geomspace(0.05, 5.0, len(valid))
    b.update_priorities(valid, td)
    rng = np.random.default_rng(6)
    counts = np.zeros(capacity)
    for _ in range(250):
        index = b.sample(64, beta=0.4, rng=rng)["index"]
        np.add.at(counts, index, 1)
    n = counts.sum()
    assert counts[np.setdiff1d(np.arange(capacity), valid)].sum() == 0
    expected = n * td / td.sum()
    assert stats.chisquare(counts[valid], expected).pvalue > 1e-3
    assert stats.chisquare(counts[valid], np.full(len(valid), n / len(valid))).pvalue < 1e-6


def test_uniform_buffer_ignores_priority_updates(recorded):
    env, episodes = recorded
    b = new_buffer(env, 100, prioritized=False)
    Feeder(b).feed(episodes[0])
    valid = np.flatnonzero(b.tree.get(np.arange(100)) > 0)
    b.update_priorities(valid, np.full(len(valid), 9.0))
    np.testing.assert_array_equal(b.tree.get(valid), 1.0)


def test_replay_state_arrays_round_trip(recorded):
    env, episodes = recorded
    b = new_buffer(env, 33, prioritized=True)
    for episode in episodes:
        Feeder(b).feed(episode)
    valid = np.flatnonzero(b.tree.get(np.arange(33)) > 0)
    b.update_priorities(valid, np.arange(len(valid), dtype=float))
    restored = new_buffer(env, 33, prioritized=True)
    restored.load_state_arrays(b.state_arrays())
    np.testing.assert_array_equal(restored.tree.get(np.arange(33)), b.tree.get(np.arange(33)))
    assert (restored.position, restored.size, restored.max_priority) == (
        b.position, b.size, b.max_priority,
    )  # fmt: skip
    one, two = (
        b.sample(8, 0.5, np.random.default_rng(7)),
        restored.sample(8, 0.5, np.random.default_rng(7)),
    )
    for key in one:
        np.testing.assert_array_equal(one[key], two[key])
    with pytest.raises(BeexpError, match="does not fit"):
        new_buffer(env, 20, prioritized=True).load_state_arrays(b.state_arrays())


# ---------------------------------------------------------------------- network and target
def test_double_dqn_target_by_hand():
    online = torch.tensor([[1.0, 3.0], [5.0, 2.0], [0.0, 0.5]])
    target = torch.tensor([[10.0, 20.0], [30.0, 40.0], [7.0, 8.0]])
    reward = torch.tensor([1.0, 2.0, 3.0])
    terminal = torch.tensor([0.0, 0.0, 1.0])
    y = double_dqn_target(online, target, reward, terminal, 0.9)
    # argmax from the online net (1, 0, 1), value from the target net (20, 30, 8), done masks
    torch.testing.assert_close(y, torch.tensor([1 + 0.9 * 20, 2 + 0.9 * 30, 3.0]))
    # not the vanilla DQN target max_a Q_target (which would give 2 + 0.9 * 40 in row 1)
    assert y[1] != 2 + 0.9 * 40


def test_dueling_aggregate_by_hand():
    value = torch.tensor([[1.0], [2.0]])
    advantage = torch.tensor([[1.0, 3.0], [0.0, -2.0]])
    torch.testing.assert_close(
        dueling_aggregate(value, advantage), torch.tensor([[0.0, 2.0], [3.0, 1.0]])
    )


def test_q_network_shapes_and_thesis_feature_size():
    torch.manual_seed(0)
    net = QNetwork(6, (100, 100), 2, hidden=32)
    assert net.features == 10_368  # 128 × 9 × 9 (thesis Eq. 4.11)
    assert QNetwork(6, (40, 40), 2, hidden=8).features == 128  # 40 → 9 → 3 → 1
    x = torch.rand(5, 6, 100, 100)
    q = net(x)
    assert q.shape == (5, 2)
    h = net.fc(net.encoder(x))
    v, a = net.value(h), net.advantage(h)
    torch.testing.assert_close(q, v + a - a.mean(dim=1, keepdim=True))
    torch.testing.assert_close(q.mean(dim=1, keepdim=True), v)  # mean_a Q(s, a) = V(s)


def test_q_network_plain_head():
    torch.manual_seed(0)
    net = QNetwork(6, (40, 40), 3, hidden=16, dueling=False)
    assert hasattr(net, "head") and not hasattr(net, "value") and not hasattr(net, "advantage")
    x = torch.rand(4, 6, 40, 40)
    q = net(x)
    assert q.shape == (4, 3)
    torch.testing.assert_close(q, net.head(net.fc(net.encoder(x))))


def test_linear_schedule():
    assert linear_schedule(1.0, 0.05, 0.5, 0.0) == 1.0
    assert linear_schedule(1.0, 0.05, 0.5, 0.25) == pytest.approx(0.525)
    assert linear_schedule(1.0, 0.05, 0.5, 0.5) == pytest.approx(0.05)
    assert linear_schedule(1.0, 0.05, 0.5, 0.9) == pytest.approx(0.05)


def test_dqn_config_validation():
    with pytest.raises(BeexpError, match="train.loss='foo'"):
        DQNConfig(loss="foo")
    with pytest.raises(BeexpError, match="gamma"):
        DQNConfig(gamma=1.0)
    with pytest.raises(BeexpError, match="eps_start"):
        DQNConfig(eps_start=0.1, eps_end=0.5)


# ---------------------------------------------------------------------------- TD update
def tiny_nets(seed=0, hidden=16):
    torch.manual_seed(seed)
    online = QNetwork(6, (40, 40), 2, hidden=hidden)
    target = copy.deepcopy(online)
    with torch.no_grad():
        for p in target.parameters():
            p.add_(0.05 * torch.randn_like(p))  # a target that differs from the online net
    return online, target


def tiny_batch(seed=0, n=8, reward_scale=1.0):
    rng = np.random.default_rng(seed)
    return {
        "obs": rng.random((n, 6, 40, 40), dtype=np.float32),
        "next_obs": rng.random((n, 6, 40, 40), dtype=np.float32),
        "action": rng.integers(0, 2, n),
        "reward": (reward_scale * rng.normal(size=n)).astype(np.float32),
        "terminal": (rng.random(n) < 0.3).astype(np.float32),
        "weight": rng.uniform(0.2, 1.0, n).astype(np.float32),
    }


@pytest.mark.parametrize("loss", ["huber", "mse"])
def test_td_update_loss_and_td_error_by_hand(loss):
    online, target = tiny_nets()
    batch = tiny_batch(reward_scale=3.0)
    config = DQNConfig(loss=loss, gamma=0.9, grad_clip=1.0, bf16=False)
    t = {k: torch.as_tensor(v) for k, v in batch.items()}
    with torch.no_grad():
        best = online(t["next_obs"]).argmax(dim=1)
        next_value = target(t["next_obs"]).gather(1, best[:, None]).squeeze(1)
        y = t["reward"] + 0.9 * (1 - t["terminal"]) * next_value
        q = online(t["obs"]).gather(1, t["action"][:, None]).squeeze(1)
    td = (y - q).numpy()
    if loss == "huber":
        per = np.where(np.abs(td) < 1, 0.5 * td**2, np.abs(td) - 0.5)
    else:
        per = td**2
    assert np.abs(td).max() > 1  # both branches of the Huber loss are exercised
    optimizer = make_optimizer(online, config, torch.device("cpu"))
    out = td_update(online, target, optimizer, batch, config, torch.device("cpu"))
    np.testing.assert_allclose(out["td_abs"], np.abs(td), rtol=1e-5, atol=1e-6)
    assert out["loss"] == pytest.approx(float(np.mean(batch["weight"] * per)), rel=1e-5)
    assert out["q_mean"] == pytest.approx(float(q.mean()), rel=1e-5, abs=1e-6)


def test_td_update_repeated_steps_reduce_the_loss():
    online, target = tiny_nets(1)
    batch = tiny_batch(1)
    config = DQNConfig(lr=1e-3, gamma=0.9, bf16=False)
    optimizer = make_optimizer(online, config, torch.device("cpu"))
    assert optimizer.param_groups[0]["lr"] == 1e-3
    losses = [
        td_update(online, target, optimizer, batch, config, torch.device("cpu"))["loss"]
        for _ in range(40)
    ]
    assert losses[-1] < 0.2 * losses[0], losses
    frozen = {k: v.clone() for k, v in target.state_dict().items()}
    td_update(online, target, optimizer, batch, config, torch.device("cpu"))
    for k, v in target.state_dict().items():  # the target network is never trained
        assert torch.equal(v, frozen[k])


def grads_after_one_step(online, target, batch, config):
    net = copy.deepcopy(online)
    optimizer = torch.optim.SGD(net.parameters(), lr=0.1)
    td_update(net, target, optimizer, batch, config, torch.device("cpu"))
    return [p.grad.clone() for p in net.parameters()], net


def test_zero_weight_removes_a_samples_gradient():
    online, target = tiny_nets(2)
    batch = tiny_batch(2, n=8)
    config = DQNConfig(grad_clip=1e9, gamma=0.9, bf16=False)  # no clipping: compare raw gradients
    j = 3
    zeroed = {k: v.copy() for k, v in batch.items()}
    zeroed["weight"][j] = 0.0
    changed = {k: v.copy() for k, v in zeroed.items()}
    changed["reward"][j] = 1e4  # whatever the zero-weighted sample says, it does not count
    changed["obs"][j] = 0.0
    removed = {k: np.delete(v, j, axis=0) for k, v in batch.items()}
    g_zero, net_zero = grads_after_one_step(online, target, zeroed, config)
    g_changed, net_changed = grads_after_one_step(online, target, changed, config)
    g_removed, _ = grads_after_one_step(online, target, removed, config)
    g_full, _ = grads_after_one_step(online, target, batch, config)
    for a, b, c in zip(g_zero, g_changed, g_removed, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-8)
        # the loss is a mean over the batch: B · grad(zeroed) = (B - 1) · grad(removed)
        torch.testing.assert_close(8 * a, 7 * c, rtol=1e-4, atol=1e-7)
    for a, b in zip(net_zero.parameters(), net_changed.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-8)
    # with its weight the sample does contribute
    assert any(not torch.allclose(8 * a, 7 * c) for a, c in zip(g_full, g_removed, strict=True))


def test_gradient_norm_is_clipped():
    online, target = tiny_nets(3)
    batch = tiny_batch(3)
    batch["reward"][:] = 1e6  # squared loss: the raw gradient grows with the TD error
    raw, _ = grads_after_one_step(
        online, target, batch, DQNConfig(loss="mse", grad_clip=1e12, bf16=False)
    )
    raw_norm = torch.linalg.vector_norm(torch.stack([torch.linalg.vector_norm(g) for g in raw]))
    assert raw_norm > 1e3  # clipping has something to do
    clipped, net = grads_after_one_step(
        online, target, batch, DQNConfig(loss="mse", grad_clip=1.0, bf16=False)
    )
    norm = torch.linalg.vector_norm(torch.stack([torch.linalg.vector_norm(g) for g in clipped]))
    assert norm <= 1.0 + 1e-4
    change = torch.linalg.vector_norm(
        torch.cat(
            [(a - b).ravel() for a, b in zip(net.parameters(), online.parameters(), strict=True)]
        )
    )
    assert change <= 0.1 * 1.0 + 1e-5  # SGD lr 0.1 times the clipped norm


# ------------------------------------------------------------------------------ checkpoints
class Payload:
    """Unpickling this runs ``open(marker, "w")``: a weights-only loader must refuse it."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def tiny_checkpoint(path, shape=(40, 40), hidden=16, dueling=True, scorers=SCORERS, seed=0):
    torch.manual_seed(seed)
    arch = architecture((6, *shape), len(scorers), hidden, dueling)
    net = build_network(arch)
    save_checkpoint(
        path, {"architecture": arch, "scorers": list(scorers), "network": net.state_dict()}
    )
    return net, arch


def test_checkpoint_round_trip(tmp_path):
    net, arch = tiny_checkpoint(tmp_path / "a" / "model.pt", seed=1)
    assert not any(p.name.startswith(".tmp") for p in (tmp_path / "a").iterdir())
    payload = load_checkpoint(tmp_path / "a" / "model.pt")
    assert payload["format"] == FORMAT and payload["architecture"] == arch
    x = torch.rand(3, 6, 40, 40, generator=torch.Generator().manual_seed(0))
    fresh = build_network(arch)
    assert not torch.allclose(fresh(x), net(x))  # a fresh network differs ...
    fresh.load_state_dict(payload["network"])
    torch.testing.assert_close(fresh(x), net(x), rtol=0, atol=0)  # ... until loaded
    policy = GreedyQPolicy(tmp_path / "a" / "model.pt", (6, 40, 40), SCORERS)
    with torch.no_grad():
        torch.testing.assert_close(policy.network(x), net(x), rtol=0, atol=0)
    obs = x[0].numpy()
    with torch.no_grad():
        expected = int(net(torch.as_tensor(quantized_observation(obs))[None]).argmax())
    assert policy(obs, {}) == expected


def one_line_error(path) -> str:
    with pytest.raises(BeexpError) as info:
        load_checkpoint(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    return message


def test_checkpoint_loader_refuses_pickled_objects(tmp_path):
    marker = tmp_path / "code-ran"
    path = tmp_path / "evil.pt"
    torch.save({"format": FORMAT, "x": Payload(marker)}, path)
    assert "cannot be read safely" in one_line_error(path)
    assert not marker.exists()
    torch.load(path, weights_only=False)  # control: a full unpickle does run the code
    assert marker.exists()


def test_checkpoint_loader_refuses_bad_files(tmp_path):
    good = tmp_path / "good.pt"
    tiny_checkpoint(good)
    data = good.read_bytes()
    (tmp_path / "truncated.pt").write_bytes(data[: len(data) // 2])
    assert "cannot be read safely" in one_line_error(tmp_path / "truncated.pt")
    rng = np.random.default_rng(0)
    (tmp_path / "random.pt").write_bytes(rng.integers(0, 256, 4096, dtype=np.uint8).tobytes())
    one_line_error(tmp_path / "random.pt")
    torch.save({"network": {"w": torch.zeros(2)}}, tmp_path / "foreign.pt")
    assert "not a beexp DQN checkpoint" in one_line_error(tmp_path / "foreign.pt")
    torch.save(torch.zeros(3), tmp_path / "tensor.pt")
    assert "not a beexp DQN checkpoint" in one_line_error(tmp_path / "tensor.pt")
    assert "does not exist" in one_line_error(tmp_path / "missing.pt")


@pytest.mark.parametrize(
    "change",
    [
        {"hidden": 32},
        {"dueling": False},
        {"shape": [40, 48]},
        {"n_actions": 3},
        {"in_channels": 8},
    ],
)
def test_check_compatible_refuses_other_architectures(tmp_path, change):
    _, arch = tiny_checkpoint(tmp_path / "m.pt")
    payload = load_checkpoint(tmp_path / "m.pt")
    check_compatible(payload, arch, SCORERS, "m.pt")  # the same architecture passes
    key = next(iter(change))
    with pytest.raises(BeexpError, match=f"another architecture: {key}=") as info:
        check_compatible(payload, {**arch, **change}, SCORERS, "m.pt")
    assert "\n" not in str(info.value)


def test_check_compatible_refuses_another_alpha_set(tmp_path):
    _, arch = tiny_checkpoint(tmp_path / "m.pt")
    payload = load_checkpoint(tmp_path / "m.pt")
    for scorers in (["behavioral:0.2", "behavioral:3.0"], SCORERS[::-1], SCORERS[:1]):
        with pytest.raises(BeexpError, match="trained for actions"):
            check_compatible(payload, arch, scorers, "m.pt")


def test_greedy_policy_refuses_another_observation_shape(tmp_path):
    tiny_checkpoint(tmp_path / "m.pt")
    with pytest.raises(BeexpError, match="another architecture: shape="):
        GreedyQPolicy(tmp_path / "m.pt", (6, 100, 100), SCORERS)
    with pytest.raises(BeexpError, match="trained for actions"):
        GreedyQPolicy(tmp_path / "m.pt", (6, 40, 40), ["behavioral:0.2", "behavioral:1.0"])


# -------------------------------------------------------------------------------- training
@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """The tiny training run, uninterrupted, in-process."""
    root = tmp_path_factory.mktemp("trained") / "runs"
    job = compose_train(*TINY_TRAIN, f"store.root={root}")
    table = run_train(job)
    return job, root, table


def test_training_writes_table_and_files(trained):
    job, root, table = trained
    c = job.dqn
    assert list(table["episode"]) == [0, 1, 2, 3]
    assert list(table.columns) == list(columns("training"))  # the schema, in its order
    assert (table["run_id"] == job.run_id).all() and (table["method"] == "model").all()
    assert (table["ablation"] == "dueling_per_coverage").all()
    expected_eps = [
        linear_schedule(c.eps_start, c.eps_end, c.eps_fraction, e / 4) for e in range(4)
    ]
    np.testing.assert_allclose(table["epsilon"], expected_eps)
    decisions = table["decision_steps"].cumsum().to_numpy()
    # one update per decision from the learning_starts-th decision on
    np.testing.assert_array_equal(
        table["updates"], np.maximum(0, decisions - c.learning_starts + 1)
    )
    # a greedy validation every 2 episodes
    assert table["eval_steps"].notna().tolist() == [False, True, False, True]
    assert table["eval_success"].dropna().between(0, 1).all()
    no_update = (table["updates"].diff().fillna(table["updates"]) == 0).to_numpy()
    assert table["loss"].isna().to_numpy().tolist() == no_update.tolist()
    assert (table["steps"] > 0).all() and table["final_coverage"].between(0, 1).all()
    assert (table["wall_s"] > 0).all()
    folder = job.checkpoint_dir()
    assert folder == root / "checkpoints" / job.run_id
    for name in ("latest.pt", "best.pt", "replay-e000004.npz"):
        assert (folder / name).is_file(), name
    assert [p.name for p in folder.glob("replay*")] == ["replay-e000004.npz"]  # old ones gone
    latest = load_checkpoint(folder / "latest.pt")
    assert latest["episode"] == 4 and latest["updates"] == table["updates"].iloc[-1]
    assert latest["decisions"] == table["decision_steps"].sum()
    assert latest["replay_file"] == "replay-e000004.npz"
    with np.load(folder / "replay-e000004.npz") as replay:
        assert replay["scalars"][1] == min(c.buffer_capacity, (table["decision_steps"] + 1).sum())
    runs = Store(root).load("runs", run_id=job.run_id)
    assert runs["status"].tolist() == ["complete"] and runs["kind"].tolist() == ["train"]
    parts = sorted(p.name for p in (root / "training").glob("*.parquet"))
    assert parts == [f"part-{job.run_id}-c00000.parquet", f"part-{job.run_id}-c00001.parquet"]


def test_training_best_checkpoint_is_usable_and_rerun_is_idempotent(trained):
    job, root, table = trained
    best = job.checkpoint_dir() / "best.pt"
    from beexp.experiment.policy_source import newest_best_checkpoint

    assert newest_best_checkpoint(root) == (best, job.run_id)
    assert newest_best_checkpoint(root, "dueling_per_coverage") == (best, job.run_id)
    with pytest.raises(BeexpError, match="no trained model of ablation 'per_coverage'"):
        newest_best_checkpoint(root, "per_coverage")
    policy = GreedyQPolicy(best, (6, 40, 40), SCORERS)
    assert policy(np.zeros((6, 40, 40), np.float32), {}) in (0, 1)
    again = run_train(job)  # complete: nothing is trained again, nothing is duplicated
    assert len(again) == 4
    pd.testing.assert_frame_equal(again.reset_index(drop=True), table.reset_index(drop=True))


def test_killed_training_resumes_to_the_same_result(trained, tmp_path):
    job, _, reference = trained
    root = tmp_path / "runs"
    cmd = train_cmd(root, *TINY_TRAIN)
    latest = root / "checkpoints" / job.run_id / "latest.pt"
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=subprocess_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)  # fmt: skip
    deadline = time.monotonic() + 120
    while not latest.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL, err.decode()
    assert load_checkpoint(latest)["episode"] == 2  # killed between two checkpoints
    done = subprocess.run(cmd, cwd=tmp_path, env=subprocess_env(), capture_output=True,
                          text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    table = Store(root).load("training", run_id=job.run_id).sort_values("episode")
    assert table["episode"].tolist() == [0, 1, 2, 3]
    pd.testing.assert_frame_equal(
        table.drop(columns="wall_s").reset_index(drop=True),
        reference.drop(columns="wall_s").reset_index(drop=True),
    )
    mine = load_checkpoint(latest)
    theirs = load_checkpoint(job.checkpoint_dir() / "latest.pt")
    for key in ("network", "target"):
        for name, tensor in theirs[key].items():
            assert torch.equal(mine[key][name], tensor), (key, name)
    x = torch.rand(4, 6, 40, 40, generator=torch.Generator().manual_seed(1))
    nets = []
    for payload in (mine, theirs):
        net = build_network(payload["architecture"])
        net.load_state_dict(payload["network"])
        nets.append(net)
    with torch.no_grad():
        torch.testing.assert_close(nets[0](x), nets[1](x), rtol=0, atol=0)


class Killed(Exception):
    """Stands for a kill at one point of checkpointing."""


def kill_at(monkeypatch, target: str, call: int):
    """Make the ``call``-th call of ``beexp.experiment.train.<target>`` raise :class:`Killed`
    (before it runs: the file it would write is never written)."""
    import beexp.experiment.train as trainer_module

    owners = {"savez": trainer_module.np, "unlink": Path, "write_table": trainer_module.Store}
    owner, name = owners.get(target, trainer_module), target
    original = getattr(owner, name)
    count = {"n": 0}

    def wrapper(*args, **kwargs):
        count["n"] += 1
        if count["n"] == call:
            raise Killed(f"{target} #{call}")
        return original(*args, **kwargs)

    monkeypatch.setattr(owner, name, wrapper)


@pytest.mark.parametrize(
    "target, call",
    [
        ("write_table", 3),  # (1: the runs row, 2: the first chunk) the second chunk's rows
        ("savez", 2),  # rows written, replay not
        ("save_checkpoint", 1),  # the validation's best.pt at episode 2 not written
        ("save_checkpoint", 2),  # rows and replay written, latest.pt of episode 2 not
        ("save_checkpoint", 3),  # episode 4: best.pt (if better) or latest.pt not written
        ("unlink", 1),  # latest.pt written, the old replay file not yet deleted
    ],
)
def test_a_kill_at_any_point_of_checkpointing_resumes_to_the_same_run(
    trained, tmp_path, monkeypatch, target, call
):
    job, _, reference = trained
    root = tmp_path / "runs"
    mine = compose_train(*TINY_TRAIN, f"store.root={root}")
    with monkeypatch.context() as patch:
        kill_at(patch, target, call)
        with pytest.raises(Killed):
            run_train(mine)
    table = run_train(mine)  # the same command again
    pd.testing.assert_frame_equal(
        table.drop(columns="wall_s").reset_index(drop=True),
        reference.drop(columns="wall_s").reset_index(drop=True),
    )
    for name in ("latest.pt", "best.pt"):
        a = load_checkpoint(mine.checkpoint_dir() / name)
        b = load_checkpoint(job.checkpoint_dir() / name)
        assert a["episode"] == b["episode"], name
        for key, tensor in b["network"].items():
            assert torch.equal(a["network"][key], tensor), (name, key)


def test_resume_refuses_a_replay_that_does_not_match_latest(trained, tmp_path):
    import shutil

    job, root, _ = trained
    copy_root = tmp_path / "runs"
    shutil.copytree(root, copy_root)
    mine = compose_train(*TINY_TRAIN, f"store.root={copy_root}", "train.episodes=6")
    folder = mine.checkpoint_dir()
    shutil.copytree(job.checkpoint_dir(), folder)
    replay = folder / "replay-e000004.npz"
    with np.load(replay) as arrays:
        data = dict(arrays)
    data["scalars"] = data["scalars"] + np.array([1, 0, 0, 0])
    np.savez(replay, **data)
    with pytest.raises(BeexpError, match="refusing to resume") as info:
        Trainer(mine).resume()
    assert "\n" not in str(info.value)
    replay.unlink()
    with pytest.raises(BeexpError, match="replay-e000004.npz, which is missing"):
        Trainer(mine).resume()


@pytest.mark.parametrize("frequency, gradient_steps", [(1, 1), (2, 1), (4, 1), (4, 3)])
def test_updates_follow_train_frequency_and_gradient_steps(tmp_path, frequency, gradient_steps):
    job = compose_train(
        *TINY_TRAIN,
        f"store.root={tmp_path / 'runs'}",
        "train.episodes=3",
        "train.eval_every=0",
        f"train.train_frequency={frequency}",
        f"train.gradient_steps={gradient_steps}",
    )
    table = run_train(job)
    starts = job.dqn.learning_starts
    for decisions, updates in zip(table["decision_steps"].cumsum(), table["updates"], strict=True):
        phases = sum(1 for d in range(starts, decisions + 1) if d % frequency == 0)
        assert updates == gradient_steps * phases


def test_validation_replays_the_same_episodes_none_of_them_trained_or_evaluated(tmp_path):
    from beexp.experiment.seeds import episode_seed as eval_seed
    from beexp.experiment.seeds import training_seed, validation_seed

    job = compose_train(*TINY_TRAIN, f"store.root={tmp_path / 'runs'}", "train.episodes=4")
    trainer = Trainer(job)
    seen = {"train": [], "validation": []}
    for env, key in ((trainer.env, "train"), (trainer.validation_env, "validation")):
        reset = env.reset

        def recording(*args, _reset=reset, _key=key, **kwargs):
            seen[_key].append(kwargs["seed"])
            return _reset(*args, **kwargs)

        env.reset = recording
    for _ in range(4):
        trainer.run_episode()
    validations = [seen["validation"][i : i + 2] for i in range(0, len(seen["validation"]), 2)]
    assert len(validations) == 2 and validations[0] == validations[1]  # the same every time
    assert seen["train"] == [training_seed(3, e) for e in range(4)]
    assert validations[0] == [validation_seed(3, i) for i in range(2)]
    # Disjoint over a whole thesis run: 3000 training, 50 validation, 500 evaluation episodes.
    training = {training_seed(3, e) for e in range(3000)}
    validation = {validation_seed(3, i) for i in range(50)}
    evaluation = {eval_seed(3, i) for i in range(500)}
    assert not (training & validation) and not (training & evaluation)
    assert not (validation & evaluation)


def test_truncation_bootstraps_and_termination_does_not(tmp_path):
    """The replay stores the env's termination only; the TD target follows it."""
    job = compose_train(*TINY_TRAIN, f"store.root={tmp_path / 'runs'}", "env.max_steps=6")
    trainer = Trainer(job)
    trainer.run_episode()  # truncated: 6 motion steps cannot explore the map
    n = trainer.decisions
    assert not trainer.replay.terminal[n - 1]  # its last transition bootstraps
    free = compose_train(*TINY_TRAIN, f"store.root={tmp_path / 'free'}")
    finishing = Trainer(free)
    finishing.run_episode()
    m = finishing.decisions
    assert finishing.replay.terminal[m - 1] and not finishing.replay.terminal[: m - 1].any()
    batch = {"reward": torch.tensor([1.0, 1.0]), "terminal": torch.tensor([0.0, 1.0])}
    q_next = torch.tensor([[2.0, 3.0], [2.0, 3.0]])
    y = double_dqn_target(q_next, q_next, batch["reward"], batch["terminal"], 0.5)
    torch.testing.assert_close(y, torch.tensor([1.0 + 0.5 * 3.0, 1.0]))


def test_step_discount_is_gamma_to_the_motion_steps():
    """discount=step: y = r + γ^Δsteps Q(s', a*); decision: y = r + γ Q(s', a*)."""
    online, target = tiny_nets()
    batch = tiny_batch(n=4)
    batch["duration"] = np.array([1, 2, 5, 27], np.float32)
    with torch.no_grad():
        next_q = target(torch.as_tensor(batch["next_obs"]))
        best = online(torch.as_tensor(batch["next_obs"])).argmax(1)
        bootstrap = next_q.gather(1, best[:, None]).squeeze(1).numpy()
        q = (
            online(torch.as_tensor(batch["obs"]))
            .gather(1, torch.as_tensor(batch["action"])[:, None])
            .squeeze(1)
            .numpy()
        )
    for discount, gamma in (("decision", np.full(4, 0.9)), ("step", 0.9 ** batch["duration"])):
        config = DQNConfig(
            gamma=0.9, discount=discount, loss="mse", lr=1e-9, fused_adam=False, bf16=False
        )
        net, tgt = copy.deepcopy(online), copy.deepcopy(target)
        out = td_update(net, tgt, make_optimizer(net, config, torch.device("cpu")), batch,
                        config, torch.device("cpu"))  # fmt: skip
        y = batch["reward"] + gamma * (1 - batch["terminal"]) * bootstrap
        np.testing.assert_allclose(out["td_abs"], np.abs(y - q), rtol=1e-5, atol=1e-6)


# --------------------------------------------------------------------------------- learning
# On the fixed office map at 56 × 56 with a pure time reward (coverage_weight = 0: the return
# is minus the motion steps to explore the map), α = 0.2 explores faster than α = 5.0 in all
# 30 paired episodes probed in development; always-0.2 beats uniform random α by 7.5 steps on
# the eval seeds below. Trained (20 episodes, ~320 updates): +7.2 ± 7.3 steps over random,
# Wilcoxon p = 4e-5; the untrained network (always α = 5.0): -5.9, p = 1.
LEARN = (
    "env.map_rows=56",
    "env.map_cols=56",
    "env.coverage_weight=0",
    "env.step_penalty=1",
    "train.reward_scale=0.05",
    "train.gamma=0.9",
    "train.episodes=20",
    "train.hidden=64",
    "train.buffer_capacity=5000",
    "train.learning_starts=100",
    "train.target_update=50",
    "train.lr=5e-4",
    "train.checkpoint_every=5",
    "train.eps_fraction=0.5",
    "train.batch_size=32",
    "train.train_frequency=1",
    "train.bf16=false",
    "train.eval_every=0",
    "train.threads=1",
    "train.device=cpu",
    "seed=0",
    "progress=false",
)


def paired_returns(env, policy, seeds):
    """Returns of ``policy(observation, rng)`` on episodes reset with ``seeds``."""
    out, actions = [], []
    for seed in seeds:
        rng = np.random.default_rng([seed, 7])
        obs, info = env.reset(seed=seed)
        done, total = False, 0.0
        while not done:
            action = policy(obs, rng)
            actions.append(action)
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            done = terminated or truncated
        out.append(total)
    return np.array(out), np.array(actions)


def test_trained_policy_beats_random_alpha(tmp_path):
    job = compose_train(*LEARN, f"store.root={tmp_path / 'runs'}")
    table = run_train(job)
    assert len(table) == 20
    env = ExplorationEnv(**job.env_kwargs, scorers=list(job.method.scorers))
    seeds = [episode_seed(777, i) for i in range(30)]  # not the training seeds
    greedy = GreedyQPolicy(job.checkpoint_dir() / "latest.pt", env.observation_space.shape,
                           job.method.scorers)  # fmt: skip
    trained_returns, actions = paired_returns(env, lambda o, rng: greedy(o, None), seeds)
    random_returns, _ = paired_returns(env, lambda o, rng: int(rng.integers(2)), seeds)
    difference = trained_returns - random_returns
    p = stats.wilcoxon(difference, alternative="greater").pvalue
    message = (
        f"trained {trained_returns.mean():.2f} vs random {random_returns.mean():.2f}, "
        f"paired difference {difference.mean():.2f} ± {difference.std():.2f}, "
        f"Wilcoxon p={p:.2g}, α=0.2 in {np.mean(actions == 0):.0%} of decisions"
    )
    assert difference.mean() > 0 and p < 0.01, message


# ------------------------------------------------------------------------------ CLI errors
@pytest.fixture(scope="module")
def bad_checkpoints(trained, tmp_path_factory):
    """A checkpoint trained on 40 × 40 (not the default 100 × 100) and a truncated one."""
    job, _, _ = trained
    folder = tmp_path_factory.mktemp("bad")
    data = (job.checkpoint_dir() / "best.pt").read_bytes()
    (folder / "truncated.pt").write_bytes(data[: len(data) // 2])
    return {"other_arch": job.checkpoint_dir() / "best.pt", "truncated": folder / "truncated.pt"}


CLI_CASES = {
    "unknown_ablation": (
        ["train", "ablation=nope"],
        ["unknown ablation 'nope'", "dueling_coverage", "dueling_per_coverage",
         "dueling_per_shannon", "per_coverage"],
    ),
    "not_trainable": (["train", "method=alpha_0.2"], ["'alpha_0.2' is not trainable"]),
    "bad_loss": (["train", "train.loss=foo"], ["train.loss='foo'", "huber", "mse"]),
    # the shipped model is for {0.2, 5.0}: another action set has nothing to fall back on
    "empty_store": (["eval", "method=model", "method.scorers=[behavioral:0.2,behavioral:1.0]"],
                    ["no trained model in the store"]),
    "other_arch": (["eval", "method=model", "checkpoint={other_arch}"],
                   ["another architecture", "shape=[40, 40] (need [100, 100])"]),
    "truncated": (["eval", "method=model", "checkpoint={truncated}"],
                  ["cannot be read safely", "truncated"]),
}  # fmt: skip


@pytest.mark.parametrize(
    "args, needles",
    list(CLI_CASES.values()),
    ids=list(CLI_CASES),
)
def test_cli_bad_input_is_one_line_and_writes_nothing(args, needles, bad_checkpoints, tmp_path,
                                                       capsys, monkeypatch):  # fmt: skip
    from beexp.cli import main

    root = tmp_path / "runs"
    monkeypatch.chdir(tmp_path)
    argv = [a.format(**bad_checkpoints) for a in args] + ["progress=false", f"store.root={root}"]
    capsys.readouterr()
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("beexp: error: "), err
    assert "Traceback" not in err + out
    for needle in needles:
        assert needle in lines[0], lines[0]
    assert not root.exists()
    assert not (tmp_path / "outputs").exists()


def test_cli_bad_input_exit_status_in_a_subprocess(bad_checkpoints, tmp_path):
    root = tmp_path / "runs"
    for args in (
        ["eval", "method=model", f"checkpoint={bad_checkpoints['truncated']}"],
        ["train", "ablation=nope"],
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "beexp.cli", *args, f"store.root={root}"],
            cwd=tmp_path, env=subprocess_env(), capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert proc.returncode == 2, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert "Traceback" not in proc.stderr
    assert not root.exists()


# --------------------------------------------------------------------------- shipped model
def test_exported_model_is_small_weights_only_and_checksummed(tmp_path):
    from beexp.agents import shipped

    net, arch = tiny_checkpoint(tmp_path / "best.pt")
    path = shipped.export(tmp_path / "best.pt", "tiny", tmp_path / "models")
    payload = torch.load(path, map_location="cpu", weights_only=True)  # loads weights-only
    assert all(t.dtype == torch.float16 for t in payload["network"].values())
    found, name, entry = shipped.shipped_checkpoint(SCORERS, tmp_path / "models")
    assert (found, name, entry["file"]) == (path, "tiny", "tiny.pt")
    assert shipped.manifest(tmp_path / "models")["tiny"]["sha256"] == shipped.sha256(path)
    # the greedy policy of the shipped file acts like the float16-rounded network
    policy = GreedyQPolicy(path, (6, 40, 40), SCORERS)
    x = torch.rand(5, 6, 40, 40, generator=torch.Generator().manual_seed(2))
    rounded = build_network(arch)
    rounded.load_state_dict({k: v.half().float() for k, v in net.state_dict().items()})
    with torch.no_grad():
        torch.testing.assert_close(policy.network(x), rounded(x))
    # another action set finds nothing; a changed byte is refused in one line
    assert shipped.shipped_checkpoint(["behavioral:0.2"], tmp_path / "models") is None
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(BeexpError, match="differs from the manifest") as info:
        shipped.shipped_checkpoint(SCORERS, tmp_path / "models")
    assert "\n" not in str(info.value)


def test_model_checkpoint_order_explicit_store_then_shipped(trained, tmp_path, monkeypatch):
    """checkpoint=PATH or a training run id, else the newest run (of ablation=), else the
    shipped model; each policy gets its own method label."""
    from beexp.agents import shipped
    from beexp.experiment.policy_source import locate_checkpoint

    job, root, _ = trained
    best = job.checkpoint_dir() / "best.pt"
    tiny_checkpoint(tmp_path / "best.pt")
    shipped.export(tmp_path / "best.pt", "tiny", tmp_path / "models")
    monkeypatch.setattr(shipped, "models_dir", lambda: tmp_path / "models")
    short = job.run_id.removeprefix("train-")
    by_path = locate_checkpoint(root, "model", SCORERS, str(best))
    by_run = locate_checkpoint(root, "model", SCORERS, job.run_id)
    newest = locate_checkpoint(root, "model", SCORERS)
    for source in (by_path, by_run, newest):
        assert source.path == str(best) and source.train_run == job.run_id
        assert source.method_label("model") == f"model@{short}"
        assert source.ablation == "dueling_per_coverage" and source.sha256 == sha256_of(best)
    assert "newest training run" in newest.how and "training run" in by_run.how
    latest = locate_checkpoint(root, "model", SCORERS, str(job.checkpoint_dir() / "latest.pt"))
    assert latest.policy == f"{short}:latest"  # another file of the run: another label
    assert locate_checkpoint(root, "model", SCORERS, ablation="dueling_per_coverage") == newest
    shipped_model = locate_checkpoint(tmp_path / "empty", "model", SCORERS)
    assert shipped_model.path == str(tmp_path / "models" / "tiny.pt")
    assert shipped_model.policy == "shipped:tiny" and "shipped model 'tiny'" in shipped_model.how
    for bad, words in (
        ("train-none-0123456789", "no training run of that id"),
        (str(tmp_path / "nope.pt"), "does not exist"),
        (str(tmp_path), "is a folder"),
    ):
        with pytest.raises(BeexpError, match=words):
            locate_checkpoint(root, "model", SCORERS, bad)
    with pytest.raises(BeexpError, match="no trained model"):
        locate_checkpoint(tmp_path / "empty", "model", ["behavioral:0.2", "shannon"])
    with pytest.raises(BeexpError, match="of ablation 'per_coverage'"):
        locate_checkpoint(root, "model", SCORERS, ablation="per_coverage")


def sha256_of(path) -> str:
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def test_a_checkpoint_whose_tensors_do_not_fit_its_architecture_is_one_line(tmp_path):
    """It unpickles safely and names the right architecture, but holds another network."""
    _, arch = tiny_checkpoint(tmp_path / "m.pt", hidden=16)
    payload = load_checkpoint(tmp_path / "m.pt")
    other = build_network({**arch, "hidden": 8}).state_dict()
    save_checkpoint(tmp_path / "bad.pt", {**payload, "network": other})
    with pytest.raises(BeexpError, match="does not fit its recorded architecture") as info:
        GreedyQPolicy(tmp_path / "bad.pt", (6, 40, 40), SCORERS)
    assert "\n" not in str(info.value) and "size mismatch" in str(info.value)
    with pytest.raises(BeexpError, match="is a folder"):
        load_checkpoint(tmp_path)
