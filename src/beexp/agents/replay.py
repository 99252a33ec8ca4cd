"""Experience replay with compact frames: uniform and prioritized (thesis §4.4, PER [32]).

**Storage.** A state is the stack of the last k decision frames (§4.4). Every frame is stored
once, in a ring of ``capacity`` slots, its channels quantised to uint8 (v·255 rounded: exact
for the 0/1 robot channels, :func:`quantized_observation` applies the same to what a greedy
policy sees). Slot i holds the
newest frame of state s_i with the action, reward and termination that followed it; s_{i+1}'s
newest frame is slot i + 1, and an episode's final frame gets a slot of its own that starts no
transition. Stacks are rebuilt on sampling, clipped at the episode's first frame (the env
repeats its first frame after ``reset``). About 20 kB per transition for the thesis' 2 × 100 ×
100 frames, 30 kB for the window design's 3 × 100 × 100 (:mod:`beexp.sim.observation`).

**Sampling.** One sum tree over the slots serves both kinds: a slot's priority is 0 while it
cannot be sampled (no next frame yet, an episode's last frame, history overwritten). Uniform
replay gives every valid slot priority 1. Prioritized replay gives a new transition the
current maximum priority, samples proportionally to (|δ| + ε)^a, and weights each sample by
the importance weight (N·P(i))^-β normalised by the batch's largest weight.
"""

from __future__ import annotations

import numba
import numpy as np

from beexp.errors import BeexpError


@numba.njit(cache=True, nogil=True)
def _tree_set(tree, leaves, index, value):
    # Parents are recomputed from their children (not shifted by a delta), so a subtree whose
    # leaves are all zero sums to exactly zero and is never descended into.
    i = index + leaves
    tree[i] = value
    i >>= 1
    while i >= 1:
        tree[i] = tree[2 * i] + tree[2 * i + 1]
        i >>= 1


@numba.njit(cache=True, nogil=True)
def _tree_find(tree, leaves, mass):
    """The leaf whose prefix interval of the priorities contains ``mass``."""
    i = 1
    while i < leaves:
        left = 2 * i
        if mass < tree[left] or tree[left + 1] <= 0.0:
            i = left
        else:
            mass -= tree[left]
            i = left + 1
    return i - leaves


class SumTree:
    """Binary sum tree over ``capacity`` non-negative priorities: set, total, prefix search."""

    def __init__(self, capacity: int):
        self.capacity = capacity
        self.leaves = 1 << max(0, (capacity - 1).bit_length())
        self.tree = np.zeros(2 * self.leaves)

    def set(self, index: int, priority: float) -> None:
        _tree_set(self.tree, self.leaves, int(index), float(priority))

    def get(self, index) -> np.ndarray:
        return self.tree[np.asarray(index) + self.leaves]

    @property
    def total(self) -> float:
        return float(self.tree[1])

    def find(self, mass: float) -> int:
        """Index i with Σ_{j<i} p_j ≤ mass < Σ_{j≤i} p_j (for 0 ≤ mass < total)."""
        return int(_tree_find(self.tree, self.leaves, float(mass)))


