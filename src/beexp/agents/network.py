"""The Q-network of thesis §4.4 (Fig. 4.3): a DQN-style CNN over stacked grids, dueling head."""

from __future__ import annotations

import torch
from torch import nn


class QNetwork(nn.Module):
    """CNN encoder 8×8/4 → 64, 4×4/2 → 128, 3×3/1 → 128 (ReLU), a fully connected layer, and a
    dueling head ``Q = V + A − mean(A)`` (or a plain linear head).

    With a 6 × 100 × 100 input the encoder output is 128 × 9 × 9 = 10,368 features (Eq. 4.11).

    Args:
        in_channels: 2k stacked channels (occupancy probability and robot mask per frame).
        shape: (rows, cols) of the grid.
        n_actions: number of discrete α.
        hidden: width of the fully connected layer.
        dueling: dueling head (True) or plain head (False).
    """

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
