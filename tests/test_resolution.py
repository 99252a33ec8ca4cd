"""Settings counted in cells as metric lengths (EnvConfig.cells_at_resolution_m,
docs/simulation.md)."""

from __future__ import annotations

import pytest

from beexp.errors import BeexpError
from beexp.sim.env import ExplorationEnv
from beexp.sim.identity import identity_settings
from beexp.sim.settings import EnvConfig


def test_cell_settings_keep_their_length_at_another_resolution():
    default = EnvConfig().frontier
    at_0025 = EnvConfig(resolution_m=0.025, cells_at_resolution_m=0.1, map_rows=400, map_cols=400)
    f = at_0025.frontier
    assert (f.min_clearance_cells, f.min_component_cells, f.border_cells) == (4, 12, 4)
    assert f.candidate_spacing_cells == 40 and f.dbscan_eps_cells == pytest.approx(6.0)
    assert at_0025.beams(360) == 1440  # 1° apart at 80 cells → 0.25°: 1.4 cells at range
    coarse = EnvConfig(resolution_m=0.2, cells_at_resolution_m=0.1)
    assert coarse.frontier.candidate_spacing_cells == 5 and coarse.beams(360) == 360  # never fewer
    assert coarse.frontier.min_clearance_cells == 0  # 0.1 m is half a 0.2 m cell: rounds to 0
    # Metric by default: the thesis' cells at 0.1 m, so another resolution converts them.
    assert EnvConfig(resolution_m=0.025, map_rows=400, map_cols=400).frontier == f
    # Unset (cells of any map), or set to the map's own resolution: the cells as given.
    unset = EnvConfig(resolution_m=0.025, cells_at_resolution_m=None, map_rows=400, map_cols=400)
    assert unset.frontier == default
    same = EnvConfig(cells_at_resolution_m=0.1)
    assert same.frontier == default and same.beams(360) == 360
    assert EnvConfig(resolution_m=0.05, cells_at_resolution_m=0.05).frontier == default


def test_at_its_own_resolution_the_setting_changes_no_episode():
    def run(**kwargs):
        env = ExplorationEnv(map_rows=60, map_cols=60, **kwargs)
        env.reset(seed=7)
        done, trace = False, []
        while not done:
            _, reward, terminated, truncated, info = env.step(0)
            done = terminated or truncated
            trace.append((info["robot"], info["steps"], reward))
        return trace

    assert run() == run(cells_at_resolution_m=None)


def test_the_identity_leaves_out_a_reference_equal_to_the_resolution():
    """Runs at the map's own resolution keep the ids they had before the setting existed;
    another resolution is part of the identity with the setting's value (metres or cells)."""
    base = {"map_rows": 100}
    assert identity_settings({**base, "cells_at_resolution_m": 0.1}) == base
    assert identity_settings({**base, "cells_at_resolution_m": None}) == base
    fine = {**base, "resolution_m": 0.05}
    assert identity_settings({**fine, "cells_at_resolution_m": 0.05}) == fine
    assert identity_settings({**fine, "cells_at_resolution_m": None}) == fine
    assert identity_settings({**fine, "cells_at_resolution_m": 0.1}) == {
        **fine,
        "cells_at_resolution_m": 0.1,
    }


def test_bad_reference_resolution_is_one_line():
    with pytest.raises(BeexpError, match=r"cells_at_resolution_m=0.0: must be > 0, or null"):
        EnvConfig(cells_at_resolution_m=0.0)


def test_the_layout_cells_are_in_the_identity_only_where_a_layout_is_scaled():
    """``layout_cell_m`` names a run only where a synthetic layout is drawn in other cells
    than the map's: a 0.1 m map, a map file or ``None`` keep the ids made before it; the
    store's env label names it there too, so the two layouts never share a label."""
    from support.jobs import compose_job

    base = {"layout": "office", "map_rows": 400}
    assert identity_settings({**base, "layout_cell_m": 0.1}) == base
    assert identity_settings({**base, "layout_cell_m": None}) == base
    fine = {**base, "resolution_m": 0.025}
    assert identity_settings({**fine, "layout_cell_m": None}) == fine
    assert identity_settings({**fine, "layout_cell_m": 0.1}) == {**fine, "layout_cell_m": 0.1}
    loaded = {"map_path": "hall.yaml", "resolution_m": 0.025}
    assert identity_settings({**loaded, "layout_cell_m": 0.1}) == loaded
    hall = compose_job("eval", "method=nearest_frontier", "env=ros_hall", "env.resolution_m=0.025")
    assert hall.env_label == "ros_hall[resolution_m=0.025]"
    office = ("method=nearest_frontier", "env=office_random", "env.map_rows=400",
              "env.map_cols=400", "env.resolution_m=0.025")  # fmt: skip
    scaled = compose_job("eval", *office)
    own = compose_job("eval", *office, "env.layout_cell_m=null")
    assert scaled.env_label == (
        "office_random[layout_cell_m=0.1,map_cols=400,map_rows=400,resolution_m=0.025]"
    )
    assert own.env_label != scaled.env_label and own.run_id != scaled.run_id
    assert compose_job("eval", "method=nearest_frontier", "env=office_random").env_label == (
        "office_random"
    )
