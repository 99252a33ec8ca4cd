"""The greedy policy of a trained Q-network (``policy: model``)."""

from __future__ import annotations

import numpy as np
import torch

from beexp.agents.checkpoint import check_compatible, load_checkpoint, load_network
from beexp.agents.network import CandidateQNetwork, QNetwork
from beexp.agents.replay import quantized_observation
from beexp.errors import BeexpError


def architecture(
    observation_shape, n_actions: int, hidden: int, dueling: bool, observation: str = "full"
) -> dict:
    """The architecture record a checkpoint must match; ``observation`` is the frame design
    (:mod:`beexp.sim.observation`) the network reads. A ``candidates`` network reads tables of
    any number of rows: its record holds the row width, ``n_actions`` 0 (any)."""
    if observation == "candidates":
        width = int(observation_shape[-1])
        return {
            "observation": observation,
            "in_channels": width,
            "shape": [width],
            "n_actions": 0,
            "hidden": int(hidden),
            "dueling": bool(dueling),
        }
    return {
        "observation": observation,
        "in_channels": int(observation_shape[0]),
        "shape": [int(observation_shape[1]), int(observation_shape[2])],
        "n_actions": int(n_actions),
        "hidden": int(hidden),
        "dueling": bool(dueling),
    }


def build_network(arch: dict) -> QNetwork | CandidateQNetwork:
    if arch.get("observation") == "candidates":
        return CandidateQNetwork(arch["in_channels"], arch["hidden"], arch["dueling"])
    return QNetwork(
        arch["in_channels"],
        tuple(arch["shape"]),
        arch["n_actions"],
        arch["hidden"],
        arch["dueling"],
    )


@torch.no_grad()
def greedy_action(network: QNetwork | CandidateQNetwork, observation: np.ndarray, device) -> int:
    """argmax_a Q(s, a) of one observation, as the replay would store it (a candidate table's
    arg max is one of its candidate rows: the others hold ``INVALID_Q``).

    Raises:
        BeexpError: a Q value is not finite (the arg max of a NaN is action 0, silently).
    """
    if network.quantized:
        observation = quantized_observation(observation)
    x = torch.as_tensor(observation, dtype=torch.float32, device=device)[None]
    q = network(x)
    if not bool(torch.isfinite(q).all()):
        raise BeexpError(
            f"the Q-network gave non-finite Q values {q[0].tolist()}: its weights are not "
            "finite or overflow on this observation; retrain or use another checkpoint"
        )
    return int(q.argmax(dim=1).item())


def check_finite_weights(network: QNetwork, checkpoint_path) -> None:
    """Refuse (one line naming the checkpoint) a network with a NaN or infinite weight."""
    for name, tensor in network.state_dict().items():
        if tensor.is_floating_point() and not bool(torch.isfinite(tensor).all()):
            raise BeexpError(
                f"checkpoint {str(checkpoint_path)!r}: non-finite weights ({name} holds NaN or "
                "inf): it cannot act; retrain or use another checkpoint"
            )


class GreedyQPolicy:
    """Acts greedily with the network of a checkpoint (thesis: the ``model`` method)."""

    def __init__(self, checkpoint_path, observation_shape, scorers, observation: str = "full"):
        payload = load_checkpoint(checkpoint_path)
        arch = payload.get("architecture", {})
        needed = architecture(
            observation_shape,
            len(scorers),
            arch.get("hidden", 0),
            arch.get("dueling", True),
            observation,
        )
        check_compatible(payload, needed, scorers, checkpoint_path)
        self.network = build_network(arch)
        # One thread: a forward pass at batch 1 gains nothing from more, and beside other
        # processes (an eval's other workers, a training) their barriers made it 2–10× slower
        # (docs/benchmarks.md, "Model evaluations"); parallel episodes come from the eval's
        # workers. The Q values are bit for bit those of any thread count
        # (tests/test_checkpoint.py).
        torch.set_num_threads(1)
        load_network(self.network, payload["network"], checkpoint_path)
        check_finite_weights(self.network, checkpoint_path)
        self.network.eval()
        self.device = torch.device("cpu")

    def __call__(self, observation, info) -> int:
        return greedy_action(self.network, observation, self.device)
