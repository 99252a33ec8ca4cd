"""Every setting of the exploration env (:class:`EnvConfig`), validated once, and the fixed
sets the analysis shares with it (analysis α, coverage thresholds)."""

from __future__ import annotations

import dataclasses
import math
import numbers
import typing
from dataclasses import dataclass
from functools import cached_property

from beexp.errors import BeexpError
from beexp.sim import budget, maps
from beexp.sim.candidates.frontiers import FrontierConfig
from beexp.sim.navigation.costmap import PlannerConfig
from beexp.sim.observation import OBSERVATIONS
from beexp.sim.perception.belief import Thresholds
from beexp.sim.perception.sensing import SensorModel
from beexp.sim.scoring.entropy import BEHAVIORAL, ENTROPY_KINDS, SHANNON, check_entropy
from beexp.sim.scoring.scorers import Scorer
from beexp.sim.setting_checks import (
    MAX_STEPS,
    RANGES,
    check_layout_shape,
    check_map_sides,
    check_range,
    check_type,
)
from beexp.sim.uncertainty import UNCERTAINTY_SETTINGS

LAYOUTS = ("fixed", *maps.LAYOUTS, "random", "file")
GENERATED_LAYOUTS = (*maps.LAYOUTS, "random")  # a new map per episode seed
REWARD_MODES = ("coverage", "shannon")
ANALYSIS_ALPHAS = (0.2, 0.5, 0.8, 1.0, 2.0, 3.0, 5.0)  # the α set of thesis Fig. 4.2
COVERAGE_THRESHOLDS = (0.5, 0.9, 0.95, 0.98)  # time-to-coverage marks of Fig. 5.3


def coverage_column(threshold: float) -> str:
    """The stored column of the time to ``threshold`` coverage: ``t95`` for 0.95."""
    return f"t{round(100 * threshold)}"


COVERAGE_COLUMNS = tuple(coverage_column(k) for k in COVERAGE_THRESHOLDS)
# Settings added after simulation version 2, each with the value that keeps the behaviour from
# before it existed. A run's identity leaves such a setting out while it holds that value
# (beexp.sim.identity), so the run ids and results made before it stay valid.
# cells_at_resolution_m is also neutral when it equals resolution_m (the cells as given: its
# default 0.1 on a 0.1 m map), and layout_cell_m wherever no layout is drawn in other cells
# than the map's (scales_layout), so only synthetic maps at a finer resolution see its default.
NEUTRAL_SETTINGS = {
    "observation": "full",
    "window_m": 10.0,
    "observation_cells": 100,
    "candidate_rows": 64,
    "max_steps_per_m2": 0.0,
    "cells_at_resolution_m": None,
    "layout_cell_m": None,
    "map_sides_m": (),
    "starts": "all",
    **dict.fromkeys(UNCERTAINTY_SETTINGS, 0.0),
}
# Table rows of the candidates design (the 30 m floor has ~40 candidates a decision).
MAX_CANDIDATE_ROWS = 10_000
START_SETS = ("all", "train", "eval")  # beexp.sim.maps.world.start_split


