"""The Q-networks: the thesis' CNN over stacked grids with a dueling head (§4.4, Fig. 4.3),
and a network that scores every frontier candidate of a decision (``observation=candidates``)."""

from __future__ import annotations

import torch
from torch import nn


class QNetwork(nn.Module):
    """CNN encoder 8×8/4 → 64, 4×4/2 → 128, 3×3/1 → 128 (ReLU), a fully connected layer, and a
    dueling head ``Q = V + A − mean(A)`` (or a plain linear head).

    With a 6 × 100 × 100 input the encoder output is 128 × 9 × 9 = 10,368 features (Eq. 4.11).
    It reads observations on the replay's uint8 levels (:func:`beexp.agents.replay.quantize`).

    Args:
        in_channels: 2k stacked channels (occupancy probability and robot mask per frame).
        shape: (rows, cols) of the grid.
        n_actions: number of discrete α.
        hidden: width of the fully connected layer.
        dueling: dueling head (True) or plain head (False).
    """

    quantized = True

    def __init__(
        self, in_channels: int, shape, n_actions: int, hidden: int = 512, dueling: bool = True
    ):
        super().__init__()
        self.encoder = nn.Sequential(
            nn.Conv2d(in_channels, 64, 8, stride=4),
            nn.ReLU(),
            nn.Conv2d(64, 128, 4, stride=2),
            nn.ReLU(),
            nn.Conv2d(128, 128, 3, stride=1),
            nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            features = self.encoder(torch.zeros(1, in_channels, *shape)).shape[1]
        self.features = features
        self.fc = nn.Sequential(nn.Linear(features, hidden), nn.ReLU())
        self.dueling = dueling
        if dueling:
            self.value = nn.Linear(hidden, 1)
            self.advantage = nn.Linear(hidden, n_actions)
        else:
            self.head = nn.Linear(hidden, n_actions)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Q values (batch, n_actions) of observations (batch, in_channels, rows, cols)."""
        h = self.fc(self.encoder(x))
        if not self.dueling:
            return self.head(h)
        return dueling_aggregate(self.value(h), self.advantage(h))


def dueling_aggregate(value: torch.Tensor, advantage: torch.Tensor) -> torch.Tensor:
    """Q(s, a) = V(s) + A(s, a) − (1/|A|) Σ_a' A(s, a') (thesis §4.4, dueling architecture)."""
    return value + advantage - advantage.mean(dim=1, keepdim=True)


INVALID_Q = -1e9  # the Q value of a table row without a candidate: never the arg max


class CandidateQNetwork(nn.Module):
    """Q per frontier candidate from the candidate table (``observation=candidates``,
    :func:`beexp.sim.candidates.features.candidate_table`): a permutation-equivariant DeepSets
    network, so the order of the rows and their number do not matter.

    Each row's features (every column but ``valid``) are squashed by sign(x)·log(1 + |x|), so
    metres, m² and counts of any map size meet the network on one scale; two equivariant
    layers ``h_i ← ReLU(W h_i + U mean_valid(h))`` (Zaheer et al. 2017) encode each
    candidate with the others; a dueling head gives ``Q_i = V(mean_valid(h)) + A_i −
    mean_valid(A)``; rows without a candidate get :data:`INVALID_Q`.

    Args:
        width: columns of a table row, ``valid`` included.
        hidden: width of the per-candidate layers.
        dueling: dueling head (True) or A_i alone (False).
    """

    quantized = False  # reads the table as the env gives it (no uint8 levels)

    def __init__(self, width: int, hidden: int = 128, dueling: bool = True):
        super().__init__()
        self.embed = nn.Sequential(nn.Linear(width - 1, hidden), nn.ReLU())
        self.own = nn.ModuleList([nn.Linear(hidden, hidden) for _ in range(2)])
        self.pooled = nn.ModuleList([nn.Linear(hidden, hidden, bias=False) for _ in range(2)])
        self.dueling = dueling
        self.advantage = nn.Sequential(nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1))
        if dueling:
            self.value = nn.Sequential(nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1))

    def forward(self, table: torch.Tensor) -> torch.Tensor:
        """Q values (batch, rows) of candidate tables (batch, rows, width)."""
        valid = table[..., -1] > 0.5
        x = table[..., :-1]
        h = self.embed(torch.sign(x) * torch.log1p(x.abs()))
        for own, pooled in zip(self.own, self.pooled, strict=True):
            h = torch.relu(own(h) + pooled(masked_mean(h, valid))[:, None, :])
        advantage = self.advantage(h).squeeze(-1)
        if self.dueling:
            # Q = V + A − mean(A), the mean over this decision's candidates only.
            value = self.value(masked_mean(h, valid))
            q = value + advantage - masked_mean(advantage[..., None], valid)
        else:
            q = advantage
        return q.masked_fill(~valid, INVALID_Q)


def masked_mean(h: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """(batch, features) mean of ``h`` (batch, rows, features) over the rows where ``valid``
    (batch, rows) holds; 0 where no row does."""
    weight = valid.to(h.dtype)[..., None]
    return (h * weight).sum(dim=1) / weight.sum(dim=1).clamp(min=1.0)
