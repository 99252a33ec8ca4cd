"""The noisy LiDAR (beexp.sim.perception.noise): its kernel against the plain per-beam twin,
the noise-free case against the thesis' scan, and each noise source doing what it should."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from beexp.sim.perception.noise import (
    SensorNoise,
    draws,
    noisy_scan_cells_plain,
)
from beexp.sim.perception.rays import build_ray_trie, trace_visible_plain
from beexp.sim.perception.sensing import Lidar, SensorModel
from support.scans import RANGE, kernel_cells, noises, world


@settings(deadline=None, max_examples=60)
@given(st.integers(0, 2**31), noises, st.sampled_from([8, 45, 90]))
def test_the_kernel_equals_the_plain_twin(seed, noise, n_beams):
    occupied, robot = world(seed)
    trie = build_ray_trie(n_beams, RANGE)
    uniform, normal = draws(np.random.default_rng(seed), n_beams)
    want = noisy_scan_cells_plain(occupied, *robot, trie, RANGE, noise, uniform, normal)
    assert kernel_cells(occupied, robot, trie, noise, uniform, normal) == want


@settings(deadline=None, max_examples=30)
@given(st.integers(0, 2**31))
def test_without_noise_the_scan_is_the_thesis_scan(seed):
    """Every cell a beam reaches up to its first occupied one, that one a hit; and fused into
    the belief the same log odds, bit for bit, as the noise-free scan."""
    occupied, robot = world(seed)
    trie = build_ray_trie(90, RANGE)
    uniform, normal = draws(np.random.default_rng(seed), 90)
    seen = kernel_cells(occupied, robot, trie, SensorNoise(), uniform, normal)
    visible = trace_visible_plain(occupied, *robot, trie, True)
    assert seen == {j: bool(occupied.flat[j]) for j in visible}
    lidar = Lidar(90, RANGE, SensorModel(), occupied.size)
    exact, noisy = np.zeros(occupied.shape), np.zeros(occupied.shape)
    delta = lidar.scan(occupied, exact, *robot)
    noisy_delta = lidar.scan_noisy(occupied, noisy, *robot, SensorNoise(), uniform, normal)
    np.testing.assert_array_equal(noisy, exact)
    assert noisy_delta == pytest.approx(delta, rel=1e-12)


def true_hits(occupied, robot, trie) -> set[int]:
    return {j for j in trace_visible_plain(occupied, *robot, trie, True) if occupied.flat[j]}


@settings(deadline=None, max_examples=30)
@given(st.integers(0, 2**31), st.floats(0.05, 0.95))
def test_dropout_never_adds_a_hit_or_a_cell(seed, p):
    occupied, robot = world(seed)
    trie = build_ray_trie(90, RANGE)
    uniform, normal = draws(np.random.default_rng(seed), 90)
    clean = kernel_cells(occupied, robot, trie, SensorNoise(), uniform, normal)
    dropped = kernel_cells(occupied, robot, trie, SensorNoise(dropout=p), uniform, normal)
    assert set(dropped) <= set(clean)
    assert {j for j, hit in dropped.items() if hit} <= true_hits(occupied, robot, trie)
    none = kernel_cells(occupied, robot, trie, SensorNoise(dropout=1.0), uniform, normal)
    assert none == {robot[0] * occupied.shape[1] + robot[1]: False}


@settings(deadline=None, max_examples=40)
@given(st.integers(0, 2**31), st.floats(0.1, 3.0), st.integers(0, 89))
def test_range_noise_moves_the_hit_along_its_beam(seed, sigma, beam):
    """One beam: the hit stays on the beam's line, at the cell of the measured range."""
    occupied, robot = world(seed)
    trie = build_ray_trie(90, RANGE)
    uniform, normal = draws(np.random.default_rng(seed), 90)
    keep = np.zeros(90, bool)
    keep[beam] = True
    uniform[~keep, 0] = 0.0  # every other beam drops out
    uniform[keep, 0] = 1.0
    noise = SensorNoise(sigma_cells=sigma, dropout=0.5)
    seen = kernel_cells(occupied, robot, trie, noise, uniform, normal)
    line = [(robot[0] + r, robot[1] + c) for r, c in trie.beams[beam]]
    flats = [r * occupied.shape[1] + c for r, c in line if 0 <= r < 30 and 0 <= c < 30]
    assert set(seen) - {flats[0]} <= set(flats)  # nothing off the beam
    hits = [k for k, f in enumerate(flats) if seen.get(f)]
    assert len(hits) <= 1
    assert all(not seen[f] for f in flats[: hits[0]]) if hits else True  # free before the hit


@settings(deadline=None, max_examples=30)
@given(st.integers(0, 2**31))
def test_lost_returns_see_free_through_walls_and_hit_nothing(seed):
    occupied, robot = world(seed)
    trie = build_ray_trie(90, RANGE)
    uniform, normal = draws(np.random.default_rng(seed), 90)
    lost = kernel_cells(occupied, robot, trie, SensorNoise(max_range=1.0), uniform, normal)
    assert not any(lost.values())
    clean = kernel_cells(occupied, robot, trie, SensorNoise(), uniform, normal)
    assert set(lost) >= set(clean) and any(occupied.flat[j] for j in lost)  # past walls


