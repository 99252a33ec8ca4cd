"""The report sections after the comparison and the coverage times: the α composition
(Fig. 5.5), training curves, training-seed groups, α agreement and the snapshot (Fig. 5.3),
each written into the
staging folder and the report by :func:`beexp.analysis.pipeline.build` (``request`` and
``result`` are its :class:`~beexp.analysis.pipeline.Request` and ``Result``).
"""

from __future__ import annotations

import numpy as np

from beexp.analysis import agreement, figures, schedule, snapshot, training, verdict
from beexp.analysis.aggregate import performance_profile, performance_profile_interval
from beexp.analysis.data import StoreData, load_runs
from beexp.analysis.output import Table, safe_name, save_figure, write_table
from beexp.analysis.report import Report
from beexp.errors import BeexpError


def schedule_section(settings, data: StoreData, report: Report, staging, fmt) -> None:
    section = report.section("Risk schedule: α composition per step bin (Fig. 5.5)")
    if data.decisions is None:
        return
    multi = schedule.multi_alpha_methods(data.decisions, data.methods)
    if not multi:
        report.notes.append(
            "α composition skipped: no analysed method uses more than one α "
            "(e.g. model, random_alpha)."
        )
        return
    level = settings.composition.confidence
    trend_rows = []
    for method in multi:
        decisions = data.decisions[data.decisions["method"] == method]
        target = schedule.target_alpha(decisions, settings.composition.target_alpha)
        composition = schedule.alpha_composition(decisions, settings.composition.bin_steps, level)
        if not np.isclose(composition["alpha"], target).any():
            report.notes.append(f"{method}: never uses α = {target:g}; its composition is skipped.")
            continue
        fit = None
        try:
            fit = schedule.alpha_trend(decisions, target)
            trend_rows.append(schedule.trend_row(method, target, fit, level))
            if not fit.converged:
                report.notes.append(f"{method}: the logistic fit did not converge (separation?).")
        except ValueError as exc:
            report.notes.append(f"{method}: logistic trend skipped ({exc}).")
        table = schedule.composition_table(method, composition, target)
        section.table(table, write_table(table, staging))
        figure = figures.alpha_composition_figure(method, composition, target, fit, level)
        section.figure(
            save_figure(figure, staging, f"alpha_composition_{method}", **fmt),
            f"{method}: α composition per {settings.composition.bin_steps}-step bin, step- and "
            f"episode-weighted, Wilson intervals, logistic Pr(α = {target:g} | step) (Fig. 5.5).",
        )
    if trend_rows:
        table = schedule.trend_table(trend_rows)
        section.table(table, write_table(table, staging))
    report.notes.append(
        "α composition: a decision taken after s motion steps is binned at step s + 1; the "
        "episode-weighted Wilson interval uses the number of episodes in the bin as n."
    )


def training_section(settings, data: StoreData, report: Report, staging, fmt) -> None:
    section = report.section("Training (Fig. 5.2, 5.3, 5.6)")
    if data.training is None:
        report.notes.append("Training curves skipped: the store has no training table.")
        return
    frame = data.training
    needed = {"method", "ablation", "episode", "steps", "return", "run_id"}
    if not needed <= set(frame.columns):
        report.notes.append(
            "Training curves skipped: the training table lacks "
            f"{', '.join(sorted(needed - set(frame.columns)))}."
        )
        return
    window = settings.training.window
    table = training.training_table(frame, window)
    section.table(table, write_table(table, staging))
    for column, name, thesis in (
        ("steps", "training_steps", "5.2"),
        ("return", "training_return", "5.3"),
    ):
        curves = training.training_curves(frame, column, ["method", "ablation"], window)
        greedy = training.validation_points(frame, f"eval_{column}", ["method", "ablation"])
        figure = figures.training_figure(
            curves,
            column,
            f"Training: {column} per episode ({window}-episode moving average)",
            validation=greedy,
        )
        section.figure(
            save_figure(figure, staging, name, **fmt),
            f"{column.capitalize()} per training episode, faint raw, bold {window}-episode "
            f"trailing moving average of the ε-greedy episodes (Fig. {thesis})"
            + (", dots: the greedy validation on fixed episodes." if len(greedy) else "."),
        )
    curves = training.training_curves(frame, "steps", "ablation", window)
    figure = figures.training_figure(
        curves,
        "steps (smoothed)",
        f"Ablation: smoothed steps per episode (window {window})",
        raw=False,
    )
    section.figure(
        save_figure(figure, staging, "training_ablation", **fmt),
        f"Smoothed steps per training episode for each ablation (Fig. 5.6), window {window}.",
    )


