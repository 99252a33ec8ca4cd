"""The checks every env setting passes before anything is built (docs/eval.md, "Validation
before anything runs"): its type (:func:`check_type`) and its physical range (:data:`RANGES`,
:func:`check_range`), so that every count derived from the settings (cells, ray lengths, radii,
budgets, returns) stays finite and the memory estimate refuses what would not fit."""

from __future__ import annotations

import math
import numbers
import os
import types
import typing

import numpy as np

from beexp.errors import BeexpError
from beexp.sim.scoring.scorers import Scorer

# Lengths in metres: 1 km is beyond any indoor
# LiDAR range and any robot; cells from 1 mm (below a LiDAR's accuracy) to 10 m.
MAX_LENGTH_M = 1000.0
RESOLUTION_RANGE_M = (1e-3, 10.0)
# A weight or penalty of at most 10^9 keeps a return finite: 10^9 × (coverage 1 + the map's
# entropy in nats + 10^7 steps + 1 failure) is far below the float maximum 1.8e308.
MAX_WEIGHT = 1e9
MAX_STEPS = 10**7  # the most motion steps of a budget, far beyond any map's need (the thesis' 500)
RETURN_FINITE = " (so that a return stays finite)"
# setting: (low, high, low included, unit and meaning); high is included.
RANGES = {
    "resolution_m": (*RESOLUTION_RANGE_M, True, " m"),
    "cells_at_resolution_m": (*RESOLUTION_RANGE_M, True, " m, or null"),
    "layout_cell_m": (*RESOLUTION_RANGE_M, True, " m, or null"),
    "sensor_range_m": (0.0, MAX_LENGTH_M, False, " m"),
    "visibility_range_m": (0.0, MAX_LENGTH_M, False, " m"),
    "robot_radius_m": (0.0, MAX_LENGTH_M, True, " m"),
    "inflation_radius_m": (0.0, MAX_LENGTH_M, True, " m"),
    "motion_step_m": (0.0, MAX_LENGTH_M, False, " m"),
    "window_m": (0.0, MAX_LENGTH_M, False, " m"),
    "start_clearance_m": (0.0, MAX_LENGTH_M, True, " m"),
    "coverage_weight": (-MAX_WEIGHT, MAX_WEIGHT, True, RETURN_FINITE),
    "entropy_weight": (-MAX_WEIGHT, MAX_WEIGHT, True, RETURN_FINITE),
    "step_penalty": (-MAX_WEIGHT, MAX_WEIGHT, True, RETURN_FINITE),
    "failure_penalty": (-MAX_WEIGHT, MAX_WEIGHT, True, RETURN_FINITE),
    "w_inflation": (0.0, MAX_WEIGHT, True, ""),
    "w_unknown": (0.0, MAX_WEIGHT, True, ""),
    "w_unit": (0.0, MAX_WEIGHT, False, ""),
    "max_steps": (1, MAX_STEPS, True, " motion steps"),
    "max_steps_per_m2": (0.0, float(MAX_STEPS), True, " motion steps per m² (0: max_steps only)"),
    "range_noise_m": (0.0, MAX_LENGTH_M, True, " m"),
    "range_noise_per_m": (0.0, 1.0, True, " (σ per metre of range)"),
    "beam_dropout": (0.0, 1.0, True, " (a probability)"),
    "spurious_returns": (0.0, 1.0, True, " (a probability)"),
    "lost_returns": (0.0, 1.0, True, " (a probability)"),
    "odometry_noise_m": (0.0, MAX_LENGTH_M, True, " m (σ after 1 m driven)"),
    "odometry_noise_rad": (0.0, math.pi, True, " rad (σ after 1 m driven)"),
    "pose_error_max_m": (0.0, MAX_LENGTH_M, True, " m (0: unbounded)"),
    "pose_error_max_rad": (0.0, math.pi, True, " rad (0: unbounded)"),
}


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _is_integer(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)


_CHECKS = {
    int: (_is_integer, "an integer"),
    float: (_is_number, "a number"),
    bool: (lambda v: isinstance(v, bool | np.bool_), "true or false"),
    str: (lambda v: isinstance(v, str), "a string"),
    tuple: (lambda v: isinstance(v, tuple | list), "a list"),
}
# What the items of the list settings must be.
_ITEMS = {
    "scorers": (lambda v: isinstance(v, str | Scorer), "scorer names such as 'behavioral:0.2'"),
    "analysis_alphas": (lambda v: _is_number(v) and math.isfinite(v), "finite numbers"),
    "map_sides_m": (lambda v: _is_number(v) and math.isfinite(v), "finite numbers (metres)"),
}


