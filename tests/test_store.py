"""The store's schema (beexp.experiment.schema): one per table whatever the config, read alike by
pandas,
pyarrow.dataset, polars and DuckDB; nulls for "none"; typed timestamps; the format marker."""

from __future__ import annotations

from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import polars as pl
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

from beexp.errors import BeexpError
from beexp.experiment.jobs import env_label
from beexp.experiment.runner import run_eval
from beexp.experiment.schema import SCHEMAS, STORE_FORMAT, columns, to_arrow
from beexp.experiment.store import FORMAT_FILE, Store, load
from beexp.files import write_atomic
from beexp.sim.env import SIMULATION_VERSION
from support.jobs import compose_job

CHUNK_TABLES = ("runs", "episodes", "decisions", "alpha_choices", "steps")


def _eval(root: Path, method: str, *overrides: str):
    job = compose_job("eval", f"method={method}", f"store.root={root}", "progress=false",
                      *overrides)  # fmt: skip
    run_eval(job)
    return job


@pytest.fixture(scope="module")
def two_configs(tmp_path_factory):
    """Two runs whose decisions differ in config: other analysis α, and episodes cut short
    (max_steps=40: no t95/t98, truncated)."""
    root = tmp_path_factory.mktemp("store") / "runs"
    default = _eval(root, "alpha_0.2", "episodes=2")
    other = _eval(root, "alpha_5.0", "episodes=2", "env.analysis_alphas=[5.0]", "env.max_steps=40")
    return root, default, other


def _glob(root: Path, table: str) -> str:
    return str(root / table / "*.parquet")


@pytest.mark.parametrize("table", CHUNK_TABLES)
def test_every_file_of_a_table_has_the_table_schema(two_configs, table):
    root, _, _ = two_configs
    files = sorted((root / table).glob("*.parquet"))
    assert len(files) == 2
    for path in files:
        schema = pq.read_schema(path)
        assert schema.names == SCHEMAS[table].names
        assert [f.type for f in schema] == [f.type for f in SCHEMAS[table]]


@pytest.mark.parametrize("table", CHUNK_TABLES)
def test_pandas_pyarrow_polars_and_duckdb_read_the_same_table(two_configs, table):
    root, _, _ = two_configs
    by_pandas = pd.read_parquet(root / table)
    by_dataset = ds.dataset(root / table, format="parquet").to_table()
    by_polars = pl.read_parquet(_glob(root, table))
    by_duckdb = duckdb.connect().execute(f"select * from read_parquet('{_glob(root, table)}')")
    names = [d[0] for d in by_duckdb.description]
    n_duckdb = len(by_duckdb.fetchall())
    assert len(by_pandas) == by_dataset.num_rows == by_polars.height == n_duckdb > 0
    expected = list(columns(table))
    assert list(by_pandas.columns) == by_dataset.column_names == by_polars.columns == names
    assert names == expected


def test_per_alpha_choices_are_rows_not_columns(two_configs):
    root, default, other = two_configs
    choices = pl.read_parquet(_glob(root, "alpha_choices"))
    alphas = choices.group_by("run_id").agg(pl.col("alpha").unique().sort())
    got = {r["run_id"]: r["alpha"] for r in alphas.iter_rows(named=True)}
    assert got[default.run_id] == [0.2, 0.5, 0.8, 1.0, 2.0, 3.0, 5.0]
    assert got[other.run_id] == [5.0]
    # SQL with unquoted names joins choices to decisions
    sql = f"""
        select count(*) from read_parquet('{_glob(root, "alpha_choices")}') c
        join read_parquet('{_glob(root, "decisions")}') d using (run_id, episode, decision)
        where c.alpha = 0.2 and d.scorer = 'behavioral:0.2'
          and c.row = d.chosen_row and c.col = d.chosen_col"""
    same = duckdb.connect().execute(sql).fetchone()[0]
    decisions = load(root, "decisions", run_id=default.run_id)
    assert same == (decisions["n_candidates"] > 0).sum() > 0  # BE(0.2) chose what it chose


