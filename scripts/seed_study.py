"""The seed study of docs/results.md: the thesis learner (``model``, and ``model_mixed``)
trained with several seeds on the fixed office's training starts, every seed's best and final
network and every heuristic evaluated on the held-out starts (and, where the store holds
them, on unseen generated maps), and the tables of the doc.

    python scripts/seed_study.py run --seeds 0,1,2,3,4 --store runs-seeds
    python scripts/seed_study.py export --store runs-seeds      # -> results/seeds/episodes.parquet
    python scripts/seed_study.py tables                         # the doc's tables, from that file

``run`` also trains §5.3.2's ablations of the thesis model (``--ablations``, on
``--ablation-seeds``, default 0–2: the thesis model's own seeds are the first variant's), their
best and final networks on the held-out starts, the shipped networks (``models/<method>.pt``,
the median seeds) on the held-out starts too, and evaluates every learner seed's best
network and the baselines on unseen generated maps (``--unseen``, default offices and
classrooms), and trains the configurations of :data:`TRAINED_ON` on generated maps
(``--trained-on model_office``, on ``--trained-on-seeds``), each seed's best network on the
held-out starts and the unseen envs; in the tables a configuration's runs are a seed group of
its own (``model_office[5 seeds]``):

    python scripts/seed_study.py run --methods "" --ablations "" --no-baselines \
        --trained-on model_office --store runs-office
    python scripts/seed_study.py export --store runs-office --keep results/seeds

``export --keep results/seeds`` merges the store's cells into the committed files (a
re-played (label, env) cell replaces the earlier one), so a study whose store is gone is
extended, not re-run. ``run`` is a sequence of ``beexp`` commands (printed before each runs),
so a re-run resumes a stopped training from its checkpoint and skips finished evaluations;
two run at a time (``--parallel``). Training on the fixed office draws its starts from
``env.starts=train`` (validation episodes too: ``best.pt`` is selected on them), evaluation
from ``env.starts=eval``: cells at least 1 m from every training start (docs/simulation.md,
"Starts"). ``tables`` needs only the committed files, so a reader re-derives every number
without re-running.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from beexp.sim.settings import COVERAGE_THRESHOLDS, coverage_column

BEEXP = [sys.executable, "-m", "beexp.cli"]
RUNTIME = ("train.threads=1", "progress=false")  # how a training runs, not what it trains
TRAIN = ("env=default", "env.starts=train", *RUNTIME)
EVAL = ("env=default", "env.starts=eval", "episodes=500", "workers=1", "progress=false")
BASELINES = ("alpha_0.2", "nearest_frontier", "tuned_heuristic")
TUNED = "behavioral:0.5/m^2.0"  # conf/method/tuned_heuristic.yaml
EPISODES = Path("results/seeds/episodes.parquet")
HELD_OUT = "default[starts=eval]"  # the env label of the held-out starts (EVAL)
THESIS_ABLATION = "dueling_per_coverage"  # the thesis model: conf/train.yaml's ablation
# configurations trained on generated maps (no held-out starts needed: their training, validation
# and evaluation maps come from separate seed streams), by the name their seed group gets
TRAINED_ON = {"model_office": ("method=model", "env=office_random")}
EPISODE_COLUMNS = ("method", "env", "episode", "seed", "start_row", "start_col", "steps",
                   "n_decisions", "path_m", "return", "final_coverage",
                   *(coverage_column(k) for k in COVERAGE_THRESHOLDS),  # t50 … t98
                   "outcome", "ent_per_step", "return_per_decision")  # fmt: skip


def run(command: list[str]) -> None:
    print("+", " ".join(command[2:]), flush=True)
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)


def train_run_id(method: str, seed: int, store: str, ablation: str | None = None) -> str:
    from beexp.experiment.jobs import compose_job

    extra = [f"ablation={ablation}"] if ablation else []
    return compose_job("train", f"method={method}", *extra, *TRAIN, f"seed={seed}",
                       f"store.root={store}").run_id  # fmt: skip


def trained_on_run_id(config: str, seed: int) -> str:
    """The run id of configuration ``config`` of :data:`TRAINED_ON` trained with ``seed``."""
    from beexp.experiment.jobs import compose_job

    return compose_job("train", *TRAINED_ON[config], *RUNTIME, f"seed={seed}").run_id


def heuristics() -> list[str]:
    """Every built-in method that needs no training (the method files, not a list here)."""
    from beexp.experiment.methods import available_methods, load_method

    return [m for m in available_methods() if load_method(m).policy != "model"]


def run_study(args) -> None:
    from beexp.agents.shipped import models_dir
    from beexp.experiment.store import LATEST_CHECKPOINT, Store

    seeds = [int(s) for s in args.seeds.split(",")]
    # (method, ablation or None, seed): the learners, then §5.3.2's ablations of the thesis model
    methods = [m for m in args.methods.split(",") if m]
    runs = [(m, None, s) for m in methods for s in seeds]
    if args.ablations:
        ablation_seeds = [int(s) for s in args.ablation_seeds.split(",")]
        runs += [("model", a, s) for s in ablation_seeds for a in args.ablations.split(",")]
    out = Path("outputs/seed-study")
    common = [f"store.root={args.store}"]

    def name(method, ablation, seed):
        return f"{method}-{ablation}-{seed}" if ablation else f"{method}-{seed}"

    with ThreadPoolExecutor(args.parallel) as pool:
        trainings = [[*BEEXP, "train", f"method={m}", *([f"ablation={a}"] if a else []),
                      *TRAIN, f"seed={s}", *common,
                      f"hydra.run.dir={out}/train-{name(m, a, s)}"]
                     for m, a, s in runs]  # fmt: skip
        list(pool.map(run, trainings))
        evals = [[*BEEXP, "eval", f"method={h}", *EVAL, *common,
                  f"hydra.run.dir={out}/eval-{h}"]
                 for h in ([] if args.no_baselines else heuristics())]  # fmt: skip
        for m, a, s in runs:
            run_id = train_run_id(m, s, args.store, a)
            final = Store(args.store).checkpoint_dir(run_id) / LATEST_CHECKPOINT
            for checkpoint, tag in ((run_id, "best"), (str(final), "final")):
                folder = f"hydra.run.dir={out}/eval-{name(m, a, s)}-{tag}"
                evals.append([*BEEXP, "eval", f"method={m}", f"checkpoint={checkpoint}",
                              *EVAL, *common, folder])  # fmt: skip
        for m in methods:  # the shipped network (the median seed) as shipped
            shipped = models_dir() / f"{m}.pt"
            if shipped.is_file():
                evals.append([*BEEXP, "eval", f"method={m}", f"checkpoint={shipped}", *EVAL,
                              *common, f"hydra.run.dir={out}/eval-{m}-shipped"])  # fmt: skip
        for env in args.unseen.split(",") if args.unseen else ():  # maps no seed trained on
            unseen = (f"env={env}", "episodes=500", "workers=1", "progress=false", *common)
            for h in () if args.no_baselines else BASELINES:
                evals.append([*BEEXP, "eval", f"method={h}", *unseen,
                              f"hydra.run.dir={out}/{env}-{h}"])  # fmt: skip
            for m, a, s in runs:
                if a is None:  # the ablations are compared on the held-out starts only
                    run_id = train_run_id(m, s, args.store)
                    evals.append([*BEEXP, "eval", f"method={m}", f"checkpoint={run_id}",
                                  *unseen, f"hydra.run.dir={out}/{env}-{m}-{s}"])  # fmt: skip
        list(pool.map(run, evals))
        # the configurations trained on generated maps: every seed's best network on the
        # fixed office's held-out starts and on every unseen env
        configs = [(c, s) for c in args.trained_on.split(",") if c
                   for s in (int(x) for x in args.trained_on_seeds.split(","))]  # fmt: skip
        trainings = [[*BEEXP, "train", *TRAINED_ON[c], *RUNTIME, f"seed={s}", *common,
                      f"hydra.run.dir={out}/train-{c}-{s}"] for c, s in configs]  # fmt: skip
        list(pool.map(run, trainings))
        evals = []
        for c, s in configs:
            run_id = trained_on_run_id(c, s)
            plays = [("held-out", EVAL)]
            plays += [(env, (f"env={env}", "episodes=500", "workers=1", "progress=false"))
                      for env in (args.unseen.split(",") if args.unseen else ())]  # fmt: skip
            for where, env in plays:
                evals.append([*BEEXP, "eval", "method=model", f"checkpoint={run_id}", *env,
                              *common, f"hydra.run.dir={out}/{where}-{c}-{s}"])  # fmt: skip
        list(pool.map(run, evals))


def export(args) -> None:
    """The store's eval episodes (episode rows only) and its training runs' validations as
    small files beside each other."""
    import pandas as pd

    from beexp.analysis.result_files import extended
    from beexp.experiment.store import Store
    from beexp.files import write_atomic, write_text_atomic

    def merged(frame, name, keys):
        """``frame``, with the cells of the ``--keep`` folder's file of ``name`` it has none of."""
        kept = Path(args.keep) / name if args.keep else None
        if kept is None or not kept.is_file():
            return frame
        earlier = pd.read_parquet(kept) if name.endswith(".parquet") else read_validations(kept)
        return extended(earlier, frame, keys)

    store = Store(args.store)
    runs = store.load("runs")
    episodes = store.load("episodes")
    episodes = episodes[episodes["run_id"].isin(runs.loc[runs["kind"] == "eval", "run_id"])]
    frame = merged(episodes[list(EPISODE_COLUMNS)], EPISODES.name, ["method", "env"])
    frame = frame.sort_values(["method", "env", "episode"])
    out = Path(args.out)
    write_atomic(out, frame.reset_index(drop=True))
    print(f"{len(frame)} episodes of {frame['method'].nunique()} labels -> {out}")
    decisions = store.load("decisions")
    held_out = episodes.loc[episodes["env"] == HELD_OUT, "run_id"]
    learned = decisions[decisions["method"].str.contains("@") & decisions["run_id"].isin(held_out)]
    slim = learned[["run_id", "method", "episode", "decision", "step", "alpha"]]
    slim = merged(slim, "decisions.parquet", ["method"])
    write_atomic(out.with_name("decisions.parquet"), slim.reset_index(drop=True))
    print(f"{len(slim)} decisions of the learned labels")
    training = store.load("training")
    trained = runs[runs["kind"] == "train"].drop_duplicates("run_id", keep="last")
    trained = trained[trained["status"] == "complete"]  # a run still training is left out
    seeds = dict(zip(trained["run_id"], trained["seed"], strict=True))
    columns = ["run_id", "method", "episode", "eval_steps", "eval_success"]
    validations = training.loc[
        training["eval_steps"].notna() & training["run_id"].isin(seeds), columns
    ]
    validations.insert(1, "seed", validations["run_id"].map(seeds))
    configs = {trained_on_run_id(c, seed): c for c in TRAINED_ON for seed in set(seeds.values())}
    pairs = zip(validations["run_id"], validations["method"], strict=True)
    validations["config"] = [configs.get(r, m) for r, m in pairs]
    validations = merged(validations, "validations.csv", ["run_id"])
    text = validations.sort_values(["run_id", "episode"]).to_csv(index=False)
    write_text_atomic(out.with_name("validations.csv"), text)
    print(f"{len(validations)} validations of {validations['run_id'].nunique()} runs")


