"""The three episode seed streams: fixed values, integers only, and never a shared seed."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from beexp.errors import BeexpError
from beexp.experiment.seeds import MAX_SEED, episode_seed, training_seed, validation_seed


def test_the_streams_keep_their_values():
    # SeedSequence of [seed, episode(, stream)]: a change here changes every stored episode
    assert episode_seed(0, 0) == 2968811710 == episode_seed(np.int64(0), np.uint32(0))
    assert (episode_seed(3, 7), training_seed(3, 7), validation_seed(3, 7)) == (
        2580024465, 1366147560, 17563719)  # fmt: skip


def test_episode_seeds_take_integers_only():
    for seed, episode, name in [(1.5, 0, "seed=1.5"), (True, 0, "seed=True"),
                                (0, 1.5, "episode=1.5"), (0, -1, "episode=-1")]:  # fmt: skip
        with pytest.raises(BeexpError, match=f"{name}: must be an integer"):
            episode_seed(seed, episode)
    with pytest.raises(BeexpError, match=r"seed=-1: must be an integer in \[0, 2\^63\)"):
        training_seed(-1, 0)
    with pytest.raises(BeexpError, match=r"seed=9223372036854775808: must be an integer"):
        validation_seed(MAX_SEED, 0)


@given(st.integers(0, 2**40), st.integers(0, 5000))
def test_evaluation_training_and_validation_never_share_an_episode_seed(seed, n):
    """Within one master seed, the first n + 1 episodes of the three streams are 3(n + 1)
    distinct env seeds (checked on a window around n, not all n)."""
    episodes = range(max(0, n - 20), n + 1)
    drawn = [f(seed, i) for f in (episode_seed, training_seed, validation_seed) for i in episodes]
    assert len(set(drawn)) == len(drawn)