def test_missing_values_are_nulls_and_timestamps_are_typed(two_configs):
    root, _, other = two_configs
    episodes = pq.read_table(root / "episodes", filters=[("run_id", "=", other.run_id)])
    outcome = episodes.column("outcome").to_pylist()
    assert outcome == ["truncated", "truncated"]
    assert episodes.column("t98").null_count == 2  # never reached: null, not NaN or -1
    assert episodes.column("checkpoint").null_count == 2  # not a trained policy
    runs = pq.read_table(root / "runs")
    assert runs.schema.field("updated_at").type == pa.timestamp("us", tz="UTC")
    sql = f"select count(*) from read_parquet('{_glob(root, 'episodes')}') where t98 is null"
    assert duckdb.connect().execute(sql).fetchone()[0] == 2
    for row in pd.read_parquet(root / "decisions").itertuples():
        assert (row.chosen_row >= 0) == (row.n_candidates > 0) or np.isnan(row.chosen_row)


def test_episode_rows_name_their_env_map_and_simulation(two_configs):
    root, default, other = two_configs
    episodes = load(root, "episodes").set_index("run_id")
    assert set(episodes.loc[default.run_id, "env"]) == {"default"}
    assert set(episodes.loc[other.run_id, "env"]) == {"default[analysis_alphas=[5.0],max_steps=40]"}
    assert set(episodes["map"]) == {"fixed:open"} and episodes["map_digest"].nunique() == 1
    assert set(episodes["simulation"]) == {SIMULATION_VERSION}
    runs = load(root, "runs").set_index("run_id")
    assert runs.loc[other.run_id, "env"] == episodes.loc[other.run_id, "env"].iloc[0]
    assert list(runs.loc[default.run_id, "scorers"]) == ["behavioral:0.2"]


def test_env_label_lists_the_env_overrides_only():
    assert env_label("default", []) == "default"
    assert env_label("default", ["episodes=3", "env.p_free=0.25", "env.clamp=4"]) == (
        "default[clamp=4,p_free=0.25]"
    )
    # The observation design is the policy's view, not the world: it pairs with the rest.
    overrides = ["env.observation=window", "env.window_m=8", "env.observation_cells=64"]
    assert env_label("office_random", overrides) == "office_random"
    assert (
        env_label("ros", ["env.observation=window", "env.map_path=m.yaml"])
        == "ros[map_path=m.yaml]"
    )


def test_env_label_overrides_invert_the_label():
    from beexp.experiment.jobs import env_label_overrides

    overrides = ["env.max_steps=15", "env.analysis_alphas=[5.0,1.0]", "env.p_free=0.25"]
    label = env_label("default", overrides)
    name, parsed = env_label_overrides(label)
    assert name == "default"
    assert sorted(parsed) == sorted(o.removeprefix("env.") for o in overrides)
    assert env_label("default", [f"env.{o}" for o in parsed]) == label
    assert env_label_overrides("office_random") == ("office_random", [])


def test_a_writer_bug_is_caught_by_the_schema():
    frame = pd.DataFrame({"run_id": ["r"], "method": ["m"], "episode": [0]})
    with pytest.raises(ValueError, match="missing"):
        to_arrow("steps", frame)
    frame = frame.assign(step=[1], coverage=[0.5], map_entropy=[1.0], extra=[1])
    with pytest.raises(ValueError, match=r"\['extra'\] are not in the schema"):
        to_arrow("steps", frame)
    with pytest.raises(ValueError, match="steps rows: .*coverage.*non-nullable"):
        to_arrow("steps", frame.drop(columns="extra").assign(coverage=[np.nan]))
    with pytest.raises(ValueError, match="steps rows: "):
        to_arrow("steps", frame.drop(columns="extra").assign(step=["one"]))


def test_a_store_of_another_format_is_refused_in_one_line(tmp_path):
    old = tmp_path / "old"
    write_atomic(old / "episodes" / "part-x.parquet", pd.DataFrame({"episode": [0]}))
    with pytest.raises(BeexpError, match="has format 1.*migrate_store.py") as info:
        load(old, "episodes")
    assert "\n" not in str(info.value)
    with pytest.raises(BeexpError, match="has format 1"):
        Store(old).check_format(create=True)  # a writer refuses too
    new = tmp_path / "new"
    Store(new).check_format(create=True)
    assert (new / FORMAT_FILE).read_text().strip() == f'{{"format": {STORE_FORMAT}}}'
    (new / FORMAT_FILE).write_text('{"format": 99}')
    with pytest.raises(BeexpError, match="has format 99"):
        Store(new).check_format()
