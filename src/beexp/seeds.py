"""Episode seed streams: evaluation, training and the trainer's greedy validation never share one.

Every env reset takes its seed from one of three streams, derived from the job's master seed
with ``numpy.random.SeedSequence``:

| stream | used by | entropy |
| --- | --- | --- |
| :func:`episode_seed` | ``beexp eval``: episode *i* of every method | (seed, i) |
| :func:`training_seed` | ``beexp train``: training episode *i* | (seed, i, TRAINING) |
| :func:`validation_seed` | ``beexp train``: greedy validation episode *i* | (seed, i, VALIDATION) |

So the 500 evaluation episodes of a sweep are never training episodes of a model trained with
the same master seed, and the episodes that select the shipped checkpoint are neither.
"""

from __future__ import annotations

import numpy as np

TRAINING, VALIDATION = 0x7EA1, 0x7A11


def _seed(*entropy: int) -> int:
    return int(np.random.SeedSequence([int(v) for v in entropy]).generate_state(1)[0])


def episode_seed(seed: int, episode: int) -> int:
    """The env seed of evaluation episode ``episode`` of a job with master ``seed``."""
    return _seed(seed, episode)


def training_seed(seed: int, episode: int) -> int:
    """The env seed of training episode ``episode``."""
    return _seed(seed, episode, TRAINING)


def validation_seed(seed: int, episode: int) -> int:
    """The env seed of greedy-validation episode ``episode`` (the same at every validation)."""
    return _seed(seed, episode, VALIDATION)
