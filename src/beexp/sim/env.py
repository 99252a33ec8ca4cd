"""The exploration environment: one ``step`` is one frontier decision (thesis §4.1, §4.3).

See :class:`ExplorationEnv` for the spaces, rewards and episode end,
:class:`beexp.sim.settings.EnvConfig` for every setting and :mod:`beexp.sim.maps.world` for the
ground truth the metrics use.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections import deque
from functools import cached_property

import gymnasium as gym
import numpy as np

from beexp.errors import BeexpError
from beexp.sim.candidates.features import candidate_table, decision_features
from beexp.sim.candidates.frontiers import frontier_mask
from beexp.sim.decision import DecisionPipeline, PreparedDecision, choose
from beexp.sim.episode_state import EpisodeState
from beexp.sim.maps.source import MapSource
from beexp.sim.maps.world import World, update_known
from beexp.sim.navigation.distance import disk_offsets
from beexp.sim.navigation.motion import Driving
from beexp.sim.observation import env_spaces, make_observation
from beexp.sim.perception.belief import BeliefView, ChangeLog, percent_to_log_odds
from beexp.sim.perception.sensing import Lidar
from beexp.sim.records import DecisionRecord, DriveLog
from beexp.sim.scoring.information import InformationGain, analysis_rows, entropy_scorers
from beexp.sim.scoring.scorers import Scorer
from beexp.sim.settings import EnvConfig
from beexp.sim.uncertainty import Uncertainty

# Simulation semantics: bumped whenever the same settings would give other episodes (motion,
# sensing, planning or map rules). It is part of every run id, so results made under older
# semantics are never resumed into or mixed with new ones. 2: decisions end on arrival, exact
# motion steps, blocked paths re-planned, calibrated defaults (docs/calibration.md). 3: every
# decision makes progress (docs/simulation.md, "Decisions, motion and episode end").
SIMULATION_VERSION = 3


class ExplorationEnv(Driving, gym.Env):
    """Frontier exploration of an unknown occupancy grid with a learned risk attitude.

    A robot with a 360° LiDAR explores a 2-D grid. Each ``step(action)`` is one *decision*:
    the scorer chosen by ``action`` ranks the frontier candidates (behavioral-entropy
    information gain per metre for ``behavioral:α``, Eq. 4.6), A* plans to the best reachable
    one, and the robot moves in *motion steps* of ``motion_step_m`` of path, scanning after
    each, until it reaches the goal (§5.1); a path that becomes blocked is re-planned, and the
    decision ends early if its goal becomes unreachable or a re-planned path is blocked again
    before the robot advanced along it. A goal that a decision could not move the robot toward
    is no candidate of later decisions until the robot has moved (every decision makes
    progress: docs/simulation.md, "Motion").

    ## Action space
    ``Discrete(len(scorers))``: index into ``scorers``; by default ``Discrete(2)`` over
    α ∈ {0.2, 5.0} (thesis §4.2). With ``observation=candidates``: ``Discrete(candidate_rows)``,
    a row of the candidate table (below): the policy chooses the frontier itself.

    ## Observation space
    ``Box(0, 1, (2k, rows, cols), float32)``, k = ``frame_stack`` = 3: the last k decision
    frames, oldest first, each as (occupancy probability, robot mask), so channel 2i is the
    probability and 2i + 1 the robot mask of frame i (§4.4). The robot mask marks the cells
    within ``robot_radius_m`` of the robot. After ``reset`` the first frame fills the stack.
    With ``observation=window`` (any map size): ``Box(0, 1, (3k, n, n))``, n =
    ``observation_cells``, each frame (egocentric window, whole-map overview, robot on the
    overview) (:mod:`beexp.sim.observation`). With ``observation=candidates``:
    ``Box(0, inf, (candidate_rows, F + 5))``, the table of the decision's candidates, nearest
    first, one row of metric features each and a ``valid`` column
    (:func:`beexp.sim.candidates.features.candidate_table`).

    ## Rewards (per decision)
    | ``reward_mode`` | reward |
    | --- | --- |
    | ``coverage`` | ``coverage_weight · Δcoverage − step_penalty · Δsteps`` (Eq. 4.1) |
    | ``shannon`` | ``entropy_weight · (H_map before − after) − step_penalty · Δsteps`` (Eq. 4.2) |
    Both subtract ``failure_penalty`` when the episode terminates below ``success_coverage``.

    ## Episode end
    Terminated when no reachable frontier candidate is left (success if coverage ≥
    ``success_coverage``); truncated after ``max_steps`` motion steps (more on a large map
    when ``max_steps_per_m2`` > 0: :meth:`EnvConfig.budget`).

    ## Info
    | key | meaning |
    | --- | --- |
    | ``coverage`` | known share (0–1) of the free cells observable from reachable poses |
    | ``steps`` / ``n_decisions`` | motion / decision steps so far |
    | ``path_m`` | path driven so far, metres |
    | ``map_entropy`` | Shannon map entropy, nats (Eq. 3.7) |
    | ``robot`` | the robot's believed cell (row, col): its true cell unless the pose drifts |
    | ``collisions`` | motion steps the ground truth cut short (the robot was held back) |
    | ``pose_error_m`` | distance between the believed and the true position, metres |
    | ``outcome`` | ``running``, ``success``, ``incomplete`` (ended below success), ``truncated`` |
    | ``decision`` | (step only) the decision taken: :class:`beexp.sim.records.DecisionRecord` |
    | ``action_mask`` | (``candidates`` design) int8 per table row, 1 where it holds a candidate |
    | ``n_candidates`` | (reset only) reachable candidates at the first decision |
    | ``map``, ``map_digest`` | (reset only) the map's source and identity (:class:`World`) |
    | ``budget`` | (reset only) motion steps before truncation on this map |

    ## Arguments
    Every field of :class:`EnvConfig` as a keyword argument, plus ``render_mode``
    (``rgb_array``). ``reset(options={"start": (row, col)})`` sets the start cell.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, render_mode: str | None = None, **kwargs):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise BeexpError(f"render_mode {render_mode!r}: allowed None, 'rgb_array'")
        unknown = set(kwargs) - {f.name for f in dataclasses.fields(EnvConfig)}
        if unknown:
            raise BeexpError(
                f"unknown env setting(s) {sorted(unknown)}: see beexp.sim.settings.EnvConfig"
            )
        self.config = EnvConfig(**kwargs)
        self.render_mode = render_mode
        c = self.config
        self._maps = MapSource(c)
        self._uncertainty = Uncertainty(c)  # sensor noise, pose error (docs/noise.md)
        self.shape = self._maps.first_shape()
        self._observer = make_observation(c, self.shape, self.robot_footprint)
        self.action_space, self.observation_space = env_spaces(c, self._observer)
        self._table = self._table_order = None  # the candidate table of the next decision
        self._observes = True  # False: a lookahead's clone (clone(observe=False))
        self._world: World | None = None
        self._decision: PreparedDecision | None = None
        self._done = True

    # ----------------------------------------------------------------- construction helpers
    @cached_property
    def _lidar(self) -> Lidar:
        c = self.config
        cells = self.shape[0] * self.shape[1]
        return Lidar(c.beams(c.n_beams), c.sensor_range_m / c.resolution_m, c.sensor, cells)

    @cached_property
    def _gain(self) -> InformationGain:
        return InformationGain.of(self.config, self._lidar.trie, self.shape)

    @cached_property
    def _pipeline(self) -> DecisionPipeline:
        return DecisionPipeline(self.config, self.shape, self._gain)

    @cached_property
    def _entropy_scorers(self) -> tuple[Scorer, ...]:
        return entropy_scorers(self.config)

    @cached_property
    def _analysis_rows(self) -> tuple[tuple[float, ...], list[int]]:
        return analysis_rows(self._entropy_scorers, self.config.analysis_alphas)

    @cached_property
    def robot_footprint(self) -> np.ndarray:
        """(k, 2) offsets within the robot radius: the robot mask of the observation
        (:func:`draw_robot_mask`), and the cells whose occupied belief makes a cell impassable
        (Eq. 3.14: distance <= radius)."""
        offsets = disk_offsets(self.config.robot_radius_m / self.config.resolution_m)
        return offsets[:, :2].astype(np.int64)

    @cached_property
    def _occupied_log_odds(self) -> float:
        return percent_to_log_odds(self.config.obs_tol)

    @cached_property
    def _log_odds_thresholds(self) -> tuple[float, float, float]:
        c = self.config
        return tuple(percent_to_log_odds(v) for v in (c.free_tol, c.unknown_lo, c.unknown_hi))

    def _make_world(self) -> World:
        shape = self._maps.shape(self.np_random, self.shape)  # drawn first (map_sides_m)
        if shape != self.shape:
            self._resize(shape)
        return self._maps.world(self.np_random, self.shape, self._lidar)

    def _resize(self, shape: tuple[int, int]) -> None:
        """Make the per-shape parts for maps of ``shape`` (``map_sides_m``): the LiDAR's and
        the information gain's scratch grids, the search workspace and the observer. The
        observation space stays: the designs map_sides_m allows have one size on any map."""
        self.shape = shape
        for part in ("_lidar", "_gain", "_pipeline"):
            self.__dict__.pop(part, None)
        self._observer = make_observation(self.config, shape, self.robot_footprint)

    @property
    def map_source(self) -> str:
        """Where the episodes' maps come from (:attr:`beexp.sim.maps.source.MapSource.name`)."""
        return self._maps.name

    # ------------------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._uncertainty.reset(seed, self.np_random)
        self._world = world = self._make_world()
        robot = self._maps.start(world, self.np_random, (options or {}).get("start"))
        self._log_odds = np.zeros(self.shape, np.float64)
        self._changes = ChangeLog()  # the cells each scan changed, this episode
        self._belief = BeliefView(self._log_odds, self.config.thresholds, self._changes)
        self._pipeline.start(self._changes)
        self._known = np.zeros(self._log_odds.size, np.bool_)  # outside the unknown band
        self._state = state = EpisodeState(
            robot=robot,
            budget=self.config.budget(len(world.observable)),
            path=np.array([robot], np.int64),
            map_entropy=self._log_odds.size * math.log(2.0),
        )
        state.map_entropy += self._scan()
        state.coverage = self._compute_coverage()
        self._done = False
        self._prepare_decision()
        frame = self._frame()
        self._frames = deque([frame] * self.config.frame_stack, maxlen=self.config.frame_stack)
        return self._observation(), self._info(start_info=True)

    def step(self, action):
        if self._done:
            raise BeexpError("step() called after the episode ended: call reset() first")
        if not (isinstance(action, (int, np.integer)) and 0 <= action < self.action_space.n):
            raise BeexpError(f"action {action!r}: allowed integers 0..{self.action_space.n - 1}")
        if self.config.observation == "candidates":
            return self._step_to_row(int(action))
        scorer = self.config.scorers[int(action)]
        decision = self._decision
        pick, utility = choose(
            scorer,
            decision,
            self._entropy_scorers,
            lambda: self._euclidean_m(decision.candidates),
            self.np_random,
            self.config.resolution_m,
        )
        return self._decide(
            pick, utility, scorer=str(scorer), alpha=scorer.alpha, action=int(action)
        )

    @property
    def candidates(self) -> np.ndarray:
        """The reachable frontier candidates of the next decision, (n, 2) int64 cells:
        :meth:`step_to_candidate` ``(i)`` drives to row i."""
        return self._decision.candidates

    def step_to_candidate(self, index):
        """One decision toward candidate ``index`` of :attr:`candidates`, chosen by the caller
        (a lookahead, a policy that picks frontiers) instead of a scorer: the motion, reward and
        info of :meth:`step`, with ``scorer`` ``"candidate"``, ``alpha`` and ``utility`` NaN
        and ``action`` the index."""
        if self._done:
            raise BeexpError("step_to_candidate() called after the episode ended: call reset()")
        n = len(self._decision.candidates)
        if not (isinstance(index, (int, np.integer)) and 0 <= index < n):
            raise BeexpError(f"candidate {index!r}: allowed integers 0..{n - 1}")
        return self._decide(
            int(index), math.nan, scorer="candidate", alpha=math.nan, action=int(index)
        )

    def _step_to_row(self, row: int):
        """``step`` of the ``candidates`` design: drive to the candidate of table row ``row``;
        a row without one (``info["action_mask"]`` 0) drives to row 0, the nearest."""
        if not self._observes and row == 0:  # row 0 without the table: the nearest
            order = np.argsort(self._decision.path_m, kind="stable")[:1]
        else:
            order = self._candidate_table()[1]
        valid = row < len(order)
        pick = int(order[row if valid else 0]) if len(order) else None
        return self._decide(
            pick, math.nan, scorer="candidate", alpha=math.nan, action=row, action_valid=valid
        )

    def decision_features(self) -> tuple[np.ndarray, np.ndarray]:
        """(candidate table, context) of the next decision, for a policy that chooses among
        :attr:`candidates` (:mod:`beexp.sim.candidates.features`): (n, F) float32 rows in the
        order of :attr:`candidates`, columns ``candidate_feature_names(analysis_alphas)``,
        and the (4,) context."""
        state = self._state
        return decision_features(self._decision, self._classes(), state.robot, state.coverage,
                                 state.steps, state.budget, self.config,
                                 self._analysis_rows)  # fmt: skip

    def _decide(self, pick: int | None, utility: float, **chosen_by):
        """Drive to candidate ``pick`` of the prepared decision (None: there is none) and
        prepare the next; the step's (observation, reward, terminated, truncated, info), the
        info's ``decision`` a :class:`DecisionRecord` with ``chosen_by`` (scorer, alpha,
        action[, action_valid])."""
        c, state = self.config, self._state
        decision = self._decision
        coverage_before, entropy_before = state.coverage, state.map_entropy
        steps_before, path_m_before = state.steps, state.path_m
        state.decisions += 1
        log = DriveLog()
        goal_reached = False
        if pick is not None:
            goal = decision.candidates[pick]
            state.goal = (int(goal[0]), int(goal[1]))
            state.path = decision.path_to(pick)
            goal_reached = self._drive(state.path, log)
            state.collisions += log.collisions
            if not goal_reached and state.path_m == path_m_before:
                self._pipeline.failed_goals.add(state.goal, state.robot)
        self._prepare_decision()
        terminated = len(self._decision.candidates) == 0 or pick is None
        truncated = not terminated and state.steps >= state.budget
        self._done = terminated or truncated
        reward = c.reward(
            state.coverage - coverage_before,
            entropy_before - state.map_entropy,
            state.steps - steps_before,
            terminated and state.coverage < c.success_coverage,
        )
        self._frames.append(self._frame())
        info = self._info()
        chosen = (None, None) if pick is None else state.goal
        exact = not self._uncertainty.enabled  # the belief is exactly right: nothing to count
        accuracy = {"misclassified": 0.0, "unsafe_free": 0.0} if exact else self.map_accuracy()
        info["decision"] = DecisionRecord.of(
            log, step=state.steps, coverage=state.coverage, map_entropy=state.map_entropy,
            n_candidates=len(decision.candidates), chosen_row=chosen[0], chosen_col=chosen[1],
            utility=utility, reward=float(reward), goal_reached=goal_reached,
            misclassified=accuracy["misclassified"], unsafe_free=accuracy["unsafe_free"],
            alpha_choices=decision.alpha_choices, **chosen_by,
        )  # fmt: skip
        info["outcome"] = self._outcome(terminated, truncated)
        return self._observation(), float(reward), terminated, truncated, info

    def clone(self, observe: bool = True) -> ExplorationEnv:
        """A copy of the env in its current state that steps on independently of it, for a
        lookahead (trying each candidate of a decision and finishing the episode): a clone and
        the original give the same steps for the same actions (tests/test_env.py). Shared: the
        ground truth, the config, the LiDAR (its scratch is rewritten before it is read, in
        one process at a time). Copied: all an episode changes (belief, costmap, frontiers,
        kept gains, change log, generators, pose error). ``observe=False``: a ``candidates``
        design clone whose steps return an empty observation and build no candidate table,
        for a lookahead that finishes episodes with row 0 (the nearest) and reads nothing.
        """
        shared = (self.config, self._maps, self._world, self._lidar)
        twin = copy.deepcopy(self, {id(part): part for part in shared})
        twin._observes = observe
        return twin

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from beexp.sim.render import render_panels

        mask = frontier_mask(*self._classes(), self.config.frontier)
        state = self._state
        return render_panels(self._world.occupied, self._belief.probability, mask, state.robot,
                             state.path, state.goal)  # fmt: skip

    # ------------------------------------------------------------------------- internals
    def _classes(self):
        """(free, unknown, occupied) of the current belief (read-only grids, Eq. 3.5)."""
        belief = self._belief.refresh()
        return belief.free, belief.unknown, belief.occupied

    def _prepare_decision(self) -> None:
        """Candidates, reachability, path lengths and utilities for the next decision."""
        self._table = self._table_order = None
        self._decision = self._pipeline.prepare(
            self._classes(), self._log_odds, self._state.robot, self._analysis_rows
        )

    # The scan of a motion step; beexp.sim.plain swaps in its plain twin.
    def _scan(self) -> float:
        """Scan at the robot and fuse it; returns the map-entropy change (nats). Keeps the
        count of known observable cells, for the coverage, from the cells the scan changed."""
        if self._uncertainty.enabled:  # measured at the true pose, fused at the believed one
            delta = self._uncertainty.scan(
                self._lidar, self._world.occupied, self._log_odds, self._state.robot
            )
        else:
            delta = self._lidar.scan(self._world.occupied, self._log_odds, *self._state.robot)
        self._changes.append(self._lidar.changed)
        _, lo, hi = self._log_odds_thresholds
        self._state.known_observable += update_known(
            self._log_odds.reshape(-1),
            self._lidar.changed,
            self._known,
            self._world.observable_mask,
            lo,
            hi,
        )
        return delta

    def _euclidean_m(self, cells: np.ndarray) -> np.ndarray:
        """Straight-line distance (m) from the robot to each of ``cells`` (n, 2)."""
        return np.hypot(*(cells - np.array(self._state.robot)).T) * self.config.resolution_m

    def map_accuracy(self) -> dict:
        """The belief against the ground truth (:meth:`beexp.sim.maps.world.World.map_accuracy`):
        unsafe_free, false_occupied, misclassified, correct_coverage."""
        return self._world.map_accuracy(self._log_odds, *self._log_odds_thresholds[1:])

    def _compute_coverage(self) -> float:
        observable = len(self._world.observable)
        return self._state.known_observable / observable if observable else 1.0

    def _frame(self) -> np.ndarray:
        return self._observer.frame(self._belief.probability, self._state.robot)

    def _observation(self) -> np.ndarray:
        if self.config.observation == "candidates":
            if not self._observes:
                return np.zeros((0, 0), np.float32)
            return self._candidate_table()[0]
        return np.concatenate(self._frames, axis=0)

    def _candidate_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(table, candidate index of each valid row) of the next decision, the
        ``candidates`` design's observation (:func:`candidate_table`), built once a decision."""
        if self._table is None:
            features, context = self.decision_features()
            self._table, self._table_order = candidate_table(
                features, context, self._decision.path_m, self.config.candidate_rows
            )
        return self._table, self._table_order

    def action_mask(self) -> np.ndarray:
        """int8 (candidate_rows,): 1 on the table's candidate rows (``candidates`` design)."""
        return self._candidate_table()[0][:, -1].astype(np.int8)

    def _outcome(self, terminated: bool, truncated: bool) -> str:
        if terminated:
            reached = self._state.coverage >= self.config.success_coverage
            return "success" if reached else "incomplete"
        return "truncated" if truncated else "running"

    def _info(self, start_info: bool = False) -> dict:
        state = self._state
        info = {
            "coverage": state.coverage,
            "steps": state.steps,
            "n_decisions": state.decisions,
            "path_m": state.path_m,
            "map_entropy": state.map_entropy,
            "robot": state.robot,
            "collisions": state.collisions,
            "pose_error_m": self._uncertainty.pose.position_m,
        }
        if self.config.observation == "candidates" and self._observes:
            info["action_mask"] = self.action_mask()
        if start_info:
            info["n_candidates"] = len(self._decision.candidates)
            info["outcome"] = "running"
            info["map"] = self._world.name
            info["map_digest"] = self._world.digest
            info["budget"] = state.budget
        return info
