"""The exploration env end to end: gymnasium contract, determinism, episode semantics, errors."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from PIL import Image

import beexp
from beexp.errors import BeexpError
from beexp.experiment.methods import available_methods, load_method
from beexp.experiment.rollout import make_env, run_episode
from beexp.sim.env import ExplorationEnv
from beexp.sim.perception.sensing import shannon_map_entropy
from beexp.sim.settings import ANALYSIS_ALPHAS


def run(env, seed, action=0):
    _, info = env.reset(seed=seed)
    infos, rewards, done = [info], [], False
    while not done:
        _, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
        infos.append(info)
        done = terminated or truncated
    return infos, rewards, terminated, truncated


@pytest.fixture(scope="module")
def alpha_episode():
    env = gym.make(beexp.ENV_ID, scorers=["behavioral:0.2"]).unwrapped
    return env, *run(env, seed=3)


def test_registered_and_passes_check_env():
    env = gym.make(beexp.ENV_ID)
    assert env.action_space == gym.spaces.Discrete(2)
    assert env.observation_space.shape == (6, 100, 100)
    assert env.observation_space.dtype == np.float32
    check_env(env.unwrapped, skip_render_check=False)


def test_check_env_for_random_layouts_and_every_scorer_kind():
    env = gym.make(
        beexp.ENV_ID,
        layout="random",
        render_mode="rgb_array",
        scorers=["shannon", "renyi:2", "nearest", "random", "behavioral:3"],
    )
    check_env(env.unwrapped)


def test_fixed_alpha_episode_explores_the_default_map(alpha_episode):
    env, infos, rewards, terminated, truncated = alpha_episode
    final = infos[-1]
    assert terminated and not truncated
    assert final["outcome"] == "success"
    assert final["coverage"] >= 0.95
    # Plausible effort on a 10 m x 10 m office: more than a straight sweep, far below max_steps.
    assert 50 <= final["steps"] <= 400
    assert 10 <= final["n_decisions"] <= final["steps"]
    assert final["path_m"] <= final["steps"] * env.config.motion_step_m + 1e-9
    assert final["path_m"] >= 0.5 * final["steps"] * env.config.resolution_m


def test_coverage_reward_is_eq_4_1(alpha_episode):
    env, infos, rewards, *_ = alpha_episode
    c = env.config
    for before, after, reward in zip(infos[:-1], infos[1:], rewards, strict=True):
        expected = c.coverage_weight * (after["coverage"] - before["coverage"])
        expected -= c.step_penalty * (after["steps"] - before["steps"])
        assert reward == pytest.approx(expected)


def test_shannon_reward_is_eq_4_2_and_map_entropy_is_tracked_exactly():
    env = ExplorationEnv(reward_mode="shannon", scorers=["behavioral:5.0"], max_steps=40)
    infos, rewards, terminated, truncated = run(env, seed=1)
    c = env.config
    assert truncated and not terminated
    for before, after, reward in zip(infos[:-1], infos[1:], rewards, strict=True):
        expected = c.entropy_weight * (before["map_entropy"] - after["map_entropy"])
        assert reward == pytest.approx(
            expected - c.step_penalty * (after["steps"] - before["steps"])
        )
    assert infos[-1]["map_entropy"] == pytest.approx(shannon_map_entropy(env._log_odds), rel=1e-9)
    assert infos[-1]["steps"] == 40 and infos[-1]["outcome"] == "truncated"


def test_coverage_is_the_known_share_of_the_observable_cells_after_every_scan():
    """The count kept from the cells each scan changed equals a count over the whole map."""
    env = ExplorationEnv(scorers=["behavioral:5.0"], max_steps=60)
    env._drive = env._drive_stepwise  # scans through _scan (the kernel equals it: test_motion)
    env.reset(seed=11)
    scan = env._scan
    counts = []

    def checked_scan():
        delta = scan()
        known = env._log_odds.reshape(-1)[env._world.observable]
        _, lo, hi = env._log_odds_thresholds
        kept = env._state.known_observable
        counts.append((kept, int(np.count_nonzero((known < lo) | (known > hi)))))
        return delta

    env._scan = checked_scan
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(0)
        done = terminated or truncated
    assert len(counts) == 60 and counts[-1][0] > 0
    assert all(kept == full for kept, full in counts)


def test_info_records_every_decision(alpha_episode):
    env, infos, *_ = alpha_episode
    steps = 0
    for info in infos[1:]:
        assert set(info["decision"].alpha_choices) == set(ANALYSIS_ALPHAS)
        assert info["decision"].alpha == 0.2 and info["decision"].scorer == "behavioral:0.2"
        # The chosen candidate is what BE(0.2) picks among the analysis choices.
        assert info["decision"].chosen == info["decision"].alpha_choices[0.2]
        assert len(info["decision"].step_coverage) == info["steps"] - steps
        steps = info["steps"]
        assert np.all(np.diff(info["decision"].step_coverage) >= 0)
        assert 0 <= info["coverage"] <= 1


def test_same_seed_same_episode_and_other_seed_differs():
    env = ExplorationEnv(scorers=["random"], layout="random", max_steps=60)
    a = run(env, seed=11)
    b = run(env, seed=11)
    c = run(env, seed=12)
    trace = lambda r: [(i["robot"], i["coverage"], i["steps"]) for i in r[0]]  # noqa: E731
    assert trace(a) == trace(b)
    assert trace(a) != trace(c)


def test_episode_seed_fixes_map_and_start_for_every_method():
    starts = set()
    for method in ("alpha_0.2", "random_frontier", "random_alpha"):
        env = make_env(load_method(method), layout="random").unwrapped
        env.reset(seed=5)
        starts.add((env._state.robot, env._world.occupied.tobytes()))
    assert len(starts) == 1


@pytest.mark.parametrize("settings", [{}, {"layout": "office", "map_rows": 120, "map_cols": 90}])
def test_a_clone_steps_like_the_original_and_leaves_it_alone(settings):
    """A clone taken mid-episode gives the same steps as the original for the same actions
    (observations, rewards, infos), and stepping the clone first does not change what the
    original then gives: the same as a fresh env taken through the same actions."""
    scorers = ["behavioral:0.2", "nearest", "random"]

    def play(env, actions):
        out = []
        for a in actions:
            obs, reward, terminated, truncated, info = env.step(int(a))
            out.append((obs.tobytes(), reward, terminated, truncated, info))
            if terminated or truncated:
                break
        return out

    rng = np.random.default_rng(1)
    prefix, rest = rng.integers(3, size=4), rng.integers(3, size=300)
    original, fresh = (
        ExplorationEnv(scorers=scorers, **settings),
        ExplorationEnv(scorers=scorers, **settings),
    )
    for env in (original, fresh):
        env.reset(seed=5)
        play(env, prefix)
    clone = original.clone()
    from_clone = play(clone, rest)
    assert len(from_clone) > 5 and from_clone[-1][2] | from_clone[-1][3]
    assert play(original, rest) == from_clone == play(fresh, rest)


def test_step_to_candidate_drives_where_the_scorer_would_and_checks_the_index():
    """Choosing the nearest frontier's candidate by index gives the nearest scorer's step
    (same reward, motion and next candidates); an index outside the candidates is refused."""
    by_scorer, by_index = (ExplorationEnv(scorers=["nearest"]) for _ in range(2))
    by_scorer.reset(seed=2)
    by_index.reset(seed=2)
    for _ in range(5):
        candidates, path_m = by_index.candidates, by_index._decision.path_m
        a = by_scorer.step(0)
        b = by_index.step_to_candidate(int(np.argmin(path_m)))
        assert (
            b[4]["decision"].chosen
            == a[4]["decision"].chosen
            == tuple(candidates[np.argmin(path_m)])
        )
        assert (a[1], a[4]["steps"], a[4]["path_m"]) == (b[1], b[4]["steps"], b[4]["path_m"])
        assert b[4]["decision"].scorer == "candidate" and np.isnan(b[4]["decision"].alpha)
        np.testing.assert_array_equal(by_scorer.candidates, by_index.candidates)
    with pytest.raises(BeexpError, match=r"candidate 99: allowed integers 0\.\."):
        by_index.step_to_candidate(99)


def test_a_length_power_ranks_the_gain_by_length_to_that_power():
    """behavioral:α/m^λ chooses the arg max of I(f) / max(length, cell)^λ of the same
    decision's gains: λ = 0 the largest gain, λ = 3 a near one; λ = 1 is the thesis' scorer."""
    thesis = run(ExplorationEnv(scorers=["behavioral:0.2"]), seed=5)[0]
    same = run(ExplorationEnv(scorers=["behavioral:0.2/m^1"]), seed=5)[0]
    assert [i["decision"].chosen for i in thesis[1:]] == [i["decision"].chosen for i in same[1:]]
    for power in (0.0, 3.0):
        env = ExplorationEnv(scorers=[f"behavioral:0.2/m^{power}"], analysis_alphas=[0.2])
        env.reset(seed=5)
        chosen, done = 0, False
        while not done:
            decision = env._decision
            utility = decision.gain[0] / np.maximum(decision.path_m, 0.1) ** power
            expected = tuple(decision.candidates[int(np.argmax(utility))])
            _, _, terminated, truncated, info = env.step(0)
            assert info["decision"].chosen == expected
            assert info["decision"].utility == pytest.approx(float(utility.max()), rel=1e-12)
            chosen += 1
            done = terminated or truncated
        assert chosen > 3
    assert env.action_space == gym.spaces.Discrete(1)


def test_train_and_eval_starts_are_disjoint_and_at_least_1_m_apart():
    """starts=train / starts=eval draw from two disjoint sets of the map's start cells, every
    train start at least 1 m (10 cells) from every eval start; starts=all is the default and
    leaves the run identity and the episodes as they were."""
    from beexp.sim.identity import identity_settings

    draws = {}
    for kind in ("train", "eval"):
        env = ExplorationEnv(scorers=["nearest"], starts=kind)
        draws[kind] = {env.reset(seed=seed)[1]["robot"] for seed in range(200)}
        assert all(env._world.reachable[cell] for cell in draws[kind])
    train = np.array(sorted(draws["train"]))
    held_out = np.array(sorted(draws["eval"]))
    assert len(train) > 100 and len(held_out) > 100
    gaps = np.hypot(*(train[:, None, :] - held_out[None, :, :]).transpose(2, 0, 1))
    assert gaps.min() >= 10  # cells of 0.1 m
    default, every = (
        ExplorationEnv(scorers=["nearest"]),
        ExplorationEnv(scorers=["nearest"], starts="all"),
    )
    assert default.reset(seed=3)[1]["robot"] == every.reset(seed=3)[1]["robot"]
    assert identity_settings({"starts": "all"}) == {}
    with pytest.raises(BeexpError, match="starts 'test': allowed all, train, eval"):
        ExplorationEnv(starts="test")


def test_observation_stacks_probability_and_robot_mask():
    env = ExplorationEnv(frame_stack=3)
    obs, info = env.reset(seed=0)
    assert np.array_equal(obs[0], obs[2]) and np.array_equal(obs[2], obs[4])
    robot = info["robot"]
    assert obs[5][robot] == 1.0 and obs[5].sum() <= 9
    assert obs[4][robot] < 0.35  # the robot stands on known-free space
    obs2, *_ = env.step(0)
    assert np.array_equal(obs2[:4], obs[2:])  # the stack shifts by one frame
    assert not np.array_equal(obs2[4], obs[4])


def test_render_shows_three_panels():
    env = ExplorationEnv(render_mode="rgb_array")
    env.reset(seed=0)
    env.step(0)
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    assert image.shape[1] > 3 * image.shape[0] * 0.95


def test_every_builtin_method_runs_through_the_same_loop():
    names = set(available_methods())
    assert {"alpha_0.2", "alpha_5.0", "shannon", "renyi", "random_alpha"} <= names
    for name in sorted(names):
        method = load_method(name)
        if method.policy == "model":
            continue  # needs a trained checkpoint
        env = make_env(method, max_steps=15)
        result = run_episode(env, method, seed=2)
        assert result.steps >= 1 and result.n_decisions == len(result.decisions)
        assert all(d.action < len(method.scorers) for d in result.decisions)


def test_shannon_method_equals_alpha_one():
    a = run_episode(make_env(load_method("shannon")), load_method("shannon"), seed=4)
    b = run_episode(make_env(load_method("alpha_1.0")), load_method("alpha_1.0"), seed=4)
    assert [d.chosen for d in a.decisions] == [d.chosen for d in b.decisions]


def test_start_option_and_its_validation():
    env = ExplorationEnv()
    env.reset(seed=0)
    cell = tuple(int(v) for v in env._world.starts[0])
    _, info = env.reset(seed=0, options={"start": cell})
    assert info["robot"] == cell
    with pytest.raises(BeexpError, match="start"):
        env.reset(seed=0, options={"start": (0, 0)})


def one_line(exc_info):
    message = str(exc_info.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize(
    "kwargs, named",
    [
        ({"scorers": ["behavioral:0"]}, "alpha=0"),
        ({"scorers": ["behavioral:-1"]}, "alpha=-1"),
        ({"analysis_alphas": [0.5, -2]}, "alpha=-2"),
        ({"n_beams": 0}, "n_beams=0"),
        ({"layout": "maze"}, "'maze'"),
        ({"reward_mode": "joy"}, "'joy'"),
        ({"p_free": 0.7}, "p_free=0.7"),
        ({"max_steps": 0}, "max_steps=0"),
        ({"clustering": "kmeans"}, "'kmeans'"),
        ({"bogus_setting": 1}, "bogus_setting"),
    ],
)
def test_bad_settings_raise_one_line_errors(kwargs, named):
    with pytest.raises(BeexpError) as exc_info:
        ExplorationEnv(**kwargs)
    assert named in one_line(exc_info)


def test_bad_map_files_raise_one_line_errors(tmp_path):
    black = tmp_path / "black.pgm"
    Image.fromarray(np.zeros((50, 50), np.uint8)).save(black)
    garbage = tmp_path / "garbage.png"
    garbage.write_bytes(b"not an image")
    no_image = tmp_path / "no_image.yaml"
    no_image.write_text(
        "image: missing.pgm\nresolution: 0.05\noccupied_thresh: 0.65\nfree_thresh: 0.2\n"
    )
    for path in (black, garbage, no_image, tmp_path / "absent.yaml"):
        with pytest.raises(BeexpError) as exc_info:
            ExplorationEnv(map_path=str(path))
        one_line(exc_info)


def test_ros_map_runs_as_an_env(tmp_path):
    grid = np.full((120, 120), 254, np.uint8)  # 6 m x 6 m at 0.05 m, one wall with a gap
    grid[:2, :] = grid[-2:, :] = grid[:, :2] = grid[:, -2:] = 0
    grid[60:62, :80] = 0
    Image.fromarray(grid).save(tmp_path / "room.pgm")
    (tmp_path / "room.yaml").write_text(
        "image: room.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    env = ExplorationEnv(map_path=str(tmp_path / "room.yaml"), scorers=["behavioral:0.2"])
    assert env.observation_space.shape[1:] == env.shape
    infos, _, terminated, _ = run(env, seed=0)
    assert terminated and infos[-1]["coverage"] >= 0.95


def test_demo_cli_end_to_end(tmp_path):
    out = tmp_path / "demo"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "beexp.cli",
            "demo",
            "--episodes",
            "1",
            "--methods",
            "alpha_0.2",
            "nearest_frontier",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "alpha_0.2" in done.stdout and "nearest_frontier" in done.stdout
    assert (out / "final_alpha_0.2.png").stat().st_size > 0
    bad = subprocess.run(
        [sys.executable, "-m", "beexp.cli", "demo", "--methods", "alpha_9"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1 and "alpha_9" in bad.stderr and "Traceback" not in bad.stderr


def write_map(path, occupied):
    Image.fromarray(np.where(occupied, 0, 254).astype(np.uint8)).save(path)
    return str(path)


def two_rooms(door: slice) -> np.ndarray:
    """40 x 40: two halves split by a wall at row 20 with an opening ``door``, and a walled-in
    3 x 3 free pocket (2-cell walls) in the top half that no ray can reach."""
    occupied = np.zeros((40, 40), bool)
    occupied[[0, -1], :] = occupied[:, [0, -1]] = True
    occupied[20, :] = True
    occupied[20, door] = False
    occupied[5:12, 5:12] = True
    occupied[7:10, 7:10] = False
    return occupied


def test_coverage_counts_the_observable_free_cells_not_a_sealed_pocket(tmp_path):
    env = ExplorationEnv(map_path=write_map(tmp_path / "m.png", two_rooms(slice(15, 25))))
    infos, *_ = run(env, seed=0)
    pocket = [(r + 1) * env.shape[1] + c + 1 for r in range(7, 10) for c in range(7, 10)]
    assert not set(pocket) & set(env._world.observable.tolist())  # +1: the loader's wall
    assert infos[-1]["outcome"] == "success" and infos[-1]["coverage"] == 1.0
    free = ~env._world.occupied
    known = (env._log_odds < env._log_odds_thresholds[1]) | (
        env._log_odds > env._log_odds_thresholds[2]
    )
    assert (known & free).sum() < free.sum()  # the pocket stays unknown: all-free coverage < 1


def test_an_incomplete_episode_pays_the_failure_penalty(tmp_path):
    """A 1-cell slit lets rays into the other half but not the robot: frontiers there are never
    reachable, so the episode terminates below success_coverage."""
    env = ExplorationEnv(map_path=write_map(tmp_path / "m.png", two_rooms(slice(19, 20))))
    infos, rewards, terminated, truncated = run(env, seed=0)
    before, after = infos[-2], infos[-1]
    assert terminated and not truncated and after["outcome"] == "incomplete"
    assert after["coverage"] < env.config.success_coverage
    c = env.config
    expected = c.coverage_weight * (after["coverage"] - before["coverage"])
    expected -= c.step_penalty * (after["steps"] - before["steps"]) + c.failure_penalty
    assert rewards[-1] == pytest.approx(expected)


def test_numba_cache_leaves_a_writable_install_alone_and_moves_a_read_only_one(tmp_path):
    from beexp._numba_cache import cache_dir

    assert cache_dir(tmp_path, {}) is None  # writable: numba's own in-tree cache
    read_only = {"XDG_CACHE_HOME": str(tmp_path / "cache")}
    assert cache_dir(tmp_path, read_only, writable=lambda p: False) == str(
        tmp_path / "cache" / "beexp" / "numba"
    )
    assert cache_dir(tmp_path, {**read_only, "NUMBA_CACHE_DIR": "/x"}, lambda p: False) is None
    home = cache_dir(tmp_path, {}, writable=lambda p: False)
    assert home.endswith("/.cache/beexp/numba")
