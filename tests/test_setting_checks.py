"""beexp.sim.setting_checks: each check refuses exactly the values outside its definition, in
one line that names the setting, the value and what is allowed. (``tests/test_cli_fuzz.py``
throws random values at the whole command line; ``tests/test_validation.py`` checks
``EnvConfig`` end to end.)"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beexp.errors import BeexpError
from beexp.sim.setting_checks import RANGES, check_map_sides, check_range, check_type, shown

FAST = settings(max_examples=60, deadline=None, database=None)


@pytest.mark.parametrize(
    ("annotation", "good", "bad"),
    [
        (int, [0, -3, 2**63 - 1, np.int64(4)], [True, 1.5, "1", None]),
        (float, [0.5, 3, np.float32(2.0), math.inf], [False, "0.5", None]),
        (bool, [True, np.bool_(False)], [1, "true", None]),
        (str, ["x", ""], [1, None]),
        (tuple, [(1,), [1, 2]], ["ab", 1]),
        (float | None, [None, 0.5], ["0.5"]),
    ],
)
def test_check_type_takes_its_types_and_refuses_the_rest_in_one_line(annotation, good, bad):
    for value in good:
        check_type("setting", value, annotation)
    for value in bad:
        with pytest.raises(BeexpError, match=r"^setting=.*: must be ") as error:
            check_type("setting", value, annotation)
        assert "\n" not in str(error.value)


def test_check_type_special_cases():
    check_type("map_path", Path("/tmp/map.yaml"), str)  # map_path also takes a path
    with pytest.raises(BeexpError, match=r"must be an integer in \[-2\^63, 2\^63\)"):
        check_type("max_steps", 2**63, int)
    with pytest.raises(BeexpError, match="or null, not str"):
        check_type("cells_at_resolution_m", "x", float | None)
    check_type("scorers", ["behavioral:0.2", "nearest"], tuple)
    with pytest.raises(BeexpError, match=r"scorers=\['nearest', 3\]: the items must be scorer"):
        check_type("scorers", ["nearest", 3], tuple)
    with pytest.raises(BeexpError, match="the items must be finite numbers"):
        check_type("analysis_alphas", [0.2, math.nan], tuple)


@FAST
@given(st.sampled_from(sorted(RANGES)), st.floats(allow_nan=False, allow_infinity=False))
def test_check_range_passes_exactly_the_values_of_the_interval(name, value):
    low, high, low_included, unit = RANGES[name]
    inside = (low <= value <= high) and (low_included or value > low)
    if inside:
        check_range(name, value, *RANGES[name])
    else:
        with pytest.raises(BeexpError, match=rf"^{name}=.*: must lie in [\[(]") as error:
            check_range(name, value, *RANGES[name])
        assert str(error.value).endswith(unit)


def test_check_range_bounds_and_null():
    check_range("beam_dropout", None, *RANGES["beam_dropout"])  # null passes
    check_range("beam_dropout", 1.0, *RANGES["beam_dropout"])  # high included
    check_range("robot_radius_m", 0.0, *RANGES["robot_radius_m"])  # low included
    with pytest.raises(BeexpError, match=r"sensor_range_m=0.0: must lie in \(0, 1000\] m"):
        check_range("sensor_range_m", 0.0, *RANGES["sensor_range_m"])
    assert [shown(v) for v in (0.001, 1000.0, 1e9, 1e7, 1e-5)] == [
        "0.001", "1000", "1e9", "1e7", "1e-5"]  # fmt: skip


def test_check_map_sides_refusals():
    layouts = ("random", "classroom")
    check_map_sides((8.0, 12.0), True, layouts, "window", 0.1)
    cases = [
        ((10.0,), False, "window", 0.1, "needs layout random, classroom and no map_path"),
        ((10.0,), True, "full", 0.1, "observation=full: the thesis frame has the map's shape"),
        ((2000.0,), True, "window", 0.1, r"each side must lie in \(0, 1000\] m, not 2000.0"),
        ((3.0,), True, "none", 0.1, "3.0 m is 30 cells at 0.1 m; each side must be >= 40"),
    ]
    for sides, generated, observation, resolution, message in cases:
        with pytest.raises(BeexpError, match=message):
            check_map_sides(sides, generated, layouts, observation, resolution)