PROFILE_TAUS = np.linspace(0.5, 1.5, 101)  # speed-ups over the reference, 1 = a tie


def seeds_section(settings, data: StoreData, request, report: Report, staging, fmt) -> None:
    """Each group of training seeds of one configuration (:func:`verdict.seed_groups`) and
    every seed on its own, against the reference and ``seeds.baselines``: IQM of relative
    steps with intervals over runs × episodes, P(improvement), and per env the performance
    profiles of the groups and baselines."""
    section = report.section("Training seeds: IQM, probability of improvement, profiles")
    groups = verdict.seed_groups(data.methods, load_runs(data.root))
    if not groups:
        report.notes.append(
            "Seed groups skipped: no method has evaluations of two or more training runs "
            "(labels method@run of one training configuration)."
        )
        return
    if request.reference is None:
        report.notes.append("Seed groups skipped: no reference method.")
        return
    grouped = {label for labels in groups.values() for label in labels}
    baselines = [request.reference] + [
        b for b in settings.seeds.baselines if b in data.methods and b != request.reference
    ]
    baselines = [b for b in dict.fromkeys(baselines) if b not in grouped]
    if not baselines:
        report.notes.append(f"Seed groups skipped: the reference {request.reference} is a seed.")
        return
    episodes = data.episodes if "env" in data.episodes else data.episodes.assign(env="store")
    try:
        frame = verdict.group_verdict(
            episodes,
            groups,
            baselines,
            reps=settings.seeds.resamples,
            per_seed=True,
            seed=settings.seed,
            confidence=settings.bootstrap.confidence,
        )
    except ValueError as exc:
        report.notes.append(f"Seed groups skipped: {exc}.")
        return
    if frame.empty:
        report.notes.append("Seed groups skipped: no env where every group and baseline played.")
        return
    table = seeds_table(frame, request.reference)
    section.table(table, write_table(table, staging))
    report.notes.append(
        "Seed groups: "
        + "; ".join(f"{name} = {', '.join(labels)}" for name, labels in groups.items())
        + f". Relative steps = steps / {request.reference}'s on the same episode; the interval "
        "redraws whole runs and whole episodes, so it includes the spread between training seeds."
    )
    for env in frame["env"].unique():
        steps = verdict.paired_steps(episodes, sorted({*grouped, *baselines}), env)
        profiles = {}
        for name, labels in {**groups, **{b: [b] for b in baselines}}.items():
            speedup = (steps.loc[request.reference] / steps.loc[labels]).to_numpy(np.float64)
            lo, hi = performance_profile_interval(
                speedup,
                PROFILE_TAUS,
                np.random.default_rng(settings.seed),
                settings.seeds.resamples,
                settings.bootstrap.confidence,
            )
            profiles[name] = (PROFILE_TAUS, performance_profile(speedup, PROFILE_TAUS), lo, hi)
        figure = figures.performance_profile_figure(profiles, request.reference, env)
        section.figure(
            save_figure(figure, staging, f"performance_profile_{safe_name(env)}", **fmt),
            f"{env}: performance profiles: the share of (run, episode) pairs whose speed-up "
            f"over {request.reference} exceeds τ, with 95 % bootstrap bands over runs and "
            "episodes.",
        )


def seeds_table(frame, reference: str) -> Table:
    """The seed verdict (:func:`verdict.group_verdict` rows) as a report table."""
    data = frame.copy()
    data[["seed_min", "seed_max"]] = [
        (np.nan, np.nan) if r is None else r for r in data.pop("seed range")
    ]
    data[["iqm_lo", "iqm_hi"]] = list(data.pop("IQM 95 %"))
    text = frame.copy()
    text["steps"] = [f"{v:.1f}" for v in frame["steps"]]
    text["seed range"] = [
        "" if r is None else f"{r[0]:.1f}–{r[1]:.1f}" for r in frame["seed range"]
    ]
    text["IQM rel."] = [f"{v:.3f}" for v in frame["IQM rel."]]
    text["IQM 95 %"] = [f"[{lo:.3f}, {hi:.3f}]" for lo, hi in frame["IQM 95 %"]]
    for column in [c for c in frame.columns if c.startswith("P(")]:
        text[column] = ["" if np.isnan(v) else f"{v:.2f}" for v in frame[column].astype(float)]
    text = text.set_index("env")
    return Table(
        "seeds",
        f"Training seeds: steps relative to {reference} (IQM over runs × episodes, 95 % "
        "bootstrap over runs and episodes) and P(fewer steps than each baseline)",
        data,
        text,
    )