def check_type(name: str, value, annotation) -> None:
    """Refuse (one line) a setting whose value is not of its ``annotation`` (the resolved type
    of its field): an int setting takes integers (not bools, not 10.5), a float setting
    numbers, a bool setting bools, a str setting strings (``map_path`` also a path),
    ``X | None`` also None."""
    optional = typing.get_origin(annotation) in (typing.Union, types.UnionType)
    if optional:
        if value is None:
            return
        annotation = next(a for a in typing.get_args(annotation) if a is not type(None))
    check, what = _CHECKS[annotation]
    if name == "map_path" and isinstance(value, os.PathLike):
        return
    if not check(value):
        if optional:
            what += " or null"
        raise BeexpError(f"{name}={value!r}: must be {what}, not {type(value).__name__}")
    if annotation is int and not -(2**63) <= value < 2**63:  # the kernels' int64
        shown = f"{str(value)[:12]}…" if len(str(value)) > 20 else value
        raise BeexpError(f"{name}={shown}: must be an integer in [-2^63, 2^63)")
    if name in _ITEMS:
        check, what = _ITEMS[name]
        for item in value:
            if not check(item):
                raise BeexpError(
                    f"{name}={list(value)!r}: the items must be {what}: {item!r} is not"
                )


def shown(bound: float) -> str:
    """A range's bound as a person writes it: 0.001, 1000, 1e9, 1e7."""
    return f"{bound:g}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


def check_range(name: str, value, low, high, low_included: bool, unit: str) -> None:
    """Refuse (one line) a setting outside its range of :data:`RANGES` (None passes: null)."""
    if value is None or (low <= value <= high and (low_included or value > low)):
        return
    interval = f"{'[' if low_included else '('}{shown(low)}, {shown(high)}]"
    raise BeexpError(f"{name}={value}: must lie in {interval}{unit}")


def check_map_sides(sides: tuple, generated: bool, layouts: tuple, observation: str,
                    resolution_m: float) -> None:  # fmt: skip
    """Refuse a ``map_sides_m`` list (not empty) that cannot size the maps: maps that are not
    ``generated`` (one of ``layouts`` without a map file), the thesis' map-shaped
    observation, a side past the length limit or under 40 cells at ``resolution_m``."""
    if not generated:
        raise BeexpError(
            f"map_sides_m={list(sides)} sizes generated maps: needs layout "
            f"{', '.join(layouts)} and no map_path"
        )
    if observation == "full":
        raise BeexpError(
            f"map_sides_m={list(sides)} with observation=full: the thesis "
            "frame has the map's shape; use observation=window, candidates or none"
        )
    for side in sides:
        if side > MAX_LENGTH_M:
            raise BeexpError(
                f"map_sides_m={list(sides)}: each side must lie in "
                f"(0, {shown(MAX_LENGTH_M)}] m, not {side}"
            )
        if round(side / resolution_m) < 40:
            raise BeexpError(
                f"map_sides_m: {side} m is {round(side / resolution_m)} cells at "
                f"{resolution_m} m; each side must be >= 40 cells"
            )


def check_layout_shape(config) -> None:
    """A synthetic layout of an :class:`beexp.sim.settings.EnvConfig` is drawn with at least
    40 of its cells a side (its ``layout_shape`` of the smallest map the settings can draw)."""
    if config.map_path is not None or config.layout == "file":
        return
    sides = [round(s / config.resolution_m) for s in config.map_sides_m]
    rows, cols = (min(sides), min(sides)) if sides else (config.map_rows, config.map_cols)
    drawn = config.layout_shape((rows, cols))
    if min(drawn) < 40:
        raise BeexpError(
            f"layout_cell_m={config.layout_cell_m}: a {rows} x {cols} map at "
            f"{config.resolution_m} m is {drawn[0]} x {drawn[1]} layout cells, and a layout "
            "needs >= 40 a side: use a larger map, or layout_cell_m=null (the map's cells)"
        )
