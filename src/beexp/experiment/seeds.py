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
MAX_SEED = 2**63  # master seeds lie in [0, 2^63): they also seed torch (a signed 64-bit int)


def check_seed(seed, name: str = "seed") -> int:
    """``seed`` as an int in [0, 2^63), or a one-line BeexpError naming it."""
    from beexp.errors import BeexpError

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise BeexpError(f"{name}={seed!r}: must be an integer in [0, 2^63)")
    if not 0 <= int(seed) < MAX_SEED:
        raise BeexpError(f"{name}={seed}: must be an integer in [0, 2^63)")
    return int(seed)


def check_episode(episode, name: str = "episode") -> int:
    """``episode`` as an int >= 0 (an index, not 1.5 or True), or a one-line BeexpError."""
    from beexp.errors import BeexpError

    if isinstance(episode, bool) or not isinstance(episode, (int, np.integer)) or episode < 0:
        raise BeexpError(f"{name}={episode!r}: must be an integer >= 0")
    return int(episode)


def _seed(seed, episode, *stream: int) -> int:
    # int(1.5) would be 1: refused instead, so no two inputs share a stream by truncation
    entropy = [check_seed(seed), check_episode(episode), *stream]
    return int(np.random.SeedSequence(entropy).generate_state(1)[0])


def episode_seed(seed: int, episode: int) -> int:
    """The env seed of evaluation episode ``episode`` of a job with master ``seed``
    (integers: ``seed`` in [0, 2^63), ``episode`` >= 0; anything else is a BeexpError)."""
    return _seed(seed, episode)


def training_seed(seed: int, episode: int) -> int:
    """The env seed of training episode ``episode``."""
    return _seed(seed, episode, TRAINING)


def validation_seed(seed: int, episode: int) -> int:
    """The env seed of greedy-validation episode ``episode`` (the same at every validation)."""
    return _seed(seed, episode, VALIDATION)