@settings(deadline=None, max_examples=30)
@given(st.integers(0, 2**31))
def test_spurious_returns_hit_before_the_true_range(seed):
    occupied, robot = world(seed)
    trie = build_ray_trie(90, RANGE)
    uniform, normal = draws(np.random.default_rng(seed), 90)
    spurious = kernel_cells(occupied, robot, trie, SensorNoise(spurious=1.0), uniform, normal)
    clean = kernel_cells(occupied, robot, trie, SensorNoise(), uniform, normal)
    assert set(spurious) <= set(clean)  # never past what the beam reaches
    # a robot walled in on its four sides (seed 1) sees no free cell a false hit could land on
    assume(sum(not occupied.flat[j] for j in clean) > 1)
    assert any(hit and not occupied.flat[j] for j, hit in spurious.items())  # false hits


# ------------------------------------------------------------------ the env with a noisy LiDAR
MODERATE = dict(range_noise_m=0.02, range_noise_per_m=0.01, beam_dropout=0.02,
                spurious_returns=0.005, lost_returns=0.01)  # fmt: skip


def play(env, seed: int) -> tuple[list, np.ndarray]:
    _, info = env.reset(seed=seed)
    trace, done = [], False
    while not done:
        _, reward, terminated, truncated, info = env.step(0)
        trace.append((info["decision"].chosen, info["steps"], reward))
        done = terminated or truncated
    return trace, env.unwrapped._log_odds.copy()


def test_the_same_seed_gives_the_same_noisy_episode_and_another_seed_another():
    from beexp.sim.env import ExplorationEnv

    first, belief = play(ExplorationEnv(scorers=["nearest"], **MODERATE), 4)
    again, belief_again = play(ExplorationEnv(scorers=["nearest"], **MODERATE), 4)
    assert first == again and np.array_equal(belief, belief_again)
    exact, exact_belief = play(ExplorationEnv(scorers=["nearest"]), 4)
    assert first != exact  # the noise changes the episode


def test_the_noise_stream_is_the_episodes_not_the_methods():
    """Two methods on one episode seed start from the same noisy scan, and the random
    frontier's draws leave the sensor's alone: paired comparisons stay paired."""
    from beexp.sim.env import ExplorationEnv

    scans = []
    for scorer in ("nearest", "random", "behavioral:5.0"):
        env = ExplorationEnv(scorers=[scorer], **MODERATE)
        env.reset(seed=9)
        scans.append(env._log_odds.copy())
    assert all(np.array_equal(scans[0], s) for s in scans[1:])
    # the sensor never draws from the env's own generator (maps, starts, random picks)
    exact = ExplorationEnv(scorers=["random"])
    exact.reset(seed=9)
    assert env.np_random.bit_generator.state == exact.np_random.bit_generator.state


def test_the_noisy_env_passes_the_checker_and_the_plain_env_refuses_noise():
    from gymnasium.utils.env_checker import check_env

    from beexp.errors import BeexpError
    from beexp.sim.env import ExplorationEnv
    from beexp.sim.plain import PlainExplorationEnv

    check_env(ExplorationEnv(map_rows=40, map_cols=40, layout="office", **MODERATE),
              skip_render_check=True)  # fmt: skip
    with pytest.raises(BeexpError, match="the plain env has the thesis' exact sensor"):
        PlainExplorationEnv(beam_dropout=0.1)
    with pytest.raises(BeexpError, match=r"beam_dropout=1.5: must lie in \[0, 1\]"):
        ExplorationEnv(beam_dropout=1.5)


def test_a_preset_names_its_settings_in_the_env_label_and_none_changes_nothing():
    from support.jobs import compose_job

    exact = compose_job("eval", "method=nearest_frontier")
    assert compose_job("eval", "method=nearest_frontier", "noise=none").run_id == exact.run_id
    preset = compose_job("eval", "method=nearest_frontier", "noise=moderate")
    spelled = compose_job("eval", "method=nearest_frontier",
                          *(f"env.{k}={v}" for k, v in MODERATE.items()))  # fmt: skip
    assert preset.run_id == spelled.run_id != exact.run_id
    assert (
        preset.env_label
        == spelled.env_label
        == (
            "default[beam_dropout=0.02,lost_returns=0.01,range_noise_m=0.02,"
            "range_noise_per_m=0.01,spurious_returns=0.005]"
        )
    )
    assert exact.env_label == "default"


def test_a_noisy_episode_misclassifies_known_cells():
    from beexp.sim.env import ExplorationEnv

    env = ExplorationEnv(scorers=["nearest"], **MODERATE)
    play(env, 3)
    accuracy = env.map_accuracy()
    assert accuracy["misclassified"] > 0.0 and accuracy["false_occupied"] > 0.0
    assert accuracy["correct_coverage"] <= env._state.coverage


@pytest.mark.parametrize(
    "settings",
    [{}, {"layout": "random"}, MODERATE, {"odometry_noise_m": 0.05, "odometry_noise_rad": 0.05}],
    ids=["exact", "exact-generated", "noisy", "drifting"],
)
def test_every_decision_records_the_map_accuracy_after_it(settings):
    """A decision's ``misclassified`` and ``unsafe_free`` are the belief's accuracy after it;
    with the exact sensor at the true pose they are recorded as 0 without the computation,
    which gives 0 at every decision too."""
    from beexp.sim.env import ExplorationEnv

    env = ExplorationEnv(scorers=["nearest", "behavioral:0.2"], max_steps=200, **settings)
    recorded = []
    for seed in (3, 4):
        env.reset(seed=seed)
        done, k = False, 0
        while not done:
            _, _, terminated, truncated, info = env.step(k % 2)
            done, k = terminated or truncated, k + 1
            decision, accuracy = info["decision"], env.map_accuracy()
            assert decision.misclassified == accuracy["misclassified"]
            assert decision.unsafe_free == accuracy["unsafe_free"]
            recorded.append(decision.misclassified)
    assert (max(recorded) > 0.0) == bool(settings.keys() - {"layout"})
