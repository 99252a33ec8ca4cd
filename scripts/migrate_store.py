"""Upgrade a result store of format 1 (beexp 0.1), 2, 3 or 4 to format 5 in place; numbers
are unchanged.

    python scripts/migrate_store.py ROOT --simulation 2   # format 1
    python scripts/migrate_store.py ROOT                  # format 2, 3 or 4

Format 4 → 5: decision rows get the map-accuracy columns ``misclassified`` and ``unsafe_free``
(docs/noise.md): 0 for a run of an env without noise or pose settings (the exact sensor's
belief is exactly right), null for a noisy env's run (not recorded).

Format 3 → 4: the count of an episode's decisions is ``n_decisions`` (was ``decision_steps``)
in the episodes and training tables; nothing else changes.

Format 2 → 3: episode rows get the map-accuracy columns (docs/noise.md). Every format-2 run
of an env without noise or pose settings had the thesis' exact sensor and known pose, whose
final belief is exactly right: ``correct_coverage`` = ``final_coverage``, ``unsafe_free`` =
``false_occupied`` = ``misclassified`` = 0, ``pose_error_m`` = 0; for a noisy env's rows they
are null (not recorded), and ``collisions`` is null on every migrated row (format 2 did not
count them).

Format 1 had config-dependent decision columns (``best_row_alpha_<a>``), ``-1`` for "none",
string timestamps and no env, map or policy columns on episode rows. This rewrites every part
file to :data:`beexp.experiment.schema.SCHEMAS`: per-α choices move to the ``alpha_choices`` table,
``-1``
becomes null, ``updated_at`` a UTC timestamp; episodes get env, map, map digest, simulation
version and (for trained policies) checkpoint, SHA-256, training run and ablation; model
evaluations get their ``model@<policy>`` label. The map digests come from re-building each
episode's map (fixed maps once). Format-1 stores do not record the simulation version, so it
must be given (``--simulation``: the ``beexp.sim.env.SIMULATION_VERSION`` the runs were made with).

The old files are moved to ``ROOT/format<N>-backup/`` (delete it once the new store reads
well); checkpoints stay where they are. Run it while no job writes the store.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import pandas as pd
import yaml

from beexp.errors import BeexpError
from beexp.experiment.jobs import env_label_overrides
from beexp.experiment.methods import Method
from beexp.experiment.model_source import from_file
from beexp.experiment.rollout import make_env
from beexp.experiment.schema import STORE_FORMAT, TABLES
from beexp.experiment.store import FORMAT_FILE, Store
from beexp.files import write_text_atomic
from beexp.sim.uncertainty import UNCERTAINTY_SETTINGS

BEST_PREFIX = "best_row_alpha_"


def _nullable(value):
    return None if value in ("", None) or (isinstance(value, float) and pd.isna(value)) else value


class RunInfo:
    """What a format-1 runs row implies for its rows in format 2."""

    def __init__(self, row: pd.Series, root: Path, simulation: int):
        config = yaml.safe_load(row["config"]) or {}
        env = dict(config.get("env") or {})
        env.pop("scorers", None)
        scorers = list((config.get("method") or {}).get("scorers") or [])
        self.method = Method(str(row["method"]), tuple(scorers), str(row["policy"]))
        self.simulation = simulation
        self.policy = {"ablation": None, "checkpoint": None, "checkpoint_sha256": None,
                       "train_run": None}  # fmt: skip
        self.label = self.method.name
        if row["kind"] == "train":
            self.policy["ablation"] = _nullable(row.get("ablation"))
        checkpoint = _nullable(row.get("checkpoint"))
        if row["kind"] == "eval" and self.method.policy == "model" and checkpoint:
            path = Path(checkpoint)
            if not path.is_file() and "checkpoints" in path.parts:  # relative to another cwd
                path = root.joinpath(*path.parts[path.parts.index("checkpoints") :])
            if not path.is_file():
                raise BeexpError(f"run {row['run_id']}: its checkpoint {checkpoint} is gone")
            source = from_file(path, self.method.name)
            self.label = source.method_label(self.method.name)
            self.policy = {
                "ablation": source.ablation,
                "checkpoint": str(path),
                "checkpoint_sha256": source.sha256,
                "train_run": source.train_run,
            }
        self.env = make_env(self.method, **env)
        self.map_source = self.env.unwrapped.map_source
        self._digests: dict[int, tuple[str, str]] = {}

    def map_of(self, seed: int) -> tuple[str, str]:
        """(map, map_digest) of the episode reset with ``seed`` (fixed maps: computed once)."""
        fixed = not self.map_source.startswith("generated:")
        key = 0 if fixed else int(seed)
        if key not in self._digests:
            _, info = self.env.reset(seed=int(seed))
            self._digests[key] = (info["map"], info["map_digest"])
        return self._digests[key]


def migrate_runs(runs: pd.DataFrame, infos: dict[str, RunInfo]) -> pd.DataFrame:
    out = []
    for _, row in runs.iterrows():
        info = infos[row["run_id"]]
        out.append({
            "run_id": row["run_id"], "kind": row["kind"], "method": info.label,
            "method_config": info.method.name, "policy": info.method.policy,
            "scorers": list(info.method.scorers), "env": row["env"],
            "simulation": info.simulation, "map": info.map_source, **info.policy,
            "status": row["status"], "episodes": int(row["episodes"]), "seed": int(row["seed"]),
            "config": row["config"], "versions": row["versions"],
            "git_commit": _nullable(row.get("git_commit")), "host": row["host"],
            "updated_at": pd.Timestamp(row["updated_at"]).tz_convert("UTC"),
        })  # fmt: skip
    return pd.DataFrame(out)


def migrate_episodes(frame: pd.DataFrame, info: RunInfo, env_name: str) -> pd.DataFrame:
    frame = frame.copy()
    maps = [info.map_of(seed) for seed in frame["seed"]]
    frame["method"] = info.label
    frame["env"] = env_name
    frame["simulation"] = info.simulation
    frame["map"] = [m for m, _ in maps]
    frame["map_digest"] = [d for _, d in maps]
    for key, value in info.policy.items():
        frame[key] = value
    return frame


def migrate_decisions(frame: pd.DataFrame, info: RunInfo) -> tuple[pd.DataFrame, pd.DataFrame]:
    frame = frame.copy()
    frame["method"] = info.label
    for column in ("chosen_row", "chosen_col"):
        frame[column] = frame[column].astype("Int64").mask(frame[column] < 0)
    best = [c for c in frame.columns if c.startswith(BEST_PREFIX)]
    key = ["run_id", "method", "episode", "decision"]
    choices = []
    for column in best:
        suffix = column[len(BEST_PREFIX) :]
        part = frame[key].copy()
        part["alpha"] = float(suffix)
        part["row"] = frame[column]
        part["col"] = frame[f"best_col_alpha_{suffix}"]
        choices.append(part[part["row"].notna() & (part["row"] >= 0)])
    cols = [f"best_col_alpha_{c[len(BEST_PREFIX) :]}" for c in best]
    decisions = frame.drop(columns=[*best, *cols])
    if choices:
        choices = pd.concat(choices, ignore_index=True)
        choices[["row", "col"]] = choices[["row", "col"]].astype("int64")
        choices = choices.sort_values([*key, "alpha"], kind="stable").reset_index(drop=True)
    else:
        choices = pd.DataFrame()
    return decisions, choices


ACCURACY = ("correct_coverage", "unsafe_free", "false_occupied", "misclassified",
            "collisions", "pose_error_m")  # fmt: skip


def is_noisy(env_label: str) -> bool:
    """Whether an env label sets a noise or pose setting (its runs' beliefs may be wrong)."""
    return any(o.split("=")[0] in UNCERTAINTY_SETTINGS for o in env_label_overrides(env_label)[1])


def with_accuracy(episodes: pd.DataFrame) -> pd.DataFrame:
    """Format-2 episode rows with the accuracy columns of format 3 (module docstring)."""
    frame = episodes.copy()
    noisy = frame["env"].map(is_noisy)
    exact = {"correct_coverage": frame["final_coverage"], "unsafe_free": 0.0,
             "false_occupied": 0.0, "misclassified": 0.0, "pose_error_m": 0.0}  # fmt: skip
    for column, value in exact.items():
        frame[column] = pd.Series(value, index=frame.index, dtype="float64").mask(noisy)
    frame["collisions"] = pd.array([pd.NA] * len(frame), dtype="Int64")
    return frame


def swap_in(root: Path, new: Path, backup: Path, tables) -> None:
    """Move ``tables`` of ``root`` into ``backup`` and those of ``new`` into place, then mark
    the store with the current format."""
    backup.mkdir()
    for table in tables:
        if (root / table).is_dir():
            (root / table).rename(backup / table)
        if (new / table).is_dir():
            (new / table).rename(root / table)
    shutil.rmtree(new)
    write_text_atomic(root / FORMAT_FILE, json.dumps({"format": STORE_FORMAT}) + "\n")


def start_migration(root: Path, found: int) -> tuple[Path, Path, Store]:
    """(backup folder, folder of the new tables, its store) of a migration from format
    ``found``; refused while the backup of an interrupted one is still there."""
    backup = root / f"format{found}-backup"
    if backup.exists():
        raise BeexpError(f"{backup} exists: a migration was interrupted; restore it first")
    new = root / f".format{found + 1}"
    shutil.rmtree(new, ignore_errors=True)
    return backup, new, Store(new)


def with_decision_accuracy(decisions: pd.DataFrame, noisy_runs: set) -> pd.DataFrame:
    """Format-4 decision rows with the accuracy columns of format 5 (module docstring)."""
    frame = decisions.copy()
    noisy = frame["run_id"].isin(noisy_runs)
    for column in ("misclassified", "unsafe_free"):
        frame[column] = pd.Series(0.0, index=frame.index, dtype="float64").mask(noisy)
    return frame


def noisy_runs(root: Path) -> set:
    """The run ids of the store's runs whose env sets a noise or pose setting."""
    paths = sorted((root / "runs").glob("*.parquet"))
    runs = [pd.read_parquet(p, columns=["run_id", "env"]) for p in paths]
    runs = pd.concat(runs) if runs else pd.DataFrame(columns=["run_id", "env"])
    return set(runs.loc[runs["env"].map(is_noisy), "run_id"])


RENAMED = {"decision_steps": "n_decisions"}  # format 3 → 4, episodes and training tables


def renamed(frame: pd.DataFrame) -> pd.DataFrame:
    """A table's rows with format 4's column names."""
    return frame.rename(columns=RENAMED)


def migrate_tables(root: Path, found: int, steps: dict) -> None:
    """Format ``found`` → the current one where only some tables change: each table of
    ``steps`` rewritten part by part with its function of a part's rows."""
    backup, new, target = start_migration(root, found)
    for table, step in steps.items():
        for path in sorted((root / table).glob("*.parquet")):
            target.write_table(table, path.name, step(pd.read_parquet(path)))
    swap_in(root, new, backup, list(steps))


def migrate(root: Path, simulation: int | None) -> None:
    marker = root / FORMAT_FILE
    if marker.is_file():
        found = json.loads(marker.read_text()).get("format")
        noisy = noisy_runs(root)

        def decisions(frame):
            return with_decision_accuracy(frame, noisy)

        steps = {2: {"episodes": lambda frame: renamed(with_accuracy(frame)), "training": renamed,
                     "decisions": decisions},
                 3: {"episodes": renamed, "training": renamed, "decisions": decisions},
                 4: {"decisions": decisions}}  # fmt: skip
        if found in steps:
            migrate_tables(root, found, steps[found])
            Store(root).check_format()
            print(f"{root}: format {found} → {STORE_FORMAT}; old tables in "
                  f"{root}/format{found}-backup/")  # fmt: skip
            return
        raise BeexpError(f"the store at {root} has format {found} already: nothing to do")
    if simulation is None:
        raise BeexpError(f"the store at {root} has format 1: give --simulation N, the "
                         "simulation version its runs were made with")  # fmt: skip
    migrate_1(root, simulation)


def migrate_1(root: Path, simulation: int) -> None:
    """Format 1 → 5 (the columns of formats 2 to 5)."""
    store = Store(root)
    runs = pd.concat([pd.read_parquet(p) for p in sorted((root / "runs").glob("*.parquet"))])
    infos = {r["run_id"]: RunInfo(r, root, simulation) for _, r in runs.iterrows()}
    env_names = dict(zip(runs["run_id"], runs["env"], strict=True))
    backup, new, target = start_migration(root, 1)
    for _, row in migrate_runs(runs, infos).iterrows():  # one file per run, as write_run does
        target.write_run(row["run_id"], row.to_dict())
    for table in ("episodes", "decisions", "steps", "training"):
        for path in sorted((root / table).glob("*.parquet")):
            frame = pd.read_parquet(path)
            run_id = str(frame["run_id"].iloc[0]) if len(frame) else None
            info = infos.get(run_id)
            if info is None:
                print(f"skipped {path}: its run is not in the runs table", file=sys.stderr)
                continue
            if table == "episodes":
                frame = renamed(with_accuracy(migrate_episodes(frame, info, env_names[run_id])))
                target.write_table(table, path.name, frame)
            elif table == "decisions":
                decisions, choices = migrate_decisions(frame, info)
                noisy = {run_id} if is_noisy(env_names[run_id]) else set()
                decisions = with_decision_accuracy(decisions, noisy)
                target.write_table("decisions", path.name, decisions)
                target.write_table("alpha_choices", path.name, choices)
            else:
                frame = renamed(frame)
                frame["method"] = info.label
                target.write_table(table, path.name, frame)
    swap_in(root, new, backup, TABLES)  # old table folders into the backup, new ones in place
    store.check_format()
    sizes = {t: len(store.load(t)) for t in TABLES if (root / t).is_dir()}
    print(f"{root}: format 1 → {STORE_FORMAT}; rows {sizes}; old files in {backup}/")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", type=Path)
    parser.add_argument(
        "--simulation", type=int, help="format 1: the simulation version its runs were made with"
    )
    args = parser.parse_args()
    try:
        migrate(args.root, args.simulation)
    except BeexpError as exc:
        print(f"migrate_store: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
