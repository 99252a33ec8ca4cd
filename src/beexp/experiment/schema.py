"""Column schemas of the result store's tables: the one definition writers cast to.

Every Parquet file of a table has exactly the table's schema, whatever the config that wrote it
(a run with other ``env.analysis_alphas`` adds rows to ``alpha_choices``, never columns), so
pandas, ``pyarrow.dataset``, polars and DuckDB read a whole table folder across runs. Names are
SQL-safe (lower case, letters, digits and ``_``). One null convention: a missing value is an
Arrow null (pandas reads it as NaN in float columns and as NaN/<NA> in integer columns); no
``-1`` or sentinel strings. Timestamps are ``timestamp[us, UTC]``.

:data:`STORE_FORMAT` is written into ``<root>/beexp-store.json``; a store of another format is
refused with one line (``scripts/migrate_store.py`` upgrades formats 1–4).
"""

from __future__ import annotations

import pandas as pd
import pyarrow as pa

from beexp.sim.records import stored_fields
from beexp.sim.settings import COVERAGE_THRESHOLDS, coverage_column

STORE_FORMAT = 5

_STRING, _INT, _FLOAT, _BOOL = pa.string(), pa.int64(), pa.float64(), pa.bool_()
_TIME = pa.timestamp("us", tz="UTC")


def _field(name: str, type_: pa.DataType, doc: str, nullable: bool = False) -> pa.Field:
    return pa.field(name, type_, nullable=nullable, metadata={"doc": doc})


def _optional(name: str, type_: pa.DataType, doc: str) -> pa.Field:
    return _field(name, type_, doc, nullable=True)


_KEY = [
    _field("run_id", _STRING, "job that produced the row (runs.run_id)"),
    _field("method", _STRING, "method label: the method's name; model@<tag> for a trained network"),
]
_COVERAGE_TIMES = [  # t50, t90, t95, t98: one per threshold of COVERAGE_THRESHOLDS
    _optional(
        coverage_column(k),
        _FLOAT,
        f"same for {k:.2f}" if i else f"first motion step with coverage >= {k:.2f} (null: never)",
    )
    for i, k in enumerate(COVERAGE_THRESHOLDS)
]
_ACCURACY = [  # the final belief against the ground truth (docs/noise.md); null: not recorded
    _optional("correct_coverage", _FLOAT, "coverage counting only cells known correctly free"),
    _optional("unsafe_free", _FLOAT, "share of the known cells believed free, truly occupied"),
    _optional("false_occupied", _FLOAT, "share of the known cells believed occupied, truly free"),
    _optional("misclassified", _FLOAT, "unsafe_free + false_occupied"),
    _optional("collisions", _INT, "motion steps the ground truth cut short"),
    _optional("pose_error_m", _FLOAT, "final distance of the believed from the true position, m"),
]
_EPISODE_KEY = [*_KEY, _field("episode", _INT, "episode index i (0-based)")]
_DECISION_KEY = [*_EPISODE_KEY, _field("decision", _INT, "decision index within the episode")]
_POLICY = [
    _optional("ablation", _STRING, "ablation of the network's training run (null: none)"),
    _optional("checkpoint", _STRING, "checkpoint file a trained network was loaded from"),
    _optional("checkpoint_sha256", _STRING, "SHA-256 of that file"),
    _optional("train_run", _STRING, "training run the checkpoint comes from"),
]
_ENV = [
    _field("env", _STRING, "env config name, with any env.* overrides: default[p_free=0.25]"),
    _field("simulation", _INT, "simulation-semantics version (beexp.sim.env.SIMULATION_VERSION)"),
]

_ARROW_TYPES = {"int": _INT, "float": _FLOAT, "str": _STRING, "bool": _BOOL}


def _decision_columns() -> list[pa.Field]:
    """The decisions table's columns after its key: the stored fields of
    :class:`beexp.sim.records.DecisionRecord`, their type from the annotation (``int | None``:
    an int column), their description and nullability from the field's metadata."""
    return [
        _field(f.name, _ARROW_TYPES[f.type.removesuffix(" | None")], f.metadata["doc"],
               nullable=f.metadata["nullable"])
        for f in stored_fields()
    ]  # fmt: skip


