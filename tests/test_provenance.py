"""Run ids and runs rows: what a result's provenance holds."""

import re

from beexp.experiment.provenance import failed_status, make_run_id, run_row
from beexp.experiment.schema import SCHEMAS


def test_a_run_id_is_kind_name_and_a_digest_of_the_identity():
    identity = {"method": "alpha_0.2", "env": {"map_rows": 100, "layout": "fixed"}, "seed": 0}
    run_id = make_run_id("eval", "alpha_0.2", identity)
    assert re.fullmatch(r"eval-alpha_0\.2-[0-9a-f]{10}", run_id)
    reordered = {"seed": 0, "env": {"layout": "fixed", "map_rows": 100}, "method": "alpha_0.2"}
    assert make_run_id("eval", "alpha_0.2", reordered) == run_id  # key order does not count
    assert make_run_id("eval", "alpha_0.2", {**identity, "seed": 1}) != run_id
    assert make_run_id("train", "alpha_0.2", identity).endswith(run_id[-10:])


def test_a_runs_row_has_the_runs_columns():
    row = run_row("eval-x-0123456789", "eval", method="x", method_config="x", policy="constant",
                  scorers=["behavioral:0.2"], env="default", simulation=3, map_name="fixed:office",
                  episodes=5, seed=0, config_yaml="")  # fmt: skip
    assert set(row) == set(SCHEMAS["runs"].names)
    assert row["status"] == "running" and row["scorers"] == ["behavioral:0.2"]


def test_a_failed_status_keeps_the_first_line_only():
    status = failed_status(ValueError("bad value\nsecond line"))
    assert status == "failed: ValueError: bad value"
    assert len(failed_status(RuntimeError("x" * 1000))) == 300