def read_validations(path):
    """The validations file; a run without a ``config`` (a file written before configurations
    trained on generated maps were exported) is its method's."""
    import pandas as pd

    validations = pd.read_csv(path)
    if "config" not in validations:
        validations["config"] = validations["method"]
    return validations


def relabelled(labels, validations):
    """Method labels with the base of every training run of a :data:`TRAINED_ON`
    configuration replaced by the configuration's name (``model@<run>`` →
    ``model_office@<run>``), so that its seeds form a group of their own."""
    config_of = {}
    if validations is not None:
        named = validations[validations["config"] != validations["method"]]
        config_of = dict(zip(named["run_id"].str.removeprefix("train-"), named["config"],
                             strict=True))  # fmt: skip

    def one(label):
        base, run, _, _ = label_parts(label)
        return config_of[run] + label[len(base) :] if run in config_of else label

    return labels.map(one)


def seed_table(validations, tuned_grid=None):
    """Per training run: its best validation (the checkpoint ``best.pt`` holds: the most
    successful, then the fewest steps, then the earliest) and its final one, beside the
    heuristics on the same validation episodes (from the tuning grid's episodes: the fixed
    office's, so a configuration of :data:`TRAINED_ON`, which validates on its own maps, has
    none)."""
    import pandas as pd

    from beexp.experiment.model_source import ablation_of

    rows = []
    for run_id, part in validations.groupby("run_id"):
        part = part.sort_values("episode")
        best = part.sort_values(["eval_success", "eval_steps", "episode"],
                                ascending=[False, True, True]).iloc[0]  # fmt: skip
        row = {"method": part["config"].iloc[0], "ablation": ablation_of(run_id),
               "seed": int(part["seed"].iloc[0]),
               "run": run_id, "best validation": best["eval_steps"],
               "best at episode": int(best["episode"]) + 1,
               "final validation": part["eval_steps"].iloc[-1]}  # fmt: skip
        if tuned_grid is not None and row["method"] not in TRAINED_ON:
            same = tuned_grid[tuned_grid["seed"] == row["seed"]]
            for label, spec in (("alpha_0.2", "behavioral:0.2"),
                                ("nearest_frontier", "nearest"),
                                ("tuned_heuristic", TUNED)):  # fmt: skip
                row[label] = same.loc[same["scorer"] == spec, "steps"].mean()
        rows.append(row)
    return pd.DataFrame(rows).sort_values(["method", "ablation", "seed"])


