"""Helpers of the learner and training tests (test_replay, test_dqn, test_checkpoint,
test_train): tiny runs, recorded episodes, replay feeders, tiny networks and checkpoints."""

from __future__ import annotations

import copy
import os
import sys
from pathlib import Path

import numpy as np
import torch

from beexp.agents.checkpoint import save_checkpoint
from beexp.agents.network import QNetwork
from beexp.agents.policy import architecture, build_network
from beexp.agents.replay import ReplayBuffer, quantized_observation
from beexp.experiment.seeds import episode_seed
from beexp.experiment.train_job import TrainJob
from beexp.sim.env import ExplorationEnv
from support.jobs import compose_job

REPO = Path(__file__).resolve().parents[2]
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
    shape = env.observation_space.shape
    frame_shape = (shape[0] // c.frame_stack, *shape[1:])
    return ReplayBuffer(capacity, frame_shape, c.frame_stack, prioritized, **kw)


def newest_frame(buffer: ReplayBuffer, observation: np.ndarray) -> np.ndarray:
    """The newest frame of a stacked observation: its last ``frame_shape[0]`` channels."""
    return observation[-buffer.frame_shape[0] :]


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
                b.start_episode(newest_frame(b, frame["obs"]))
            else:
                prev = episode[t - 1]
                b.add(
                    prev["action"], prev["reward"], prev["terminal"], newest_frame(b, frame["obs"])
                )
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


def window_checkpoint(path, scorers=tuple(SCORERS), favour=None):
    """A small network of the window design (9 × 100 × 100); ``favour``: the action it
    always takes (its advantage head is zeroed but for that action's bias)."""
    torch.manual_seed(0)
    arch = architecture((9, 100, 100), len(scorers), 16, True, "window")
    net = build_network(arch)
    if favour is not None:  # Q(s, favour) > Q(s, other) for every s
        with torch.no_grad():
            for p in net.advantage.parameters():
                p.zero_()
            net.advantage.bias[favour] = 1.0
    save_checkpoint(
        path, {"architecture": arch, "scorers": list(scorers), "network": net.state_dict()}
    )
    return arch
