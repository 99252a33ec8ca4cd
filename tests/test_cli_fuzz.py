"""``beexp eval`` under random command lines: every config group (valid and invalid choices),
every env setting of :class:`beexp.sim.settings.EnvConfig` and the top-level keys, with values
of every type (ints, floats with nan/inf/1e308, strings, booleans, lists, empty, null).

Whatever the command line, ``beexp eval`` exits 0 or 2, never shows a traceback, says an exit
2 in exactly one line ``beexp: error: …``, leaves no temporary file in the store, and when it
exits 0 its stderr holds ``beexp: warning: …`` lines at most and every float it stored is
finite, or NaN (a null) only in a column the store's schema
declares nullable (:mod:`beexp.experiment.schema`: the utility of a choice without one, a
time to coverage never reached, ...).

Runs go through :func:`beexp.cli.main` in this process, on a 40 × 40 map with a budget of 10
motion steps and one episode unless the example says otherwise. Sizes and budgets (map sides,
beams, steps, episodes) are drawn small, so that a valid example runs in about a second; the
inputs that still fail in modules other engineers are changing are kept out of the strategy
and listed as strict xfail tests below (:data:`KNOWN_FAILURES`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beexp.cli import main
from beexp.experiment.config import builtin_config_dir
from beexp.experiment.schema import SCHEMAS
from beexp.sim.settings import EnvConfig

BASE = {
    "episodes": "1",
    "env.map_rows": "40",
    "env.map_cols": "40",
    "env.max_steps": "10",
    "env.max_steps_per_m2": "0",
    "progress": "false",
}
EXAMPLES = 150  # about 25 s on one core of the 2-core dev machine

# Settings that size the work of an episode: drawn as small numbers (a large valid one is
# a long run, not a bug).
SIZES = {
    "map_rows", "map_cols", "n_beams", "visibility_beams", "max_steps", "frame_stack",
    "observation_cells", "candidate_spacing_cells", "min_component_cells", "min_clearance_cells",
    "border_cells", "dbscan_min_samples",
}  # fmt: skip
LENGTHS = {
    "resolution_m", "sensor_range_m", "visibility_range_m", "window_m", "max_steps_per_m2",
    "cells_at_resolution_m", "start_clearance_m", "robot_radius_m", "inflation_radius_m",
    "motion_step_m", "dbscan_eps_cells", "map_sides_m",
}  # fmt: skip
# Reward weights: 1e308 makes a return of -inf (KNOWN_FAILURES), so they are drawn below it.
WEIGHTS = {"coverage_weight", "entropy_weight", "step_penalty", "failure_penalty"}
ENV_KEYS = [f.name for f in dataclasses.fields(EnvConfig)]


def _options(group: str) -> list[str]:
    return sorted(p.stem for p in (builtin_config_dir() / group).glob("*.yaml"))


SPECIAL_FLOATS = st.sampled_from(["nan", "inf", "-inf", "-0.0", "0.0"])
HUGE_FLOATS = st.sampled_from(["1e308", "-1e308", "1e-308", "2e308"])
NOT_NUMBERS = st.one_of(
    st.sampled_from(["true", "false", "True", "null", "", "''", "'1'", "???", "[]", "{}",
                     "[1,2]", "[a]", "[nan]", "[0.2,5.0]", "{a:1}", "${seed}", "${nope}",
                     "abc", "'a b'", "office", "file", "window", "none", "shannon"]),
    st.text("abcdefghijklmnopqrstuvwxyz_0123456789", min_size=1, max_size=8),
)  # fmt: skip


def _floats(low: float, high: float):
    return st.floats(low, high, allow_nan=False).map(repr)


def _small(key: str):
    """A value of any type whose magnitude keeps an episode short."""
    if key in SIZES:
        numbers = st.integers(-3, 45).map(str)
    elif key == "map_sides_m":
        numbers = st.lists(_floats(-1, 6), max_size=2).map(lambda v: f"[{','.join(v)}]")
    else:
        numbers = st.one_of(st.integers(-2, 5).map(str), _floats(-1.0, 5.0))
    return st.one_of(numbers, SPECIAL_FLOATS, NOT_NUMBERS)


def _any(key: str):
    if key in SIZES or key in LENGTHS:
        return _small(key)
    huge = st.sampled_from(["1e300", "-1e300", "1e-300"]) if key in WEIGHTS else HUGE_FLOATS
    return st.one_of(
        st.integers(-(2**70), 2**70).map(str),
        st.integers(-3, 100).map(str),
        _floats(-1e6, 1e6),
        SPECIAL_FLOATS,
        huge,
        NOT_NUMBERS,
        st.lists(st.one_of(_floats(-10, 10), SPECIAL_FLOATS), max_size=3).map(
            lambda v: f"[{','.join(v)}]"
        ),
    )


def _group(group: str, options: list[str]):
    invalid = st.sampled_from(["nope", "nan", "1", "", "[a]", "null", "true"])
    return st.tuples(st.just(group), st.one_of(st.sampled_from(options), invalid))


TOP_LEVEL = {
    "episodes": st.one_of(st.integers(-2, 2).map(str), SPECIAL_FLOATS, NOT_NUMBERS),
    "seed": st.one_of(
        st.integers(-(2**70), 2**70).map(str),
        st.integers(-2, 9).map(str),
        SPECIAL_FLOATS,
        HUGE_FLOATS,
        NOT_NUMBERS,
    ),  # fmt: skip
    "workers": st.one_of(
        st.integers(-2, 3).map(str), st.just("1000"), SPECIAL_FLOATS, NOT_NUMBERS
    ),  # fmt: skip
    # a checkpoint given to a heuristic warns (KNOWN_FAILURES): null only
    "checkpoint": st.just("null"),
    "progress": st.one_of(st.booleans().map(str), NOT_NUMBERS),
}
OVERRIDE = st.one_of(
    _group("method", _options("method")),
    _group("env", _options("env")),
    _group("ablation", _options("ablation")),
    _group("hydra/launcher", ["basic", "nope"]),
    st.sampled_from(ENV_KEYS).flatmap(lambda k: st.tuples(st.just(f"env.{k}"), _any(k))),
    st.sampled_from(sorted(TOP_LEVEL)).flatmap(lambda k: st.tuples(st.just(k), TOP_LEVEL[k])),
)


def beexp_eval(overrides: dict, root: Path) -> tuple[int, str]:
    """(exit status, stderr) of ``beexp eval`` with ``overrides`` in this process, in a
    fresh working folder; warnings a console would print count as stderr lines."""
    argv = ["eval", *(f"{k}={v}" for k, v in {**BASE, **overrides}.items())]
    argv.append(f"store.root={root}")
    err, out = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(root.parent)
    try:
        with (
            warnings.catch_warnings(record=True) as caught,
            contextlib.redirect_stderr(err),
            contextlib.redirect_stdout(out),
        ):
            warnings.simplefilter("default")
            try:
                status = main(argv)
            except SystemExit as exc:  # a job's error inside Hydra
                status = exc.code
    finally:
        os.chdir(cwd)
    shown = [
        f"{w.filename}:{w.lineno}: {w.category.__name__}: {w.message}"
        for w in caught
        if not issubclass(w.category, DeprecationWarning | PendingDeprecationWarning)
    ]
    return status, err.getvalue() + "".join(f"{line}\n" for line in shown)


def check_outcome(overrides: dict, root: Path) -> None:
    status, err = beexp_eval(overrides, root)
    assert "Traceback" not in err, (overrides, err)
    assert status in (0, 2), (overrides, status, err)
    if root.exists():
        assert not list(root.rglob("*.tmp")), (overrides, "a temporary file is left")
    if status == 2:
        lines = err.splitlines()
        assert len(lines) == 1, (overrides, err)
        assert lines[0].startswith("beexp: error: "), (overrides, err)
        return
    assert all(line.startswith("beexp: warning: ") for line in err.splitlines()), (overrides, err)
    for table, schema in SCHEMAS.items():
        folder = root / table
        if not folder.is_dir() or not any(folder.glob("*.parquet")):
            continue
        frame = pd.read_parquet(folder)
        for column in frame.columns:
            if not pd.api.types.is_float_dtype(frame[column]):
                continue
            values = frame[column].to_numpy(np.float64)
            nullable = schema.field(column).nullable
            bad = np.isinf(values) | (np.isnan(values) & (not nullable))
            assert not bad.any(), (overrides, table, column, values[bad][:5])


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(st.lists(OVERRIDE, max_size=3, unique_by=lambda kv: kv[0]).map(dict))
def test_eval_exits_0_or_2_with_one_line_and_finite_numbers(overrides):
    with tempfile.TemporaryDirectory() as folder:
        check_outcome(overrides, Path(folder) / "runs")


# Inputs the strategy leaves out: each fails today in a module another engineer is changing
# (named in the reason); a fix there turns the xfail into a pass, and then it joins the
# strategy.
KNOWN_FAILURES = {
    "sensor_range_m_1e308": (
        {"env.sensor_range_m": "1e308"},
        "OverflowError in sim/budget.py env_estimate (math.ceil of an infinite ray length)",
    ),
    "visibility_range_m_1e308": (
        {"env.visibility_range_m": "1e308"},
        "OverflowError in sim/budget.py env_estimate (math.ceil of an infinite ray length)",
    ),
    "resolution_m_1e-308": (
        {"env.resolution_m": "1e-308"},
        "OverflowError in sim/settings.py EnvConfig.beams (sensor_range_m / resolution_m = inf)",
    ),
    "cells_at_resolution_m_1e308": (
        {"env.cells_at_resolution_m": "1e308"},
        "OverflowError in sim/settings.py (round of an infinite cell count)",
    ),
    "inflation_radius_m_1e308": (
        {"env.inflation_radius_m": "1e308"},
        "OverflowError in sim/costmap.py Costmap.__init__ (math.ceil of an infinite weight)",
    ),
    "max_steps_per_m2_1e308": (
        {"env.max_steps_per_m2": "1e308"},
        "OverflowError in sim/settings.py EnvConfig.budget (math.ceil of an infinite budget)",
    ),
    "max_steps_per_m2_1e300": (
        {"env.max_steps_per_m2": "1e300"},
        "a budget beyond int64: traceback in sim/motion.py _drive (drive_steps)",
    ),
    "step_penalty_1e308": (
        {"env.step_penalty": "1e308"},
        "exit 0 with return = -inf stored and gymnasium's 'reward is an inf value' warning: "
        "sim/settings.py accepts a weight whose sum overflows",
    ),
    "step_penalty_-1e308": (
        {"env.step_penalty": "-1e308"},
        "exit 0 with return = inf stored and gymnasium's 'reward is an inf value' warning",
    ),
    "checkpoint_warning_then_error": (
        {"checkpoint": "x.pt", "env.fixed_map": "nope"},
        "two lines on an exit 2: experiment/jobs.py warn_unused_checkpoint prints its "
        "'beexp: warning: checkpoint=x.pt is ignored' line before the job's error",
    ),
}


@pytest.mark.parametrize(
    "overrides",
    [
        pytest.param(o, id=name, marks=pytest.mark.xfail(strict=True, reason=reason))
        for name, (o, reason) in KNOWN_FAILURES.items()
    ],
)
def test_known_failures_outside_the_cli(tmp_path, overrides):
    check_outcome(overrides, tmp_path / "runs")


def test_the_checks_see_a_non_finite_number(tmp_path, monkeypatch):
    """The float check of :func:`check_outcome` fails on an infinite stored value."""
    from beexp.experiment import runner

    real = runner.episode_tables

    def infinite(*args):
        row, *rest = real(*args)
        return ({**row, "path_m": math.inf}, *rest)

    monkeypatch.setattr(runner, "episode_tables", infinite)
    with pytest.raises(AssertionError, match="path_m"):
        check_outcome({}, tmp_path / "runs")
