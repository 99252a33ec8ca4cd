"""The noise study of docs/noise.md: methods on paired episodes at three levels of sensor
noise and pose uncertainty, and the doc's tables.

    python scripts/noise_study.py run --store runs-noise --episodes 100
    python scripts/noise_study.py export --store runs-noise   # -> results/noise/episodes.parquet
    python scripts/noise_study.py tables                      # the doc's tables, from that file

    python scripts/noise_study.py run --store runs-noise --episodes 500 --noisy-seeds 0
        # and the thesis learner trained at ``moderate`` (seed 0), played in every cell
    python scripts/noise_study.py export --store runs-noise --decisions-store runs-noise
        # and the belief's accuracy through the episodes (accuracy_by_step.parquet)
    python scripts/noise_study.py export --store runs-more --keep results/noise/episodes.parquet
        # the committed cells, with those runs-more played replaced or added

A level is a pair of presets (:data:`LEVELS`): ``none`` the thesis' robot, ``moderate`` the
hobby-class LiDAR with a SLAM-bounded pose (``noise=moderate pose=slam``), ``high`` the poor
LiDAR on odometry alone (``noise=high pose=odometry``). Every method plays the same episode
seeds at every level (the noise and the drift come from streams of the episode seed, so the
episodes stay paired across methods). ``run`` is a sequence of ``beexp eval`` commands
(printed before each runs), so a re-run skips finished evaluations and resumes the others.
``tables`` needs only the committed episodes file.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

BEEXP = [sys.executable, "-m", "beexp.cli"]
LEVELS = {
    "none": (),
    "moderate": ("noise=moderate", "pose=slam"),
    "high": ("noise=high", "pose=odometry"),
}
MAPS = {  # the fixed office's held-out starts, and generated offices no policy trained on
    "office": ("env=default", "env.starts=eval"),
    "unseen offices": ("env=office_random",),
}
# every heuristic and the shipped networks of docs/noise.md
METHODS = ("alpha_0.2", "alpha_0.5", "alpha_0.8", "shannon", "alpha_2.0", "alpha_3.0",
           "alpha_5.0", "renyi", "random_alpha", "nearest_frontier", "nearest_euclidean",
           "random_frontier", "tuned_heuristic", "model", "model_mixed",
           "model_frontier")  # fmt: skip
BASELINES = ("nearest_frontier", "alpha_0.2")
LINKS = (  # the pairs of :func:`links`: neighbouring risk attitudes, the other entropies, rules
    ("alpha_0.2", "shannon"), ("shannon", "alpha_5.0"), ("alpha_0.5", "alpha_0.2"),
    ("alpha_0.8", "alpha_0.2"), ("alpha_3.0", "alpha_5.0"), ("renyi", "shannon"),
    ("renyi", "alpha_5.0"), ("random_alpha", "shannon"), ("random_alpha", "alpha_5.0"),
    ("nearest_euclidean", "nearest_frontier"), ("tuned_heuristic", "nearest_frontier"),
)  # fmt: skip
EPISODES = Path("results/noise/episodes.parquet")
COLUMNS = ("method", "env", "episode", "seed", "steps", "n_decisions", "path_m",
           "final_coverage", "t95", "outcome", "correct_coverage", "unsafe_free",
           "false_occupied", "misclassified", "collisions", "pose_error_m")  # fmt: skip
FIGURES = {  # column: (heading, scale)
    "steps": ("steps", 1.0),
    "t95": ("t95 (if reached)", 1.0),
    "correct_coverage": ("correct cov. %", 100.0),
    "misclassified": ("misclassified %", 100.0),
    "unsafe_free": ("unsafe free %", 100.0),
    "collisions": ("collisions", 1.0),
    "pose_error_m": ("pose error m", 1.0),
}


NOISY_TRAINING = ("method=model", "env=default", "env.starts=train", *LEVELS["moderate"],
                  "train.threads=1", "progress=false")  # fmt: skip


def noisy_run_id(seed: int, store: str) -> str:
    """The run id of the thesis learner trained at level ``moderate`` with ``seed``."""
    from beexp.experiment.jobs import compose_job

    return compose_job("train", *NOISY_TRAINING, f"seed={seed}", f"store.root={store}").run_id


def beexp(*arguments: str) -> None:
    command = [*BEEXP, *arguments]
    print("+", " ".join(command[2:]), flush=True)
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)


def run(args) -> None:
    """Every method at every level on every map; then, for each of ``--noisy-seeds``, the thesis
    learner trained at ``moderate`` (in ``--train-store``: a store of its own, so that
    ``method=model`` in the study's store keeps playing the shipped network) and its ``best.pt``
    in every cell."""
    from beexp.experiment.store import Store

    maps = {m: MAPS[m] for m in args.maps.split(",")}
    common = (f"episodes={args.episodes}", f"workers={args.workers}", "progress=false",
              f"store.root={args.store}")  # fmt: skip
    for map_name, env in maps.items():
        for level, presets in LEVELS.items():
            for method in (m for m in args.methods.split(",") if m):  # "": the networks only
                folder = f"outputs/noise-study/{map_name.replace(' ', '_')}-{level}-{method}"
                beexp("eval", f"method={method}", *env, *presets, *common,
                      f"hydra.run.dir={folder}")  # fmt: skip
    for seed in (int(s) for s in args.noisy_seeds.split(",")) if args.noisy_seeds else ():
        beexp("train", *NOISY_TRAINING, f"seed={seed}", f"store.root={args.train_store}",
              f"hydra.run.dir=outputs/noise-study/train-moderate-{seed}")  # fmt: skip
        run_id = noisy_run_id(seed, args.train_store)
        best = Store(args.train_store).best_checkpoint(run_id)
        for map_name, env in maps.items():
            for level, presets in LEVELS.items():
                folder = f"outputs/noise-study/{map_name.replace(' ', '_')}-{level}-{run_id}"
                beexp("eval", "method=model", f"checkpoint={best}", *env, *presets, *common,
                      f"hydra.run.dir={folder}")  # fmt: skip


def export(args) -> None:
    """The store's episode rows (the columns of :data:`COLUMNS`) as one small file; with
    ``--decisions-store``, that store's decision accuracy through the episodes, binned by
    motion step (:func:`accuracy_by_step`), as a second."""
    from beexp.experiment.store import Store
    from beexp.files import write_atomic

    episodes = Store(args.store).load("episodes")[list(COLUMNS)]
    if args.keep:
        import pandas as pd

        episodes = extended(pd.read_parquet(args.keep), episodes)
    frame = episodes.sort_values(["env", "method", "episode"])
    write_atomic(Path(args.out), frame.reset_index(drop=True))
    print(f"{len(frame)} episodes of {frame['method'].nunique()} labels -> {args.out}")
    if args.decisions_store:
        decisions = Store(args.decisions_store).load("decisions")
        envs = Store(args.decisions_store).load("episodes")[["run_id", "env"]].drop_duplicates()
        binned = accuracy_by_step(decisions.merge(envs, on="run_id"))
        out = Path(args.out).with_name(ACCURACY_BY_STEP)
        write_atomic(out, binned)
        print(f"{len(binned)} rows of decision accuracy -> {out}")


def extended(kept, played):
    """The rows of an earlier episodes file (``kept``) whose label and env ``played`` has none
    of, and every row of ``played``: a re-played (method, env) cell replaces the earlier one
    whole, a new one is added (:func:`beexp.analysis.result_files.extended`)."""
    from beexp.analysis import result_files

    return result_files.extended(kept, played, ["method", "env"], COLUMNS)


ACCURACY_BY_STEP = "accuracy_by_step.parquet"
STEP_BIN = 50  # motion steps per bin of the accuracy through an episode


def accuracy_by_step(decisions):
    """Per method, env and bin of :data:`STEP_BIN` motion steps (the decision's ``step``: 0-50
    in the first bin, a decision that has not moved the robot yet among them, then 51-100, …;
    ``first_step`` 1, 51, …): the decisions in the bin and their mean ``misclassified`` and
    ``unsafe_free`` shares (the belief after each decision)."""
    bins = (decisions["step"] - 1).clip(lower=0) // STEP_BIN * STEP_BIN
    grouped = decisions.assign(first_step=bins + 1).groupby(["method", "env", "first_step"])
    out = grouped.agg(decisions=("step", "size"), misclassified=("misclassified", "mean"),
                      unsafe_free=("unsafe_free", "mean"))  # fmt: skip
    return out.reset_index()


def preset_settings(presets) -> dict[str, float]:
    """The env settings a level's presets set (``conf/noise/*.yaml``, ``conf/pose/*.yaml``)."""
    import yaml

    from beexp.experiment.config import builtin_config_dir

    out = {}
    for preset in presets:
        group, name = preset.split("=")
        text = (builtin_config_dir() / group / f"{name}.yaml").read_text()
        out.update(yaml.safe_load(text) or {})
    return {k: float(v) for k, v in out.items()}


def level_of(env_label: str) -> tuple[str, str]:
    """(map, level) of an env label: the map by its env name, the level whose presets set
    exactly the noise and pose settings the label names."""
    from beexp.experiment.jobs import env_label_overrides
    from beexp.sim.uncertainty import UNCERTAINTY_SETTINGS

    name, overrides = env_label_overrides(env_label)
    pairs = (o.split("=") for o in overrides)
    settings = {k: float(v) for k, v in pairs if k in UNCERTAINTY_SETTINGS}
    level = next(lv for lv, presets in LEVELS.items() if preset_settings(presets) == settings)
    return ("unseen offices" if name == "office_random" else "office"), level


def method_of(label: str) -> str:
    """A stored label's row name in the tables: a shipped network by its method
    (``model@shipped`` → ``model``), any other network by its label (``model@<training run>``,
    e.g. the learner trained under noise)."""
    base, _, tag = label.partition("@")
    return base if tag == "shipped" else label


def paired(part, method: str, baseline: str, column: str) -> str:
    """Mean paired difference method − baseline of ``column`` over the episodes both played,
    with its BCa 95 % interval (resampled from a fixed seed per pair, so that a row's interval
    does not depend on the other rows of its table)."""
    import numpy as np

    from beexp.analysis.stats import bca_mean_ci

    rng = np.random.default_rng(0)
    a = part[part["method"] == method].set_index("episode")[column]
    b = part[part["method"] == baseline].set_index("episode")[column]
    d = (a - b).dropna()
    lo, hi = bca_mean_ci(d.to_numpy(), rng, n_resamples=4000)
    return f"{d.mean():+.1f} [{lo:+.1f}, {hi:+.1f}]"


def tables(args) -> None:
    import pandas as pd

    episodes = pd.read_parquet(args.episodes)
    where = episodes["env"].map(level_of)
    episodes = episodes.assign(map=[m for m, _ in where], level=[lv for _, lv in where],
                               method=episodes["method"].map(method_of))  # fmt: skip
    episodes["success"] = 100.0 * (episodes["outcome"] == "success")
    trained = episodes["method"].str.contains("@")  # networks of a training run: their own table
    study = episodes[~trained]
    for map_name, by_map in study.groupby("map", sort=False):
        for level in LEVELS:
            part = by_map[by_map["level"] == level]
            if part.empty:
                continue
            part = paired_rows(part)
            common = part["episode"].nunique()
            print(f"\n### {map_name}, noise {level} ({common} paired episodes; mean; "
                  "Δ: paired mean difference of steps, BCa 95 %)\n")  # fmt: skip
            heads = [h for h, _ in FIGURES.values()]
            print("| method | " + " | ".join(heads) + " | success % | Δ vs "
                  + " | Δ vs ".join(BASELINES) + " |")  # fmt: skip
            print("|" + " --- |" * (len(heads) + 2 + len(BASELINES)))
            means = part.groupby("method").mean(numeric_only=True).sort_values("steps")
            for method, row in means.iterrows():
                cells = [f"{row[c] * scale:.{3 if c == 'pose_error_m' else 1}f}"
                         for c, (_, scale) in FIGURES.items()]  # fmt: skip
                ok = (part.loc[part["method"] == method, "outcome"] == "success").mean()
                deltas = [paired(part, method, b, "steps") if method != b else "—"
                          for b in BASELINES]  # fmt: skip
                print(f"| {method} | " + " | ".join(cells) + f" | {100 * ok:.1f} | "
                      + " | ".join(deltas) + " |")  # fmt: skip
        ranks = (by_map[by_map.groupby(["level", "episode"])["method"].transform("nunique")
                        == by_map["method"].nunique()]
                 .groupby(["level", "method"])["steps"].mean().unstack("level"))  # fmt: skip
        print(f"\n### {map_name}: mean steps by level, and each method's rank (1 = fewest)\n")
        present = [lv for lv in LEVELS if lv in ranks.columns]
        ranks = ranks[present].sort_values(present[0])
        print("| method | " + " | ".join(f"{lv} (rank)" for lv in ranks.columns) + " |")
        print("|" + " --- |" * (len(ranks.columns) + 1))
        order = ranks.rank()
        for method, row in ranks.iterrows():
            cells = [f"{row[lv]:.1f} ({order.loc[method, lv]:.0f})" for lv in ranks.columns]
            print(f"| {method} | " + " | ".join(cells) + " |")
    links(study)
    success_at(study, "high")
    outcomes(study.sort_values(["map", "level", "outcome"], key=_order))
    against_shipped(episodes.sort_values(["map", "level"], key=_order, kind="stable"))
    over_seeds(episodes)
    binned = Path(args.episodes).with_name(ACCURACY_BY_STEP)
    if binned.is_file():
        accuracy_through_episodes(pd.read_parquet(binned))


def paired_rows(part):
    """The rows of ``part`` (one map and level) on the episodes every method of it played."""
    common = set.intersection(*part.groupby("method")["episode"].agg(set))
    return part[part["episode"].isin(common)]


def _cells(study):
    """The (map, level) cells of the study in table order, each on the episodes every method
    played there."""
    for (map_name, level), part in sorted(
        study.groupby(["map", "level"], sort=False), key=lambda item: list(LEVELS).index(item[0][1])
    ):
        yield map_name, level, paired_rows(part)


def links(study) -> None:
    """The paired differences of steps of :data:`LINKS` in every cell: whether the α ordering
    and the rules' order hold where the tables' baselines do not say."""
    cells = sorted(_cells(study), key=lambda cell: cell[0] != "office")
    print("\n### Paired differences of steps, first − second (mean, BCa 95 %)\n")
    print("| first − second | " + " | ".join(f"{m}, {lv}" for m, lv, _ in cells) + " |")
    print("|" + " --- |" * (len(cells) + 1))
    for first, second in LINKS:
        values = [paired(part, first, second, "steps") if {first, second} <= set(part["method"])
                  else "—" for _, _, part in cells]  # fmt: skip
        if any(v != "—" for v in values):
            print(f"| {first} − {second} | " + " | ".join(values) + " |")


def success_at(study, level: str) -> None:
    """Every method's success rate at ``level`` with its paired difference (points) against
    the :data:`BASELINES` on the same episodes."""
    cells = sorted((c for c in _cells(study) if c[1] == level), key=lambda c: c[0] != "office")
    if not cells:
        return
    print(f"\n### Success at noise {level} (%, and the paired difference in points against "
          "the baselines, BCa 95 %)\n")  # fmt: skip
    heads = [
        f"{m}: {h}" for m, _, _ in cells for h in ("success %", *(f"Δ vs {b}" for b in BASELINES))
    ]
    print("| method | " + " | ".join(heads) + " |")
    print("|" + " --- |" * (len(heads) + 1))
    for method in sorted(set(study["method"])):
        row = []
        for _, _, part in cells:
            row.append(f"{part.loc[part['method'] == method, 'success'].mean():.1f}")
            row += [paired(part, method, b, "success") if b in set(part["method"]) - {method}
                    else "—" for b in BASELINES]  # fmt: skip
        print(f"| {method} | " + " | ".join(row) + " |")


def against_shipped(episodes) -> None:
    """Each trained network that is not shipped (a ``model@<training run>`` row, e.g. the
    learner trained under noise) against the shipped network of its method and the
    :data:`BASELINES`, per map and level, on the episodes all of them played: mean steps,
    success and the paired differences of steps (:func:`paired`)."""
    methods = set(episodes["method"])
    for label in sorted(m for m in methods if "@" in m and m.partition("@")[0] in methods):
        shipped = label.partition("@")[0]
        print(f"\n### {label} against the shipped {shipped} (mean over the paired episodes; "
              f"Δ: paired mean difference of steps, BCa 95 %)\n")  # fmt: skip
        print("| map | level | episodes | steps | success % | shipped steps | shipped success % "
              f"| Δ vs {shipped} | Δ vs " + " | Δ vs ".join(BASELINES) + " |")  # fmt: skip
        print("|" + " --- |" * (8 + len(BASELINES)))
        for (map_name, level), part in episodes.groupby(["map", "level"], sort=False):
            rows = part[part["method"].isin([label, shipped, *BASELINES])]
            if not {label, shipped} <= set(rows["method"]):
                continue
            rows = paired_rows(rows)
            steps = rows.groupby("method")["steps"].mean()
            ok = (rows["outcome"] == "success").groupby(rows["method"]).mean() * 100
            deltas = [paired(rows, label, other, "steps") if other in steps else "—"
                      for other in (shipped, *BASELINES)]  # fmt: skip
            print(f"| {map_name} | {level} | {rows['episode'].nunique()} | {steps[label]:.1f} | "
                  f"{ok[label]:.1f} | {steps[shipped]:.1f} | {ok[shipped]:.1f} | "
                  + " | ".join(deltas) + " |")  # fmt: skip


def over_seeds(episodes) -> None:
    """Each group of training seeds of one configuration (``model@<run>`` rows of two or more
    runs, :func:`beexp.analysis.verdict.seed_groups`: the learner trained under noise over its
    seeds) per map and level, against the shipped network of its method and the
    :data:`BASELINES` (:func:`beexp.analysis.verdict.group_verdict`, each seed a row too):
    the interquartile mean of steps relative to the shipped network's on the same episode,
    with a 95 % interval that redraws seeds and episodes, and the probability of fewer steps.
    An episode that the shipped network ends before its first motion step (no reachable
    frontier in the first scan, the same for every method) has no relative score: left out."""
    import pandas as pd

    from beexp.analysis.verdict import group_verdict, markdown, seed_groups

    ordered = episodes.sort_values(["map", "level"], key=_order, kind="stable")
    for name, labels in seed_groups(set(episodes["method"])).items():
        shipped = name.partition("[")[0]
        baselines = [b for b in (shipped, *BASELINES) if b in set(episodes["method"])]
        if shipped not in baselines:
            continue
        print(f"\n### {name} over its seeds, against the shipped {shipped} (steps: the mean of "
              f"the seeds' means; IQM of steps / {shipped}'s on the same episode, 95 % "
              "stratified bootstrap over seeds and episodes)\n")  # fmt: skip
        cells = []
        for (map_name, level), part in ordered.groupby(["map", "level"], sort=False):
            if not set(labels) <= set(part["method"]) or shipped not in set(part["method"]):
                continue
            unmoved = part.loc[(part["method"] == shipped) & (part["steps"] == 0), "episode"]
            part = part[~part["episode"].isin(unmoved)]
            played = [b for b in baselines if b in set(part["method"])]
            table = group_verdict(part, {name: labels}, played, per_seed=True)
            cells.append(table.drop(columns="env").assign(map=map_name, level=level))
        if cells:
            table = pd.concat(cells, ignore_index=True)
            print(markdown(table[["map", "level", *table.columns[:-2]]]), end="")


def accuracy_through_episodes(binned) -> None:
    """The belief's misclassified share after the decisions in each bin of motion steps, per
    map, level and method (:func:`accuracy_by_step`)."""
    where = binned["env"].map(level_of)
    binned = binned.assign(map=[m for m, _ in where], level=[lv for _, lv in where],
                           method=binned["method"].map(method_of))  # fmt: skip
    for (map_name, level), part in binned.groupby(["map", "level"], sort=False):
        if level == "none":
            continue  # the exact sensor's belief is exactly right: 0 throughout
        table = part.pivot(index="first_step", columns="method", values="misclassified")
        counts = part.pivot(index="first_step", columns="method", values="decisions")
        print(f"\n### {map_name}, noise {level}: misclassified % of the known cells after "
              f"the decisions ending in each {STEP_BIN} motion steps (decisions)\n")  # fmt: skip
        print("| motion steps | " + " | ".join(table.columns) + " |")
        print("|" + " --- |" * (len(table.columns) + 1))
        for first, row in table.iterrows():
            cells = [f"{100 * row[m]:.1f} ({counts.loc[first, m]:.0f})" if row[m] == row[m]
                     else "—" for m in table.columns]  # fmt: skip
            print(f"| {0 if first == 1 else first}–{first + STEP_BIN - 1} | "
                  + " | ".join(cells) + " |")  # fmt: skip


def _order(column):
    """Sort keys: the levels in :data:`LEVELS` order, everything else as it is."""
    return column.map(list(LEVELS).index) if column.name == "level" else column


def outcomes(episodes) -> None:
    """How the episodes of each map and level ended, over every method: the count of each
    outcome with its mean steps and final coverage."""
    print("\n### How the episodes ended (every method; mean steps and final coverage)\n")
    print("| map | level | outcome | episodes | steps | coverage % | correct coverage % |")
    print("|" + " --- |" * 7)
    groups = episodes.groupby(["map", "level", "outcome"], sort=False)
    for (map_name, level, outcome), part in groups:
        print(f"| {map_name} | {level} | {outcome} | {len(part)} | {part['steps'].mean():.1f} | "
              f"{100 * part['final_coverage'].mean():.1f} | "
              f"{100 * part['correct_coverage'].mean():.1f} |")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    study = sub.add_parser("run")
    study.add_argument("--store", default="runs-noise")
    study.add_argument("--episodes", type=int, default=100)
    study.add_argument("--methods", default=",".join(METHODS))
    study.add_argument("--maps", default=",".join(MAPS))
    study.add_argument("--workers", type=int, default=1)
    study.add_argument("--noisy-seeds", default="", help="seeds of the learner trained noisy")
    study.add_argument("--train-store", default="runs-noise-train")
    dump = sub.add_parser("export")
    dump.add_argument("--store", default="runs-noise")
    dump.add_argument("--out", default=str(EPISODES))
    dump.add_argument(
        "--keep",
        default=None,
        help="an earlier episodes file: its cells the store did not play are kept",
    )
    dump.add_argument(
        "--decisions-store",
        default=None,
        help="a store whose decision rows give the accuracy through the episodes",
    )
    show = sub.add_parser("tables")
    show.add_argument("--episodes", default=str(EPISODES))
    args = parser.parse_args()
    {"run": run, "export": export, "tables": tables}[args.command](args)


if __name__ == "__main__":
    main()