@dataclass
class EnvConfig:
    """Every setting of :class:`ExplorationEnv` (each is a keyword argument of the env).

    Settings of a stage (sensor model, thresholds, frontiers, planner) take their defaults
    from that stage's own config class, so each default is written once.

    World:
        layout: ``fixed`` (one office map for every episode, Fig. 5.1: ``fixed_map``),
            ``office``, ``classroom`` or ``random`` (office or classroom): a new synthetic map
            per episode seed; ``file``: the map at ``map_path``.
        fixed_map: the map of ``layout=fixed``: ``open`` (thin walls, no furniture) or
            ``furnished`` (:func:`beexp.sim.maps.fixed_office`).
        map_path: a ROS ``map_server`` YAML or a PNG/PGM image; overrides ``layout``.
        map_rows, map_cols: size of synthetic maps in cells.
        map_sides_m: when not empty, generated maps are square with a side (metres) drawn
            uniformly from this list for each episode seed, before the map itself (so a
            policy sees maps of several sizes; needs a generated layout and an
            observation of one size on any map, ``window`` or ``none``); empty (the
            default): every map is map_rows × map_cols.
        resolution_m: cell size in metres (loaded maps are resampled to it).
        layout_cell_m: the cell size, in metres, that the synthetic layouts (generated and
            fixed) are drawn at where the map's cells are finer, their walls, doors and rooms
            counted in those cells; the map is that layout scaled to its cells (each of its
            cells the layout's cell under it, :func:`beexp.sim.maps.resample.scaled_to`).
            0.1 (the default: the thesis' map, whose doors are 0.8–1.2 m) keeps the layouts'
            doors and rooms as wide at finer resolutions; None, or a map at this resolution
            or coarser, draws them in the map's own cells.
        start_clearance_m: starts are drawn among reachable cells at least this far from
            any obstacle (falls back to any reachable cell).
        starts: which of those starts an episode draws from: ``all`` (the default), or one
            of two disjoint sets at least 1 m apart, ``train`` and ``eval``
            (:func:`beexp.sim.maps.world.start_split`: a checkerboard of 2 m tiles, the cells
            at least 0.5 m inside a tile), so that an evaluation on a fixed map starts where
            training never did.
    Sensing (Eq. 3.2–3.4):
        n_beams, sensor_range_m: the LiDAR.
        p_occ, p_free, log_odds_min, log_odds_max: inverse sensor model and clamp.
        free_tol, unknown_lo, unknown_hi, obs_tol: belief classes in percent (§4.3.1).
        range_noise_m, range_noise_per_m, beam_dropout, spurious_returns, lost_returns: the
            LiDAR's noise; odometry_noise_m, odometry_noise_rad, pose_error_max_m,
            pose_error_max_rad: the pose's drift (docs/noise.md, all 0: the thesis' robot).
    Frontiers (§4.3.1): strict_frontiers, min_clearance_cells, min_component_cells,
        border_cells, clustering, dbscan_eps_cells, dbscan_min_samples, candidates,
        candidate_spacing_cells (see :class:`beexp.sim.candidates.frontiers.FrontierConfig`).
    Resolution: cells_at_resolution_m (r = 0.1 m, the default: the settings counted in
        cells — the five ``*_cells`` frontier settings — mean lengths of cells × r metres,
        the thesis' values on its 0.1 m map, and are converted to the map's cells; the beam
        counts n_beams and visibility_beams grow by r / resolution_m (never shrink) so that
        neighbouring beams stay as many cells apart at range: the same map at another
        resolution is then explored alike, :meth:`EnvConfig.map_cells`. At r = resolution_m
        nothing changes. None: cells of the map at any resolution).
    Information (§4.3.2): visibility_beams, visibility_range_m.
    Planning (Eq. 3.14): robot_radius_m, inflation_radius_m, w_inflation, w_unknown, w_unit,
        plan_through_unknown (see :class:`beexp.sim.navigation.costmap.PlannerConfig`).
    Motion: motion_step_m (path per motion step, exactly, interpolated along the planned path;
        the last step of a decision the rest; a scan after each), stop_at_seen_goal (also end
        a decision as soon as its goal stops being a frontier; default False: a decision ends
        on arrival, §5.1, or when its goal becomes unreachable), max_steps (motion steps
        before truncation), max_steps_per_m2 (when > 0 the budget grows with the map: at
        least this many steps per m² of observable area, :attr:`EnvConfig.budget`; 0: always
        max_steps).
    Reward (Eq. 4.1–4.2): reward_mode (``coverage`` or ``shannon``), coverage_weight λ_C
        (per unit coverage), entropy_weight λ_S (per nat), step_penalty λ_L (per motion
        step), failure_penalty (subtracted when the episode terminates below
        success_coverage), success_coverage.
    Decisions: scorers (one per action, e.g. ``behavioral:0.2``, ``shannon``, ``renyi:2``,
        ``nearest``, ``random``), analysis_alphas (α whose choice is recorded each decision,
        Fig. 4.2), frame_stack (k of §4.4).
    Observation (:mod:`beexp.sim.observation`): observation (``full``: the thesis' whole-map
        frame; ``window``: an egocentric window plus a whole-map overview, any map size),
        window_m (the window's side in metres), observation_cells (the window design's grid
        side in cells); ``candidates``: the table of the decision's frontier candidates, the
        action a row of it, candidate_rows its rows (1–10,000; the nearest by path when there
        are more candidates, :mod:`beexp.sim.candidates.features`).

    Validation (one-line BeexpError): every setting against its annotation (an int setting
    takes integers, not 10.5 or True; a float setting numbers, not "2.0"), finite numbers,
    each setting's range, every entropy finite on the log-odds clamp
    (:func:`beexp.sim.scoring.entropy.check_entropy`), and the memory the env would need
    (:meth:`memory_estimate`) against ``BEEXP_MAX_MEMORY_GB`` (:mod:`beexp.sim.budget`).

    The physical ranges (:data:`RANGES`, docs/eval.md), so that no derived count overflows:
    resolution_m and cells_at_resolution_m in [0.001, 10] m; sensor_range_m,
    visibility_range_m, motion_step_m, window_m in (0, 1000] m; robot_radius_m,
    inflation_radius_m, start_clearance_m in [0, 1000] m, each side of map_sides_m in
    (0, 1000] m; the reward weights coverage_weight, entropy_weight, step_penalty,
    failure_penalty in [-1e9, 1e9] (a return stays finite over any budget); w_inflation,
    w_unknown in [0, 1e9], w_unit in (0, 1e9]; max_steps in [1, 10^7]; max_steps_per_m2 in
    [0, 10^7], with the budget (:meth:`budget`) at most 10^7 steps: on the largest
    generated map here, on a map file when its env resets.
    """

    layout: str = "fixed"
    fixed_map: str = "open"
    map_path: str | None = None
    map_rows: int = 100
    map_cols: int = 100
    resolution_m: float = 0.1
    start_clearance_m: float = 0.3
    n_beams: int = 360
    sensor_range_m: float = 2.0
    range_noise_m: float = 0.0
    range_noise_per_m: float = 0.0
    beam_dropout: float = 0.0
    spurious_returns: float = 0.0
    lost_returns: float = 0.0
    odometry_noise_m: float = 0.0
    odometry_noise_rad: float = 0.0
    pose_error_max_m: float = 0.0
    pose_error_max_rad: float = 0.0
    p_occ: float = SensorModel.p_occ
    p_free: float = SensorModel.p_free
    log_odds_min: float = SensorModel.log_odds_min
    log_odds_max: float = SensorModel.log_odds_max
    free_tol: float = Thresholds.free_tol
    unknown_lo: float = Thresholds.unknown_lo
    unknown_hi: float = Thresholds.unknown_hi
    obs_tol: float = Thresholds.obs_tol
    strict_frontiers: bool = FrontierConfig.strict
    min_clearance_cells: int = FrontierConfig.min_clearance_cells
    min_component_cells: int = FrontierConfig.min_component_cells
    border_cells: int = FrontierConfig.border_cells
    clustering: str = FrontierConfig.clustering
    dbscan_eps_cells: float = FrontierConfig.dbscan_eps_cells
    dbscan_min_samples: int = FrontierConfig.dbscan_min_samples
    candidates: str = FrontierConfig.candidates
    candidate_spacing_cells: int = FrontierConfig.candidate_spacing_cells
    visibility_beams: int = 360
    visibility_range_m: float = 2.0
    robot_radius_m: float = PlannerConfig.robot_radius_m
    inflation_radius_m: float = PlannerConfig.inflation_radius_m
    w_inflation: float = PlannerConfig.w_inflation
    w_unknown: float = PlannerConfig.w_unknown
    w_unit: float = PlannerConfig.w_unit
    plan_through_unknown: bool = PlannerConfig.plan_through_unknown
    motion_step_m: float = 0.58
    stop_at_seen_goal: bool = False
    max_steps: int = 500
    reward_mode: str = "coverage"
    coverage_weight: float = 2150.0
    entropy_weight: float = 0.3
    step_penalty: float = 10.0
    failure_penalty: float = 50.0
    success_coverage: float = 0.95
    scorers: tuple = ("behavioral:0.2", "behavioral:5.0")
    analysis_alphas: tuple = ANALYSIS_ALPHAS
    frame_stack: int = 3
    observation: str = NEUTRAL_SETTINGS["observation"]
    window_m: float = NEUTRAL_SETTINGS["window_m"]
    observation_cells: int = NEUTRAL_SETTINGS["observation_cells"]
    candidate_rows: int = NEUTRAL_SETTINGS["candidate_rows"]
    max_steps_per_m2: float = NEUTRAL_SETTINGS["max_steps_per_m2"]
    cells_at_resolution_m: float | None = 0.1
    layout_cell_m: float | None = 0.1
    map_sides_m: tuple = NEUTRAL_SETTINGS["map_sides_m"]
    starts: str = NEUTRAL_SETTINGS["starts"]

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            check_type(f.name, value, _annotations()[f.name])
            if isinstance(value, numbers.Real) and not math.isfinite(value):
                raise BeexpError(f"{f.name}={value}: must be a finite number")
        self.scorers = tuple(Scorer.parse(s) for s in self.scorers)
        self.analysis_alphas = tuple(float(a) for a in self.analysis_alphas)
        if self.map_path is None and self.layout not in LAYOUTS:
            raise BeexpError(f"layout {self.layout!r}: allowed {', '.join(LAYOUTS)}")
        if self.map_path is None and self.layout == "file":
            raise BeexpError(
                "layout 'file' needs map_path=PATH: a ROS map_server YAML or a PNG/PGM image"
            )
        if self.fixed_map not in maps.FIXED_OFFICES:
            raise BeexpError(
                f"fixed_map {self.fixed_map!r}: allowed {', '.join(maps.FIXED_OFFICES)}"
            )
        if self.reward_mode not in REWARD_MODES:
            raise BeexpError(f"reward_mode {self.reward_mode!r}: allowed {', '.join(REWARD_MODES)}")
        if self.starts not in START_SETS:
            raise BeexpError(f"starts {self.starts!r}: allowed {', '.join(START_SETS)}")
        if self.observation not in OBSERVATIONS:
            raise BeexpError(f"observation {self.observation!r}: allowed {', '.join(OBSERVATIONS)}")
        if not 1 <= self.candidate_rows <= MAX_CANDIDATE_ROWS:
            raise BeexpError(
                f"candidate_rows={self.candidate_rows}: must lie in [1, {MAX_CANDIDATE_ROWS}]"
            )
        if self.observation_cells < 40:
            raise BeexpError(f"observation_cells={self.observation_cells}: must be >= 40")
        if self.cells_at_resolution_m is not None and not self.cells_at_resolution_m > 0:
            raise BeexpError(
                f"cells_at_resolution_m={self.cells_at_resolution_m}: must be > 0, or null "
                "(cells are the map's cells)"
            )
        for name, limits in RANGES.items():
            check_range(name, getattr(self, name), *limits)
        if not self.scorers:
            raise BeexpError("scorers is empty: give at least one, e.g. ['behavioral:0.2']")
        for a in self.analysis_alphas:
            Scorer(BEHAVIORAL, a)  # validates α > 0
        at_least_one = ("n_beams", "visibility_beams", "frame_stack")
        for name in at_least_one:
            if getattr(self, name) < 1:
                raise BeexpError(f"{name}={getattr(self, name)}: must be >= 1")
        if min(self.map_rows, self.map_cols) < 40:
            raise BeexpError(f"map size {self.map_rows}x{self.map_cols}: each side must be >= 40")
        self.map_sides_m = tuple(float(side) for side in self.map_sides_m)
        if self.map_sides_m:
            generated = self.map_path is None and self.layout in GENERATED_LAYOUTS
            check_map_sides(self.map_sides_m, generated, GENERATED_LAYOUTS, self.observation,
                            self.resolution_m)  # fmt: skip
        if not 0 < self.success_coverage <= 1:
            raise BeexpError(f"success_coverage={self.success_coverage}: must lie in (0, 1]")
        if self.motion_step_m < self.resolution_m * math.sqrt(2):
            raise BeexpError(
                f"motion_step_m={self.motion_step_m}: must be >= one diagonal cell "
                f"({self.resolution_m * math.sqrt(2):.3f} m)"
            )
        self._check_largest_budget()
        # Build the parts once so that every part validates its own fields now.
        _ = self.sensor, self.thresholds, self.frontier, self.planner
        self._check_entropies()
        budget.check(*self.memory_estimate())
        check_layout_shape(self)

    def _check_entropies(self) -> None:
        """Every entropy the env evaluates (the map's Shannon entropy, the scorers', the
        analysis α) must be finite at every log odds of this clamp (a scorer alone is
        checked at the default clamp)."""
        clamp = (self.log_odds_min, self.log_odds_max)
        entropies = [(SHANNON, None)]
        entropies += [(s.kind, s.param) for s in self.scorers if s.kind in ENTROPY_KINDS]
        entropies += [(BEHAVIORAL, a) for a in self.analysis_alphas]
        for kind, param in dict.fromkeys(entropies):
            check_entropy(kind, param, *clamp)

    def _check_largest_budget(self) -> None:
        """The budget on the largest generated map (every cell observable) must stay within
        :data:`MAX_STEPS`; a map file's is checked when its env resets (:meth:`budget`)."""
        if self.map_path is not None or not self.max_steps_per_m2 > 0:
            return
        rows, cols = self.largest_generated_shape()
        steps = self._budget_steps(rows * cols)
        if steps > MAX_STEPS:
            where = f"a {rows} x {cols} map ({{:.4g}} m² if all of it is observable)"
            raise BeexpError(self._budget_error(rows * cols, steps, where))

    def largest_generated_shape(self) -> tuple[int, int]:
        """The largest map :meth:`map_shape` can draw (every side of map_sides_m)."""
        if not self.map_sides_m:
            return (self.map_rows, self.map_cols)
        side = max(round(s / self.resolution_m) for s in self.map_sides_m)
        return (side, side)

    def memory_estimate(self) -> tuple[dict, str, str]:
        """(bytes by part, what, what lowers it): the arguments of :func:`beexp.sim.budget.check`
        for these settings (:func:`beexp.sim.budget.config_estimate`)."""
        return budget.config_estimate(self)

    def _part(self, cls, **renamed):
        """A part's config from the flat settings (its fields, some under other names here)."""
        return cls(
            **{f.name: getattr(self, renamed.get(f.name, f.name)) for f in dataclasses.fields(cls)}
        )

    @cached_property
    def sensor(self) -> SensorModel:
        return self._part(SensorModel)

    @cached_property
    def thresholds(self) -> Thresholds:
        return self._part(Thresholds)

    @cached_property
    def frontier(self) -> FrontierConfig:
        part = self._part(FrontierConfig, strict="strict_frontiers")
        if self.cells_at_resolution_m is None:
            return part
        lengths = ("min_clearance_cells", "min_component_cells", "border_cells")
        return dataclasses.replace(
            part,
            **{name: round(self.map_cells(getattr(part, name))) for name in lengths},
            dbscan_eps_cells=self.map_cells(part.dbscan_eps_cells),
            candidate_spacing_cells=max(1, round(self.map_cells(part.candidate_spacing_cells))),
        )

    def layout_shape(self, shape: tuple[int, int]) -> tuple[int, int]:
        """The shape a synthetic layout of a ``shape`` map is drawn at: ``shape`` in cells of
        layout_cell_m (rounded) where that is coarser than the map's cells
        (:func:`scales_layout`), else ``shape`` itself."""
        if not scales_layout(vars(self)):
            return tuple(shape)
        ratio = round(self.resolution_m / self.layout_cell_m, 9)
        return tuple(max(1, round(side * ratio)) for side in shape)

    def map_cells(self, cells: float) -> float:
        """A setting counted in cells, in cells of this map: ``cells`` itself, or the same
        length, cells × cells_at_resolution_m / resolution_m, when that is set."""
        if self.cells_at_resolution_m is None:
            return cells
        # the ratio rounded first: 0.1 / 0.025 is 4.000000000000001 in floats
        return cells * round(self.cells_at_resolution_m / self.resolution_m, 9)

    def beams(self, count: int) -> int:
        """A beam count (n_beams, visibility_beams) on this map: ``count``, or more at a finer
        resolution than cells_at_resolution_m (the same spacing in cells at range)."""
        return max(count, math.ceil(self.map_cells(count)))

    @cached_property
    def planner(self) -> PlannerConfig:
        return self._part(PlannerConfig)

    def map_shape(self, rng=None) -> tuple[int, int]:
        """The shape of the next generated map: map_rows × map_cols, or a square side drawn
        from map_sides_m with ``rng`` (one draw) when that list is not empty."""
        if not self.map_sides_m:
            return (self.map_rows, self.map_cols)
        side = self.map_sides_m[int(rng.integers(len(self.map_sides_m)))]
        cells = round(side / self.resolution_m)
        return (cells, cells)

    def budget(self, observable_cells: int) -> int:
        """Motion steps before truncation on a map with ``observable_cells`` observable cells:
        ``max_steps``, or more on a large map when ``max_steps_per_m2`` > 0. A budget above
        :data:`MAX_STEPS` is refused (one-line BeexpError, on a map file's first reset)."""
        steps = self._budget_steps(observable_cells)
        if steps > MAX_STEPS:
            where = "this map ({:.4g} m² observable)"
            raise BeexpError(self._budget_error(observable_cells, steps, where))
        return steps

    def reward(self, coverage_gain: float, entropy_drop: float, steps: int, failed: bool) -> float:
        """A decision's reward (Eq. 4.1 with ``reward_mode`` ``coverage``, Eq. 4.2 with
        ``shannon``) from its coverage gain, map-entropy drop (nats) and motion steps, less
        ``failure_penalty`` when the episode terminated below ``success_coverage``."""
        if self.reward_mode == "coverage":
            reward = self.coverage_weight * coverage_gain
        else:
            reward = self.entropy_weight * entropy_drop
        reward -= self.step_penalty * steps
        return reward - self.failure_penalty if failed else reward

    def _budget_steps(self, observable_cells: int) -> int:
        area_m2 = observable_cells * self.resolution_m**2
        # rounded first, so that float noise (0.1² = 0.010000000000000002) adds no step
        return max(self.max_steps, math.ceil(round(self.max_steps_per_m2 * area_m2, 6)))

    def _budget_error(self, cells: int, steps: int, where: str) -> str:
        """The line for a budget above MAX_STEPS; ``where`` names the map, {} its area."""
        area_m2 = cells * self.resolution_m**2
        return (
            f"max_steps_per_m2={self.max_steps_per_m2}: a budget of {steps} motion steps on "
            f"{where.format(area_m2)}, above {MAX_STEPS} (10^7): need max_steps_per_m2 <= "
            f"{MAX_STEPS / area_m2:.4g} on it"
        )

    def to_dict(self) -> dict:
        """Plain values (scorers as strings), e.g. for run metadata."""
        out = dataclasses.asdict(self)
        out["scorers"] = [str(s) for s in self.scorers]
        out["analysis_alphas"] = list(self.analysis_alphas)
        return out


_ANNOTATIONS: dict = {}


def _annotations() -> dict:
    """EnvConfig's field annotations, resolved once."""
    if not _ANNOTATIONS:
        _ANNOTATIONS.update(typing.get_type_hints(EnvConfig))
    return _ANNOTATIONS


def scales_layout(env) -> bool:
    """Whether the settings ``env`` (by name; the defaults where absent) draw a synthetic
    layout in other cells than the map's: no map file, and a layout_cell_m coarser than the
    map's resolution."""
    cell = env.get("layout_cell_m", EnvConfig.layout_cell_m)
    synthetic = env.get("map_path") is None and env.get("layout", EnvConfig.layout) != "file"
    resolution = env.get("resolution_m", EnvConfig.resolution_m)
    return synthetic and cell is not None and resolution < cell
