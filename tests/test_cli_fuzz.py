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
beams, steps, episodes) are drawn small, so that a valid example runs in about a second;
lengths and weights are drawn small or huge (1e308, 1e-308: outside the settings' ranges,
:data:`beexp.sim.setting_checks.RANGES`). The inputs the fuzzing once found failing are kept as
regression tests below (:data:`FOUND`), each with its one line.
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
        side = st.one_of(_floats(-1, 6), HUGE_FLOATS)
        numbers = st.lists(side, max_size=2).map(lambda v: f"[{','.join(v)}]")
    else:  # a length: small, or huge (outside its range) or tiny
        numbers = st.one_of(st.integers(-2, 5).map(str), _floats(-1.0, 5.0), HUGE_FLOATS)
    return st.one_of(numbers, SPECIAL_FLOATS, NOT_NUMBERS)


def _any(key: str):
    if key in SIZES or key in LENGTHS:
        return _small(key)
    return st.one_of(
        st.integers(-(2**70), 2**70).map(str),
        st.integers(-3, 100).map(str),
        _floats(-1e6, 1e6),
        SPECIAL_FLOATS,
        HUGE_FLOATS,
        st.sampled_from(["1e300", "-1e300", "1e-300", "1e9", "-1e9", "1e10"]),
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
    # a checkpoint for a heuristic warns once the job validated, a missing one is refused
    "checkpoint": st.sampled_from(["null", "x.pt", "???"]),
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


# Inputs the fuzzing found failing (a traceback, a return of ±inf stored, a warning line
# before the error), each with the one line it ends in now (after ``beexp: error: ``).
RANGE = "must lie in (0, 1000] m"
WEIGHT = "must lie in [-1e9, 1e9] (so that a return stays finite)"
STEPS_PER_M2 = "must lie in [0, 1e7] motion steps per m² (0: max_steps only)"
FOUND = {
    "sensor_range_m_1e308": ({"env.sensor_range_m": "1e308"}, f"sensor_range_m=1e+308: {RANGE}"),
    "visibility_range_m_1e308": (
        {"env.visibility_range_m": "1e308"},
        f"visibility_range_m=1e+308: {RANGE}",
    ),
    "resolution_m_1e-308": (
        {"env.resolution_m": "1e-308"},
        "resolution_m=1e-308: must lie in [0.001, 10] m",
    ),
    "cells_at_resolution_m_1e308": (
        {"env.cells_at_resolution_m": "1e308"},
        "cells_at_resolution_m=1e+308: must lie in [0.001, 10] m, or null",
    ),
    "inflation_radius_m_1e308": (
        {"env.inflation_radius_m": "1e308"},
        "inflation_radius_m=1e+308: must lie in [0, 1000] m",
    ),
    "max_steps_per_m2_1e308": (
        {"env.max_steps_per_m2": "1e308"},
        f"max_steps_per_m2=1e+308: {STEPS_PER_M2}",
    ),
    "max_steps_per_m2_1e300": (
        {"env.max_steps_per_m2": "1e300"},
        f"max_steps_per_m2=1e+300: {STEPS_PER_M2}",
    ),
    "step_penalty_1e308": ({"env.step_penalty": "1e308"}, f"step_penalty=1e+308: {WEIGHT}"),
    "step_penalty_-1e308": ({"env.step_penalty": "-1e308"}, f"step_penalty=-1e+308: {WEIGHT}"),
    "coverage_weight_1e308": (
        {"env.coverage_weight": "1e308"},
        f"coverage_weight=1e+308: {WEIGHT}",
    ),
    "entropy_weight_-1e308": (
        {"env.entropy_weight": "-1e308"},
        f"entropy_weight=-1e+308: {WEIGHT}",
    ),
    "failure_penalty_1e308": (
        {"env.failure_penalty": "1e308"},
        f"failure_penalty=1e+308: {WEIGHT}",
    ),
    "checkpoint_warning_then_error": (
        {"checkpoint": "x.pt", "env.fixed_map": "nope"},
        "fixed_map 'nope': allowed furnished, open",
    ),
    "seed_missing": ({"seed": "???"}, "seed=???: give it a value"),
}


@pytest.mark.parametrize(
    "overrides, line", [pytest.param(o, line, id=name) for name, (o, line) in FOUND.items()]
)
def test_inputs_the_fuzzing_found_end_in_one_line(tmp_path, overrides, line):
    status, err = beexp_eval(overrides, tmp_path / "runs")
    assert (status, err) == (2, f"beexp: error: {line}\n")
    assert not (tmp_path / "runs").exists()  # nothing written
    check_outcome(overrides, tmp_path / "runs")


def test_a_checkpoint_for_a_heuristic_warns_once_the_job_validated(tmp_path, monkeypatch):
    from beexp.experiment import jobs

    monkeypatch.setattr(jobs, "_WARNED", set())
    status, err = beexp_eval({"checkpoint": "x.pt"}, tmp_path / "runs")
    assert status == 0
    assert err.splitlines() == [
        "beexp: warning: checkpoint=x.pt is ignored by method=alpha_0.2 (only a method with "
        "policy: model reads one)"
    ]


def test_the_checks_see_a_non_finite_number(tmp_path, monkeypatch):
    """The float check of :func:`check_outcome` fails on an infinite stored value."""
    from beexp.experiment import workers

    real = workers.episode_tables

    def infinite(*args):
        row, *rest = real(*args)
        return ({**row, "path_m": math.inf}, *rest)

    monkeypatch.setattr(workers, "episode_tables", infinite)
    with pytest.raises(AssertionError, match="path_m"):
        check_outcome({}, tmp_path / "runs")