def agreement_section(request, data: StoreData, report: Report, staging, fmt) -> None:
    section = report.section("α agreement (Fig. 4.2)")
    if data.choices is None:
        return
    method = request.agreement_method
    choices = data.choices if method is None else data.choices[data.choices["method"] == method]
    scope = (
        "all decisions of all analysed methods pooled"
        if method is None
        else f"decisions of {method}"
    )
    matrix, n_frames = agreement.alpha_agreement(choices)
    if n_frames == 0:
        report.notes.append("α agreement skipped: no decision records the analysis α choices.")
        return
    table = agreement.agreement_table(matrix, n_frames, scope)
    section.table(table, write_table(table, staging))
    figure = figures.agreement_heatmap(matrix, n_frames, scope)
    section.figure(
        save_figure(figure, staging, "alpha_agreement", **fmt),
        f"Share of decision frames where two α pick the same candidate (Fig. 4.2), "
        f"{n_frames} frames, {scope}.",
    )


def snapshot_section(settings, data: StoreData, request, report, staging, fmt, result) -> None:
    section = report.section("Episode snapshot (Fig. 2.1)")
    if not settings.snapshot.enabled:
        report.notes.append("Snapshot skipped: snapshot.enabled=false.")
        return
    if request.snapshot_method is None:
        report.notes.append(request.snapshot_note or "Snapshot skipped.")
        return
    method, index = request.snapshot_method, settings.snapshot.episode
    episode = data.episodes[
        (data.episodes["method"] == method) & (data.episodes["episode"] == index)
    ]
    run = None if data.runs is None else data.runs[data.runs["method"] == method]
    if episode.empty or run is None or run.empty:
        report.notes.append(
            f"Snapshot skipped: {method} has no episode {index} or no run config in the store."
        )
        return
    try:
        shot = snapshot.replay_episode(
            run.iloc[0],
            episode.iloc[0],
            settings.snapshot.checkpoint,
            settings.snapshot.gif_scale,
        )
    except BeexpError as exc:
        report.notes.append(f"Snapshot of {method} skipped: {exc}")
        return
    stem = safe_name(f"snapshot_{method}_ep{index}")
    files = []
    for moment, image in (("mid", shot.mid), ("end", shot.end)):
        relative = f"figures/{stem}_{moment}.png"
        snapshot.save_png(image, staging.path(relative))
        files.append(relative)
    gif = f"figures/{stem}.gif"
    snapshot.save_gif(shot, staging.path(gif), settings.snapshot.frame_ms)

    def title(moment, info):
        steps, decisions, coverage = info
        return (
            f"{method}, episode {index}, {moment}: step {steps}, decision {decisions}, "
            f"coverage {100 * coverage:.1f} %"
        )

    figure = figures.snapshot_figure(
        [shot.mid, shot.end], [title("middle", shot.mid_info), title("end", shot.end_info)]
    )
    figure_files = save_figure(figure, staging, stem, **fmt)
    section.figure(
        figure_files + files + [gif],
        f"{method}, episode {index} replayed from the store: ground truth | belief with frontiers "
        "| occupancy probability, at mid-episode and at the end (Fig. 2.1); the GIF has one frame "
        "per decision.",
    )
    if shot.checkpoint is not None:
        section.note(f"Model replayed with checkpoint `{shot.checkpoint}`.")
    if shot.matches:
        section.note(
            f"Replay matches the store: {shot.steps} motion steps, {shot.n_decisions} decisions."
        )
    else:
        message = (
            f"snapshot replay of {method} episode {index} differs from the store: "
            f"{shot.steps} steps / {shot.n_decisions} decisions replayed, "
            f"{shot.stored_steps} / {shot.stored_n_decisions} stored (code or config changed "
            "since the run?)"
        )
        section.note("Warning: " + message)
        result.warnings.append(message)