def median_runs(table):
    """The run each configuration ships (docs/results.md, "The shipped models"): per method and
    ablation, the middle run of its seeds ordered by best validation, then final validation,
    then seed — the median seed by validation, a tie at the median going to the lower final
    validation (an even count: the lower middle)."""
    import pandas as pd

    order = ["best validation", "final validation", "seed"]
    rows = [part.sort_values(order).iloc[(len(part) - 1) // 2]
            for _, part in table.groupby(["method", "ablation"])]  # fmt: skip
    return pd.DataFrame(rows, columns=table.columns)[["method", "ablation", *order, "run"]]


def label_parts(label: str) -> tuple[str, str, str | None, str]:
    """(base, run, ablation, network) of a method label ``<base>@<run>[:<stem>]``: the training
    run id without ``train-``, the ablation it names (None for a label without a training
    run), network ``best`` or the file stem (``latest``: the final network)."""
    from beexp.experiment.model_source import ablation_of

    base, _, policy = label.partition("@")
    run, _, stem = policy.partition(":")
    return base, run, ablation_of("train-" + run), stem or "best"


def ablation_label(label: str) -> str | None:
    """The §5.3.2 variant a ``model@<run>`` label's training run names, where it is not the
    thesis model's (None for every other label)."""
    base, _, ablation, _ = label_parts(label)
    return ablation if base == "model" and ablation != THESIS_ABLATION else None


def ablation_table(episodes, validations, reps: int):
    """The four variants of §5.3.2 on the same training seeds (those every variant has; the
    thesis model's other seeds are left out), best and final networks: steps relative to
    α = 0.2 on the same episode (IQM over runs × episodes, 95 % bootstrap over runs and
    episodes), and against the thesis model's runs: the IQM difference and the probability
    that the thesis model needs fewer steps, each with its two-group bootstrap interval
    (:func:`beexp.analysis.aggregate.two_group_interval`)."""
    import numpy as np
    import pandas as pd

    from beexp.analysis.aggregate import (
        bootstrap_interval,
        iqm,
        probability_of_improvement,
        two_group_interval,
    )
    from beexp.analysis.verdict import paired_steps

    seed_of = {}  # training run (without "train-") -> its seed
    if validations is not None:
        seed_of = dict(zip(validations["run_id"].str.removeprefix("train-"),
                           validations["seed"], strict=True))  # fmt: skip

    def seed(label):
        return seed_of.get(label_parts(label)[1])

    by_variant: dict[tuple[str, str], list[str]] = {}  # (ablation, network) -> labels
    for label in sorted(episodes["method"].unique()):
        base, _, ablation, network = label_parts(label)
        if base == "model" and ablation:
            by_variant.setdefault((ablation, network), []).append(label)
    shared = set.intersection(*({seed(x) for x in labels} for labels in by_variant.values()))
    rows = []
    for network in ("best", "latest"):
        variants = sorted(v for v, n in by_variant if n == network)
        if THESIS_ABLATION not in variants:
            continue
        variants = [THESIS_ABLATION, *[v for v in variants if v != THESIS_ABLATION]]
        chosen = {v: [x for x in by_variant[(v, network)] if seed(x) in shared] for v in variants}
        labels = [x for v in variants for x in chosen[v]]
        steps = paired_steps(episodes, ["alpha_0.2", *labels], HELD_OUT)
        scores = {v: (steps.loc[chosen[v]] / steps.loc["alpha_0.2"]).to_numpy(np.float64)
                  for v in variants}  # fmt: skip
        thesis = scores[THESIS_ABLATION]
        for v in variants:
            rng = np.random.default_rng(0)
            means = steps.loc[chosen[v]].mean(axis=1)
            lo, hi = bootstrap_interval(scores[v], iqm, rng, reps)
            row = {"variant": v, "network": "best.pt" if network == "best" else "final",
                   "seeds": len(chosen[v]), "episodes": steps.shape[1],
                   "steps": f"{means.mean():.1f}",
                   "seed range": f"{means.min():.1f}–{means.max():.1f}" if len(means) > 1 else "—",
                   "IQM rel. α = 0.2": iqm(scores[v]), "95 %": f"[{lo:.3f}, {hi:.3f}]"}  # fmt: skip
            if v != THESIS_ABLATION:
                d_lo, d_hi = two_group_interval(
                    scores[v], thesis, lambda a, b: iqm(a) - iqm(b), rng, reps
                )
                better = probability_of_improvement(-thesis, -scores[v])
                p_lo, p_hi = two_group_interval(
                    -thesis, -scores[v], probability_of_improvement, rng, reps
                )
                row.update({"Δ IQM vs thesis model": f"{iqm(scores[v]) - iqm(thesis):+.3f}",
                            "Δ 95 %": f"[{d_lo:+.3f}, {d_hi:+.3f}]",
                            "P(thesis model better)": better,
                            "P 95 %": f"[{p_lo:.3f}, {p_hi:.3f}]"})  # fmt: skip
            rows.append(row)
    table = pd.DataFrame(rows)
    return table.astype(object).where(table.notna(), "—")


def trend_rows(decisions):
    """Per learned label the logistic trend of Pr(α = 5 | step) with its episode-clustered
    95 % interval and p (:func:`beexp.analysis.schedule.trend_row`), and the share of α = 5
    in the first and the last 10-step bins."""
    import pandas as pd

    from beexp.analysis import schedule

    rows = []
    for label, part in decisions.groupby("method"):
        if part["alpha"].nunique() < 2:
            continue
        fit = schedule.trend_row(label, 5.0, schedule.alpha_trend(part, 5.0))
        bins = schedule.alpha_composition(part, 10)
        bold = bins[bins["alpha"] == 5.0].sort_values("bin")
        rows.append({"label": label, "decisions": fit["n_decisions"],
                     "slope": 100 * fit["slope_per_step"],
                     "lo": 100 * fit["slope_lo_cluster"], "hi": 100 * fit["slope_hi_cluster"],
                     "p": f"{fit['slope_p_cluster']:.2g}",
                     "α = 5, steps 1–10": bold["share_step"].iloc[0],
                     "α = 5, share of all": (part["alpha"] == 5.0).mean()})  # fmt: skip
    return pd.DataFrame(rows)


def markdown_rows(frame, digits: int = 1) -> str:
    """A plain Markdown table of ``frame`` (floats rounded to ``digits``)."""
    columns = list(frame.columns)
    lines = ["| " + " | ".join(columns) + " |", "|" + " --- |" * len(columns)]
    for _, row in frame.iterrows():
        cells = [f"{v:.{digits}f}" if isinstance(v, float) else str(v) for v in row]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def tables(args) -> None:
    """Every table of docs/results.md's seed sections, from the committed files alone."""
    import pandas as pd

    from beexp.analysis.verdict import group_verdict, markdown, seed_groups

    episodes = pd.read_parquet(args.episodes)
    folder = Path(args.episodes).parent
    grid_file = Path(args.tuned)
    grid = pd.read_csv(grid_file) if grid_file.is_file() else None
    validations = None
    if (folder / "validations.csv").is_file():
        validations = read_validations(folder / "validations.csv")
        episodes["method"] = relabelled(episodes["method"], validations)
        print("\n### Training runs: validation (steps, 20 validation episodes per seed)\n")
        runs = seed_table(validations, grid)
        print(markdown_rows(runs))
        print("\n### The shipped run of each configuration: the median seed by validation\n")
        print(markdown_rows(median_runs(runs)))
    if (folder / "decisions.parquet").is_file():
        print("\n### α = 5 trend per seed (logistic, per 100 steps, clustered by episode)\n")
        decisions = pd.read_parquet(folder / "decisions.parquet")
        decisions["method"] = relabelled(decisions["method"], validations)
        print(markdown_rows(trend_rows(decisions), 3))
    variants = episodes["method"].map(ablation_label)
    learners, ablations = episodes[variants.isna()], episodes[variants.notna()]
    if len(ablations):
        print("\n### The ablations of §5.3.2 on the held-out starts (relative to alpha_0.2)\n")
        held = pd.concat([learners[learners["env"] == HELD_OUT], ablations])
        print(markdown_rows(ablation_table(held, validations, args.reps), 3))

    def verdicts(part, groups, heading: str, **options) -> None:
        """``groups`` against each baseline in turn, a table each."""
        for reference in BASELINES:
            others = [reference, *[b for b in BASELINES if b != reference]]
            print(f"\n### {heading}: relative to {reference}\n")
            print(markdown(group_verdict(part, groups, others, reps=args.reps, **options)))

    episodes = learners
    for env, part in episodes.groupby("env"):  # the held-out starts, then unseen maps
        verdicts(part, seed_groups(part["method"].unique()), env, per_seed=args.per_seed)
    held_out = episodes[episodes["env"] == HELD_OUT]
    shipped = sorted(m for m in held_out["method"].unique() if m.endswith("@shipped"))
    if shipped:  # one network each: intervals over episodes
        verdicts(held_out, {m: [m] for m in shipped}, "The shipped networks on the held-out starts")
    print("\n### Table 5.1 on the held-out starts (a seed group: its seeds' episodes pooled)\n")
    print(table_5_1(held_out, seed_groups(held_out["method"].unique())))


def table_5_1(episodes, groups) -> str:
    """Table 5.1's columns (mean ± sample sd) and t95 for every heuristic and every seed
    group (the episodes of its seeds pooled), beside the thesis' steps."""
    from beexp.analysis.tables import comparison_summary
    from beexp.analysis.thesis import table_5_1 as thesis
    from beexp.formatting import mean_sd

    pooled = episodes.copy()
    for name, labels in groups.items():
        pooled.loc[pooled["method"].isin(labels), "method"] = name
    pooled = pooled[~pooled["method"].str.contains("@")]
    methods = list(pooled.groupby("method")["steps"].mean().sort_values().index)
    summary = comparison_summary(pooled, methods).set_index("method")
    t95 = pooled.groupby("method")["t95"].agg(["mean", "std"])
    published = thesis()
    columns = [("return", "Return"), ("steps", "Steps"), ("n_decisions", "DecSteps"),
               ("path_m", "Path m"), ("ent_per_step", "Ent/Step"),
               ("return_per_decision", "Return/Dec")]  # fmt: skip
    head = ["method", "n", "success %", *[t for _, t in columns], "t95", "thesis steps"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for method in methods:
        row = summary.loc[method]
        base = method.split("[")[0]
        cells = [method, str(int(row["n"])), f"{100 * row['success_rate']:.1f}"]
        cells += [mean_sd(row[f"{c}_mean"], row[f"{c}_sd"]) for c, _ in columns]
        cells.append(mean_sd(t95.at[method, "mean"], t95.at[method, "std"]))
        cells.append(f"{published.at[base, 'steps']:.1f}" if base in published.index else "—")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    study = sub.add_parser("run", help="train and evaluate (resumable)")
    study.add_argument("--seeds", default="0,1,2,3,4")
    study.add_argument("--methods", default="model,model_mixed")
    study.add_argument("--store", default="runs-seeds")
    study.add_argument("--parallel", type=int, default=2)
    study.add_argument(
        "--ablations",
        default="per_coverage,dueling_coverage,dueling_per_shannon",
        help="§5.3.2's variants of the thesis model beside it ('' for none)",
    )
    study.add_argument("--ablation-seeds", default="0,1,2")
    study.add_argument("--unseen", default="office_random,classroom",
                       help="generated-map envs for every seed's best network")  # fmt: skip
    study.add_argument("--trained-on", default="", help="configurations trained on generated "
                       f"maps, of: {', '.join(TRAINED_ON)}")  # fmt: skip
    study.add_argument("--trained-on-seeds", default="0,1,2,3,4")
    study.add_argument("--no-baselines", action="store_true",
                       help="play no heuristic (the committed files have them)")  # fmt: skip
    dump = sub.add_parser("export", help="the store's eval episodes to a Parquet file")
    dump.add_argument("--store", default="runs-seeds")
    dump.add_argument("--out", default=str(EPISODES))
    dump.add_argument(
        "--keep", default="", help="a folder of earlier files: their cells the store did not play"
    )
    show = sub.add_parser("tables", help="the doc's tables from the episodes file")
    show.add_argument("--episodes", default=str(EPISODES))
    show.add_argument("--tuned", default="results/tuned/default.csv", help="the tuning grid")
    show.add_argument("--reps", type=int, default=2000)
    show.add_argument("--per-seed", action="store_true", help="also every seed on its own")
    args = parser.parse_args()
    {"run": run_study, "export": export, "tables": tables}[args.command](args)


if __name__ == "__main__":
    main()
