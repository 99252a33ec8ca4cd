"""Decisions and motion steps (thesis §3.5, §5.1): exact steps, arrival, re-planning, old rule.

Every test checks the env against an independent computation: path lengths from the traced
path, the frontier test on the final belief, ground-truth reachability of every scan pose.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from beexp.sim.candidates.frontiers import is_frontier_cell
from beexp.sim.env import ExplorationEnv
from beexp.sim.navigation.costmap import costmap
from beexp.sim.navigation.motion import DriveHost, advance
from beexp.sim.navigation.planning import arc_lengths, astar, path_length_cells
from beexp.sim.records import DriveLog


def record_scans(env):
    """Wrap ``env._scan`` so every scan pose is recorded (the robot's motion-step cells); the
    env drives with the stepwise loop, which scans through ``_scan`` (the drive kernel equals
    it: test_the_drive_kernel_equals_the_stepwise_loop)."""
    env._drive = env._drive_stepwise
    poses = []
    scan = env._scan

    def recording_scan():
        poses.append(env._state.robot)
        return scan()

    env._scan = recording_scan
    return poses


def drive_episode(env, seed, action=0):
    """Step through an episode; per decision: info, the planned path, path/steps before."""
    env.reset(seed=seed)
    out, done = [], False
    while not done:
        decision = env._decision
        steps0, path0 = env._state.steps, env._state.path_m
        _, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        planned = None
        if info["decision"].chosen is not None:
            pick = np.flatnonzero((decision.candidates == info["decision"].chosen).all(axis=1))[0]
            planned = decision.path_to(int(pick))
        out.append(dict(info=info, planned=planned, steps0=steps0, path0=path0))
    return out


@pytest.mark.parametrize(
    "settings, steps_per_call",
    [
        ({}, None),
        ({"stop_at_seen_goal": True}, None),
        ({"layout": "office", "map_rows": 80, "map_cols": 80, "max_steps": 400}, None),
        ({"layout": "office", "map_rows": 80, "map_cols": 80, "max_steps": 400}, 2),
    ],
)
def test_the_drive_kernel_equals_the_stepwise_loop(settings, steps_per_call):
    """drive_steps runs _drive_stepwise's motion steps: the same episodes bit for bit, through
    re-plans, the old seen-goal rule, the budget and (steps_per_call) calls cut short."""
    fused = ExplorationEnv(scorers=["behavioral:0.2", "nearest", "random"], **settings)
    stepwise = ExplorationEnv(scorers=["behavioral:0.2", "nearest", "random"], **settings)
    stepwise._drive = stepwise._drive_stepwise
    if steps_per_call:
        nodes = len(fused._lidar.trie.d_row)
        fused._drive_buffers = (
            np.empty(steps_per_call),
            np.empty(steps_per_call),
            np.empty(steps_per_call * nodes, np.int64),
        )
    rng = np.random.default_rng(0)
    replans = 0
    for seed in range(3):
        observations = fused.reset(seed=seed)[0], stepwise.reset(seed=seed)[0]
        np.testing.assert_array_equal(*observations)
        done = False
        while not done:
            action = int(rng.integers(3))
            a, b = fused.step(action), stepwise.step(action)
            np.testing.assert_array_equal(a[0], b[0])
            assert a[1:] == b[1:]  # reward, terminated, truncated, info
            np.testing.assert_array_equal(fused._log_odds, stepwise._log_odds)
            assert fused._state.known_observable == stepwise._state.known_observable
            replans += a[4]["decision"].replans
            done = a[2] or a[3]
    assert replans > 0 or not settings  # the maps with rooms make the robot re-plan


@pytest.mark.parametrize("step_m", [0.58, 0.5, 0.3])
def test_a_motion_step_advances_exactly_motion_step_m_of_path(step_m):
    env = ExplorationEnv(scorers=["behavioral:0.2"], motion_step_m=step_m)
    for d in drive_episode(env, seed=4):
        info = d["info"]
        if d["planned"] is None or info["decision"].replans:
            continue
        driven = info["path_m"] - d["path0"]
        steps = info["steps"] - d["steps0"]
        if info["decision"].goal_reached:
            # the whole planned path, in full steps of step_m and a last one of the rest
            assert driven == pytest.approx(path_length_cells(d["planned"]) * 0.1, abs=1e-9)
            assert steps == math.ceil(driven / step_m - 1e-9)
        else:  # cut by max_steps: every step a full one
            assert driven == pytest.approx(steps * step_m, abs=1e-9)


def test_decisions_end_on_arrival_and_scans_stand_on_reachable_cells():
    env = ExplorationEnv(scorers=["behavioral:5.0"])
    poses = record_scans(env)
    rows = drive_episode(env, seed=7)
    assert rows[-1]["info"]["outcome"] == "success"
    arrived = 0
    for r in rows[:-1]:  # the last decision finds no candidate
        info = r["info"]
        if info["decision"].goal_reached:
            arrived += 1
            assert info["robot"] == info["decision"].chosen
        else:  # the only other ending: an obstacle seen near the goal made it unreachable
            assert info["decision"].replans >= 1 and info["robot"] != info["decision"].chosen
            # passable cells only ever become impassable, so it is still unreachable now
            free, unknown, occupied = env._classes()
            cost = costmap(occupied, free, unknown, 0.1, env.config.planner)
            assert not math.isfinite(astar(cost, info["robot"], info["decision"].chosen)[0])
    assert arrived >= 0.9 * (len(rows) - 1)
    reachable = env._world.reachable
    assert all(reachable[p] for p in poses)
    assert len(poses) == rows[-1]["info"]["steps"] + 1  # one scan per motion step + the first


def test_old_rule_ends_a_decision_when_its_goal_stops_being_a_frontier():
    env = ExplorationEnv(scorers=["behavioral:0.2"], stop_at_seen_goal=True)
    free_l, lo_l, hi_l = env._log_odds_thresholds
    env.reset(seed=5)
    early, done = 0, False
    while not done:
        _, _, terminated, truncated, info = env.step(0)
        done = terminated or truncated
        goal = info["decision"].chosen
        if (
            goal is not None
            and not info["decision"].goal_reached
            and not truncated
            and not info["decision"].replans
        ):
            early += 1
            assert not is_frontier_cell(env._log_odds, *goal, free_l, lo_l, hi_l)
    assert early > 0
    default = ExplorationEnv(scorers=["behavioral:0.2"])
    reference = drive_episode(default, seed=5)
    assert early and info["n_decisions"] > reference[-1]["info"]["n_decisions"]


@pytest.fixture
def hidden_wall_map(tmp_path):
    """40 x 40 office: a wall across row 12 (cols 1-29) that the start cannot see, a gap at
    cols 30-38. A plan from the bottom to the top crosses the wall's unknown cells."""
    occupied = np.zeros((40, 40), bool)
    occupied[[0, -1], :] = occupied[:, [0, -1]] = True
    occupied[12, :30] = True
    path = tmp_path / "hidden_wall.png"
    Image.fromarray(np.where(occupied, 0, 254).astype(np.uint8)).save(path)
    return str(path)


def test_a_path_blocked_mid_decision_is_replanned_to_the_same_goal(hidden_wall_map):
    env = ExplorationEnv(map_path=hidden_wall_map, scorers=["nearest"])
    poses = record_scans(env)
    env.reset(seed=0, options={"start": (36, 5)})
    goal = (4, 5)  # behind the wall, unknown: the planner may cross unknown cells (Eq. 3.14)
    free, unknown, occupied = env._classes()
    cost = costmap(occupied, free, unknown, 0.1, env.config.planner)
    length, path = astar(cost, env._state.robot, goal)
    assert math.isfinite(length) and any(tuple(c) == (12, 5) for c in path)  # through the wall
    log = DriveLog()
    arrived = env._drive(path, log)
    assert arrived and env._state.robot == goal and log.end == "arrived"
    assert len(log.replans_at_m) >= 1
    reachable = env._world.reachable
    assert all(reachable[p] for p in poses)
    # the detour passes the gap (cols 30-38): at least the octile distance via (12, 30)
    assert any(col >= 30 for _, col in poses)
    assert env._state.path_m >= (24 * 2**0.5 + 1 + 8 * 2**0.5 + 17) * 0.1 - 1e-9


def test_an_unreachable_goal_ends_the_decision(hidden_wall_map, tmp_path):
    occupied = np.asarray(Image.open(hidden_wall_map)) == 0
    occupied[12, :] = True  # the wall now closes the whole width
    closed = tmp_path / "closed.png"
    Image.fromarray(np.where(occupied, 0, 254).astype(np.uint8)).save(closed)
    env = ExplorationEnv(map_path=str(closed), scorers=["nearest"])
    env.reset(seed=0, options={"start": (36, 5)})
    free, unknown, occ = env._classes()
    cost = costmap(occ, free, unknown, 0.1, env.config.planner)
    _, path = astar(cost, env._state.robot, (4, 5))
    log = DriveLog()
    assert not env._drive(path, log)
    assert env._state.robot[0] > 12 and len(log.replans_at_m) >= 1 and log.end == "unreachable"


def test_a_replanned_path_blocked_before_the_robot_moved_ends_the_decision(diagonal_pocket_map):
    map_path, start = diagonal_pocket_map
    env = ExplorationEnv(map_path=map_path, resolution_m=0.05, scorers=["nearest"], max_steps=300)
    env.reset(seed=0, options={"start": start})
    _, _, terminated, truncated, info = env.step(0)
    # the first path is blocked at the start, re-planned once, the robot held back one step
    assert info["decision"].decision_end == "stalled" and info["decision"].replans == 1
    assert info["decision"].replans_at_m == [0.0] and info["path_m"] == 0.0
    assert info["robot"] == start and info["steps"] == 1 and not info["decision"].goal_reached
    goal = info["decision"].chosen
    assert not terminated and not truncated
    # the stalled goal is no candidate while the robot stands where it stalled
    assert goal not in map(tuple, env._decision.candidates.tolist())
    done, decisions = terminated or truncated, 1
    while not done:
        _, _, terminated, truncated, info = env.step(0)
        done, decisions = terminated or truncated, decisions + 1
        at_m = info["decision"].replans_at_m
        assert all(b > a for a, b in zip(at_m, at_m[1:], strict=False))  # progress between re-plans
    assert info["outcome"] != "truncated" and info["steps"] < 100
    assert info["path_m"] > 0 and info["coverage"] > 0.9


def test_the_drive_kernel_equals_the_stepwise_loop_where_a_replan_stalls(diagonal_pocket_map):
    map_path, start = diagonal_pocket_map
    kwargs = dict(map_path=map_path, resolution_m=0.05, scorers=["nearest", "behavioral:0.2"])
    fused, stepwise = ExplorationEnv(**kwargs), ExplorationEnv(**kwargs)
    stepwise._drive = stepwise._drive_stepwise
    ends = set()
    for env in (fused, stepwise):
        env.reset(seed=0, options={"start": start})
    done = False
    while not done:
        a, b = fused.step(0), stepwise.step(0)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:] == b[1:]  # reward, terminated, truncated, info (decision_end included)
        ends.add(a[4]["decision"].decision_end)
        done = a[2] or a[3]
    assert "stalled" in ends


