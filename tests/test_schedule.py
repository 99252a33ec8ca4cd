"""The α schedule (beexp.analysis.schedule): decisions binned by step, the α composition."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from beexp.analysis import schedule
from beexp.analysis.stats import wilson_interval
from support.stores import decision_rows


def test_decisions_are_binned_at_the_step_they_are_taken():
    rows = decision_rows("m", 0, [0.2, 5.0, 0.2, 5.0], [9, 10, 11, 25])
    frame = pd.DataFrame(rows)
    assert list(schedule.taken_step(frame)) == [0, 9, 10, 11]
    composition = schedule.alpha_composition(frame, bin_steps=10)
    counts = composition.set_index(["label", "alpha"])["count"]
    # taken at 0 and 9 → bin 1–10; taken at 10 and 11 → bin 11–20.
    assert counts[("1–10", 0.2)] == 1 and counts[("1–10", 5.0)] == 1
    assert counts[("11–20", 0.2)] == 1 and counts[("11–20", 5.0)] == 1


def test_step_and_episode_weighted_composition_differ_as_they_should():
    # One long episode with 10 decisions at α = 5 inside steps 1–10, four short ones with two
    # decisions at α = 0.2 each: pooled, α = 5 is 10/18 of the bin; per episode it is 1/5.
    rows = decision_rows("random_alpha", 0, [5.0] * 10, list(range(1, 11)))
    for e in range(1, 5):
        rows += decision_rows("random_alpha", e, [0.2, 0.2], [3, 6])
    composition = schedule.alpha_composition(pd.DataFrame(rows), bin_steps=10)
    five = composition[(composition["alpha"] == 5.0) & (composition["bin"] == 0)].iloc[0]
    assert five["n_decisions"] == 18 and five["n_episodes"] == 5
    assert five["share_step"] == pytest.approx(10 / 18)
    assert five["share_episode"] == pytest.approx(1 / 5)
    _, lo, hi = wilson_interval(10, 18)
    assert (five["lo_step"], five["hi_step"]) == (pytest.approx(lo), pytest.approx(hi))
    _, lo, hi = wilson_interval(1, 5)  # n = episodes
    assert (five["lo_episode"], five["hi_episode"]) == (pytest.approx(lo), pytest.approx(hi))
    shares = (
        composition[composition["bin"] == 0].groupby("bin")[["share_step", "share_episode"]].sum()
    )
    assert np.allclose(shares.to_numpy(), 1.0)  # each bar sums to 1
    assert schedule.multi_alpha_methods(pd.DataFrame(rows), ["random_alpha"]) == ["random_alpha"]