class ReplayBuffer:
    """Ring replay of compact frames, sampled uniformly or by priority (see module docstring).

    Args:
        capacity: number of slots (≈ transitions).
        frame_shape: (channels, rows, cols) of one frame.
        frame_stack: k, frames per state.
        prioritized: proportional prioritized replay (else uniform).
        alpha: priority exponent a; eps: ε added to |δ|.
        quantized: frames on uint8 levels (the grid designs), else float32 as given (the
            candidate table, whose features are metres and nats, not shares).
    """

    def __init__(
        self,
        capacity: int,
        frame_shape,
        frame_stack: int,
        prioritized: bool,
        alpha: float = 0.6,
        eps: float = 1e-3,
        quantized: bool = True,
    ):
        if capacity < frame_stack + 2:
            raise BeexpError(f"replay capacity={capacity}: must be >= {frame_stack + 2}")
        self.capacity = int(capacity)
        self.frame_shape = tuple(frame_shape)
        self.frame_stack = int(frame_stack)
        self.prioritized = bool(prioritized)
        self.alpha = float(alpha)
        self.eps = float(eps)
        self.quantized = bool(quantized)
        self.frames = np.zeros((capacity, *self.frame_shape), np.uint8 if quantized else np.float32)
        self.action = np.zeros(capacity, np.int64)
        self.reward = np.zeros(capacity, np.float32)
        self.terminal = np.zeros(capacity, np.bool_)
        self.duration = np.ones(capacity, np.int32)  # motion steps of the decision
        self.offset = np.zeros(capacity, np.int64)  # slots since the episode's first frame
        self.tree = SumTree(capacity)
        self.max_priority = 1.0
        self.position = 0  # next slot to write
        self.size = 0  # slots written, up to capacity
        self._open = False  # an episode's last frame is waiting for its action
        self._last = 0  # slot of the frame the next add() acts from

    # ------------------------------------------------------------------------ writing
    def _write_frame(self, frame: np.ndarray, offset: int) -> int:
        slot = self.position
        # Overwriting slot j breaks j itself and the stacks of the k - 1 slots after it.
        for k in range(self.frame_stack):
            self.tree.set((slot + k) % self.capacity, 0.0)
        self.frames[slot] = quantize(frame) if self.quantized else frame
        self.offset[slot] = offset
        self.action[slot], self.reward[slot], self.terminal[slot] = 0, 0.0, False
        self.duration[slot] = 1
        self.position = (slot + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        return slot

    def start_episode(self, frame: np.ndarray) -> None:
        """The first frame of an episode (after ``env.reset``): the observation's last
        ``frame_shape[0]`` channels."""
        self._last = self._write_frame(frame, 0)
        self._open = True

    def add(self, action: int, reward: float, terminated: bool, frame, duration: int = 1) -> None:
        """The decision taken from the last frame, its reward, and the frame it led to (the
        newest frame of the next observation).

        ``terminated`` is the env's termination only: a truncated episode's last transition
        is stored as non-terminal, so its target bootstraps. ``duration`` is the decision's
        motion steps (for ``train.discount=step``).
        """
        if not self._open:
            raise BeexpError("ReplayBuffer.add before start_episode")
        last = self._last
        self.action[last], self.reward[last], self.terminal[last] = action, reward, terminated
        self.duration[last] = duration
        self._last = self._write_frame(frame, self.offset[last] + 1)
        self.tree.set(last, self.max_priority if self.prioritized else 1.0)

    def end_episode(self) -> None:
        """The last frame written starts no transition."""
        self._open = False

    # ----------------------------------------------------------------------- sampling
    def __len__(self) -> int:
        """Number of transitions that can be sampled."""
        return int(np.count_nonzero(self.tree.get(np.arange(self.capacity)) > 0))

    def stack(self, slot: int) -> np.ndarray:
        """The float32 (k·channels, rows, cols) state whose newest frame is ``slot``."""
        k = self.frame_stack
        first = slot - self.offset[slot]
        sources = [max(slot - (k - 1 - j), first) % self.capacity for j in range(k)]
        frames = self.frames[sources]
        if self.quantized:
            frames = frames / np.float32(255.0)
        return frames.reshape(-1, *self.frame_shape[1:])

    def sample(self, batch_size: int, beta: float, rng: np.random.Generator):
        """A batch of transitions.

        Returns:
            dict with ``obs`` (B, k·channels, rows, cols) float32, ``action`` (B,) int64, ``reward``
            (B,) float32, ``next_obs``, ``terminal`` (B,) float32, ``duration`` (B,) float32
            motion steps, ``weight`` (B,) float32 importance weights (1 for uniform replay)
            and ``index`` (B,) slots.
        """
        total = self.tree.total
        if total <= 0:
            raise BeexpError("the replay buffer holds no complete transition yet")
        # Stratified: one uniform draw in each of batch_size equal segments of the total mass.
        bounds = (np.arange(batch_size) + rng.random(batch_size)) * (total / batch_size)
        index = np.array([self.tree.find(min(m, np.nextafter(total, 0))) for m in bounds])
        priority = self.tree.get(index)
        if self.prioritized:
            # w_i = (N P(i))^-β / max_j w_j; N cancels in the normalisation, so it is not counted.
            weight = (priority / total) ** (-beta)
            weight = (weight / weight.max()).astype(np.float32)
        else:
            weight = np.ones(batch_size, np.float32)
        following = (index + 1) % self.capacity
        return {
            "obs": np.stack([self.stack(i) for i in index]),
            "action": self.action[index],
            "reward": self.reward[index],
            "next_obs": np.stack([self.stack(i) for i in following]),
            "terminal": self.terminal[index].astype(np.float32),
            "duration": self.duration[index].astype(np.float32),
            "weight": weight,
            "index": index,
        }

    def update_priorities(self, index: np.ndarray, td_error: np.ndarray) -> None:
        """Set the priorities (|δ| + ε)^a of sampled transitions (prioritized replay only)."""
        if not self.prioritized:
            return
        priority = (np.abs(td_error) + self.eps) ** self.alpha
        for i, p in zip(index, priority, strict=True):
            if self.tree.get(i) > 0:  # not overwritten since it was sampled
                self.tree.set(i, p)
        self.max_priority = max(self.max_priority, float(priority.max()))

    # ------------------------------------------------------------------ persistence
    def state_arrays(self) -> dict[str, np.ndarray]:
        """Everything needed to restore the buffer, as plain arrays (for ``np.savez``)."""
        return {
            "frames": self.frames[: self.size],
            "action": self.action[: self.size],
            "reward": self.reward[: self.size],
            "terminal": self.terminal[: self.size],
            "duration": self.duration[: self.size],
            "offset": self.offset[: self.size],
            "priority": self.tree.get(np.arange(self.size)),
            "scalars": np.array([self.position, self.size, int(self._open), self._last], np.int64),
            "max_priority": np.array([self.max_priority]),
        }

    def load_state_arrays(self, arrays) -> None:
        size = int(arrays["scalars"][1])
        if arrays["frames"].shape[1:] != self.frames.shape[1:] or size > self.capacity:
            raise BeexpError(
                f"replay state of frames {arrays['frames'].shape[1:]} and {size} slots does not "
                f"fit a buffer of {self.frames.shape[1:]} and {self.capacity} slots"
            )
        for name in ("frames", "action", "reward", "terminal", "duration", "offset"):
            getattr(self, name)[:size] = arrays[name]
        for i, p in enumerate(arrays["priority"]):
            self.tree.set(i, p)
        self.position, self.size = int(arrays["scalars"][0]), size
        self._open, self._last = bool(arrays["scalars"][2]), int(arrays["scalars"][3])
        self.max_priority = float(arrays["max_priority"][0])


def quantize(values: np.ndarray) -> np.ndarray:
    """Values in [0, 1] (probabilities, 0/1 masks) as uint8 levels round(v · 255)."""
    return np.rint(np.asarray(values) * 255.0).astype(np.uint8)


def quantized_observation(observation: np.ndarray) -> np.ndarray:
    """The env observation as the replay rebuilds it: every channel on the uint8 grid."""
    return quantize(observation) / np.float32(255.0)


class LabelledTables:
    """A ring of candidate tables, each with a Monte-Carlo return per row: the data of
    ``train.algorithm=rollout`` (:func:`beexp.agents.dqn.rollout_update`), sampled uniformly.

    Slot i holds a decision's (rows, width) table and (rows,) returns, NaN on the rows without
    a candidate. It has the persistence interface of :class:`ReplayBuffer` (``position``,
    ``size``, :meth:`state_arrays`, :meth:`load_state_arrays`), so a training run checkpoints
    and resumes it the same way.
    """

    def __init__(self, capacity: int, table_shape):
        self.capacity = int(capacity)
        self.tables = np.zeros((self.capacity, *table_shape), np.float32)
        self.returns = np.full((self.capacity, table_shape[0]), np.nan, np.float32)
        self.position = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(self, table: np.ndarray, returns: np.ndarray) -> None:
        self.tables[self.position] = table
        self.returns[self.position] = returns
        self.position = (self.position + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict:
        """``obs`` (B, rows, width) and ``returns`` (B, rows) of uniformly drawn slots."""
        if self.size == 0:
            raise BeexpError("no labelled decision stored yet")
        index = rng.integers(self.size, size=batch_size)
        return {"obs": self.tables[index], "returns": self.returns[index], "index": index}

    def state_arrays(self) -> dict[str, np.ndarray]:
        return {
            "tables": self.tables[: self.size],
            "returns": self.returns[: self.size],
            "scalars": np.array([self.position, self.size], np.int64),
        }

    def load_state_arrays(self, arrays) -> None:
        size = int(arrays["scalars"][1])
        if arrays["tables"].shape[1:] != self.tables.shape[1:] or size > self.capacity:
            raise BeexpError(
                f"labelled tables {arrays['tables'].shape[1:]} × {size} do not fit a store of "
                f"{self.tables.shape[1:]} × {self.capacity}"
            )
        self.tables[:size], self.returns[:size] = arrays["tables"], arrays["returns"]
        self.position, self.size = int(arrays["scalars"][0]), size