def test_arc_lengths_are_the_path_length():
    path = np.array([[0, 0], [1, 1], [1, 2], [2, 3]])
    np.testing.assert_allclose(
        arc_lengths(path), [0, math.sqrt(2), math.sqrt(2) + 1, 1 + 2 * 2**0.5]
    )
    assert arc_lengths(path)[-1] == pytest.approx(path_length_cells(path))


def test_advance_stops_at_the_step_length_or_before_ground_truth_it_cannot_stand_on():
    path = np.array([[0, c] for c in range(8)], np.int64)  # straight, 1 cell per move
    arc = arc_lengths(path)
    standable = np.ones((1, 8), bool)
    # 2.4 cells from cell 0: passes cells 1 and 2, scans from 2 (nearer than 3).
    assert advance(path, arc, 0, 0.0, 2.4, standable, 0, 0) == (2, 2, 2.4)
    # 2.6 cells: scans from cell 3, the nearer one; the last step ends at the path's end.
    assert advance(path, arc, 0, 0.0, 2.6, standable, 0, 0) == (3, 2, 2.6)
    assert advance(path, arc, 5, 5.5, 4.0, standable, 0, 0) == (7, 7, 7.0)
    standable[0, 2] = False  # held back before cell 2: stops at cell 1, arc position 1
    assert advance(path, arc, 0, 0.0, 2.4, standable, 0, 0) == (1, 2, 1.0)
    # a pose error of one cell (believed = true - 1 column): path cell 1 is the true cell 2
    assert advance(path, arc, 0, 0.0, 2.4, standable, 0, -1) == (0, 2, 0.0)
    assert advance(path, arc, 0, 0.0, 2.4, standable, 1, 0) == (0, 2, 0.0)  # true row -1