SCHEMAS: dict[str, pa.Schema] = {
    "runs": pa.schema(
        [
            _field("run_id", _STRING, "job id: eval-/train-<method>-<hash of what sets numbers>"),
            _field("kind", _STRING, "eval or train"),
            _field("method", _STRING, "method label (as on the job's episode rows)"),
            _field("method_config", _STRING, "the method config's name"),
            _field(
                "policy", _STRING, "constant, uniform or model (beexp.experiment.methods.POLICIES)"
            ),
            _field("scorers", pa.list_(_STRING), "the method's actions, e.g. behavioral:0.2"),
            *_ENV,
            _field("map", _STRING, "map source: fixed:<name>, generated:<layout>, file:<name>"),
            *_POLICY,
            _field("status", _STRING, "running, complete or failed: <reason>"),
            _field("episodes", _INT, "episodes asked for (never below the rows stored)"),
            _field(
                "seed", _INT, "the job's seed; episode i uses beexp.experiment.seeds.episode_seed"
            ),
            _field("config", _STRING, "the resolved config (YAML)"),
            _field("versions", _STRING, "package versions (JSON)"),
            _optional("git_commit", _STRING, "commit of the checkout (-dirty if modified)"),
            _field("host", _STRING, "machine name"),
            _field("updated_at", _TIME, "when the row was written"),
        ]
    ),
    "episodes": pa.schema(
        [
            *_EPISODE_KEY,
            _field("seed", _INT, "seed given to env.reset"),
            *_ENV,
            _field("map", _STRING, "map source: fixed:<name>, generated:<layout>, file:<name>"),
            _field("map_digest", _STRING, "16 hex digits of SHA-1 over the ground-truth grid"),
            *_POLICY,
            _field("start_row", _INT, "start cell row"),
            _field("start_col", _INT, "start cell column"),
            _field("return", _FLOAT, "sum of decision rewards (Eq. 4.1 or 4.2)"),
            _field("steps", _INT, "motion steps"),
            _field("n_decisions", _INT, "decisions in the episode"),
            _field("path_m", _FLOAT, "path driven, metres"),
            _field("ent_per_step", _FLOAT, "Shannon map-entropy reduction per motion step, nats"),
            _optional("return_per_decision", _FLOAT, "return / n_decisions (null: none)"),
            _field("final_coverage", _FLOAT, "coverage (0-1) at the end"),
            *_COVERAGE_TIMES,
            *_ACCURACY,
            _field("outcome", _STRING, "success, incomplete (terminated below 95 %), truncated"),
            _field("wall_s", _FLOAT, "wall time of the episode, seconds"),
        ]
    ),
    "decisions": pa.schema([*_DECISION_KEY, *_decision_columns()]),
    "alpha_choices": pa.schema(
        [
            *_DECISION_KEY,
            _field("alpha", _FLOAT, "an α of env.analysis_alphas"),
            _field("row", _INT, "row of the candidate BE(α) would have chosen"),
            _field("col", _INT, "its column (a decision without candidates has no rows)"),
        ]
    ),
    "steps": pa.schema(
        [
            *_EPISODE_KEY,
            _field("step", _INT, "motion step (1-based)"),
            _field("coverage", _FLOAT, "coverage after the step"),
            _field("map_entropy", _FLOAT, "Shannon map entropy after the step, nats"),
        ]
    ),
    "training": pa.schema(
        [
            *_KEY,
            _field("ablation", _STRING, "ablation name (thesis §5.3.2)"),
            _field("episode", _INT, "training episode (0-based)"),
            _field("return", _FLOAT, "episode return (unscaled reward)"),
            _field("steps", _INT, "motion steps"),
            _field("n_decisions", _INT, "decisions in the episode"),
            _field("final_coverage", _FLOAT, "coverage at the end"),
            _field("epsilon", _FLOAT, "ε of the episode"),
            _optional("loss", _FLOAT, "mean TD loss of the episode's updates (null: none)"),
            _optional("q_mean", _FLOAT, "mean Q(s, a) of the episode's updates (null: none)"),
            _field("updates", _INT, "gradient updates so far"),
            _optional("eval_steps", _FLOAT, "greedy validation after it: mean steps (null: none)"),
            _optional("eval_success", _FLOAT, "greedy validation: share ending in success"),
            _optional("eval_return", _FLOAT, "greedy validation: mean return (unscaled)"),
            _field("wall_s", _FLOAT, "wall time of the episode (and its validation), seconds"),
        ]
    ),
}
TABLES = tuple(SCHEMAS)


def columns(table: str) -> dict[str, str]:
    """``{column: meaning}`` of ``table``, in schema order (for docs and ``--help``)."""
    return {f.name: f.metadata[b"doc"].decode() for f in SCHEMAS[table]}


def to_arrow(table: str, frame: pd.DataFrame) -> pa.Table:
    """``frame`` cast to ``table``'s schema; a ValueError (a writer's bug) if its columns
    differ from the schema's or a non-nullable column holds a missing value."""
    schema = SCHEMAS[table]
    if frame.empty and len(frame.columns) == 0:  # e.g. no analysis alphas: no choice rows
        return schema.empty_table().replace_schema_metadata(None)
    got, want = set(frame.columns), set(schema.names)
    if got != want:
        raise ValueError(
            f"{table} rows: columns {sorted(got - want)} are not in the schema, "
            f"{sorted(want - got)} are missing"
        )
    try:  # pyarrow checks types and that non-nullable columns hold no missing value
        arrow = pa.Table.from_pandas(frame[schema.names], schema=schema, preserve_index=False)
    except (ValueError, TypeError, pa.ArrowException) as exc:
        raise ValueError(f"{table} rows: {exc}") from exc
    return arrow.replace_schema_metadata(None)