@pytest.mark.parametrize("kind", ["nearest", "nearest_euclidean"])
def test_nearest_scorers_pick_the_closest_candidate(kind):
    """Checked against an independent distance: a planned path (A*) or a straight line."""
    env = ExplorationEnv(scorers=[kind], layout="office")
    env.reset(seed=3)
    for _ in range(4):
        decision = env._decision
        if len(decision.candidates) < 2:
            break
        free, unknown, occupied = env._classes()
        cost = costmap(occupied, free, unknown, 0.1, env.config.planner)
        if kind == "nearest":
            robot = env._state.robot
            dist = [path_length_cells(astar(cost, robot, tuple(c))[1]) for c in decision.candidates]
        else:
            dist = [math.dist(env._state.robot, tuple(c)) for c in decision.candidates]
        _, _, terminated, truncated, info = env.step(0)
        assert min(dist) == pytest.approx(
            dist[decision.candidates.tolist().index(list(info["decision"].chosen))]
        )
        if terminated or truncated:
            break


# ----------------------------------------------------------------- the blocked-path kernel
@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 25), st.floats(0.0, 0.3), st.integers(0, 3))
def test_path_blocked_kernel_equals_its_numpy_twin(seed, length, occupied_share, radius):
    """On random beliefs and random 8-connected paths (off-grid corners included), the numba
    kernel and the numpy twin agree: any path cell after the first, or a cut corner, within
    the footprint of a cell believed occupied."""
    from beexp.sim.navigation.blocking import path_blocked, path_blocked_plain
    from beexp.sim.navigation.distance import disk_offsets

    rng = np.random.default_rng(seed)
    log_odds = np.where(rng.random((12, 15)) < occupied_share, 3.0, -1.0)
    moves = np.array([(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)])
    path = [rng.integers(0, (12, 15))]
    for _ in range(length - 1):
        path.append(np.clip(path[-1] + moves[rng.integers(8)], 0, (11, 14)))
    path = np.array(path, np.int64)
    footprint = disk_offsets(float(radius))[:, :2].astype(np.int64)
    want = path_blocked_plain(path, log_odds, footprint, 2.0)
    assert path_blocked(path, log_odds, footprint, 2.0) == want


def test_both_envs_are_drive_hosts_whose_state_the_drive_advances():
    """The drive loop's host protocol holds for the env and its plain twin, and one decision's
    drive advances the episode state it names (steps, metres, the robot's cell)."""
    from beexp.sim.plain import PlainExplorationEnv

    for cls in (ExplorationEnv, PlainExplorationEnv):
        env = cls()
        env.reset(seed=4)
        assert isinstance(env, DriveHost)
        state = env._state
        before = (state.steps, state.path_m, state.robot)
        _, _, _, _, info = env.step(0)
        assert env._state is state and state.steps > before[0] and state.path_m > before[1]
        assert (info["steps"], info["path_m"], info["robot"]) == (state.steps, state.path_m,
                                                                   state.robot)  # fmt: skip
