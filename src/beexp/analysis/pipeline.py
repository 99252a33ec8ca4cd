"""Every analysis of thesis §5 in order, written into a staging folder with the report.

:func:`check_request` validates what depends on the data (reference, snapshot method and
episode, metrics) before anything is written; :func:`build` makes every table and figure and
``report.md``. Items whose inputs are missing (no multi-α method, no training table, a model
without checkpoint) are skipped with a note in the report.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from beexp.analysis import agreement, figures, schedule, snapshot, tables, training
from beexp.analysis.config import FiguresSchema
from beexp.analysis.data import StoreData, resolve_method
from beexp.analysis.output import Staging, safe_name, save_figure, write_table
from beexp.analysis.report import Report
from beexp.errors import BeexpError


@dataclass
class Request:
    """What :func:`check_request` resolved from the settings and the data."""

    reference: str | None
    reference_reason: str
    snapshot_method: str | None
    snapshot_note: str | None
    overrides: list[str] = field(default_factory=list)
    agreement_method: str | None = None


@dataclass
class Result:
    """What :func:`build` made: warnings for the command line (the report has the notes)."""

    warnings: list[str] = field(default_factory=list)


def _replayable(data: StoreData, method: str, checkpoint: str | None) -> bool:
    """The method has a run config to replay (and, for a model, a checkpoint to load)."""
    if data.runs is None:
        return False
    rows = data.runs[data.runs["method"] == method]
    if rows.empty:
        return False
    try:
        _, _, policy = snapshot.run_settings(rows.iloc[0]["config"])
    except (BeexpError, TypeError, ValueError, AttributeError, yaml.YAMLError):
        return False
    if policy != "model":
        return True
    path = checkpoint or snapshot.run_checkpoint(rows.iloc[0])
    return path is not None and Path(path).is_file()


def check_request(settings: FiguresSchema, data: StoreData, overrides: list[str]) -> Request:
    """Resolve and check the data-dependent settings; raises a one-line BeexpError."""
    episodes = data.episodes
    for metric in settings.paired.metrics:
        if metric not in episodes or not pd.api.types.is_numeric_dtype(episodes[metric]):
            raise BeexpError(
                f"paired.metrics: {metric!r} is not a numeric episodes column "
                f"(e.g. steps, return, path_m)"
            )
    agreement_method = _analysed("agreement.method", settings.agreement.method, data.methods)
    reference, reason = tables.choose_reference(episodes, data.methods, settings.reference)
    given = {o.partition("=")[0].lstrip("+~") for o in overrides}
    method = _analysed("snapshot.method", settings.snapshot.method, data.methods)
    note = None
    if method is None and settings.snapshot.enabled:
        replayable = [m for m in data.methods if _replayable(data, m, settings.snapshot.checkpoint)]
        if replayable:
            method = replayable[0]
        else:
            note = (
                "Snapshot skipped: no analysed method can be replayed (no run config, or a model "
                "without checkpoint)."
            )
    if method is not None and "snapshot.episode" in given:
        have = episodes.loc[episodes["method"] == method, "episode"]
        if settings.snapshot.episode not in set(have):
            raise BeexpError(
                f"snapshot.episode={settings.snapshot.episode}: {method} has episodes "
                f"{have.min()}..{have.max()} in the store"
            )
    return Request(reference, reason, method, note, list(overrides), agreement_method)


def _analysed(setting: str, name: str | None, methods: list[str]) -> str | None:
    """The analysed method label ``name`` means (None stays None); one line if there is none."""
    if name is None:
        return None
    found = resolve_method(name, methods)
    if found is None:
        raise BeexpError(f"{setting}={name}: not among the analysed methods ({', '.join(methods)})")
    return found


# The sections of :func:`build`, in order: a progress bar counts them (#11).
SECTIONS = (
    "comparison", "time to coverage", "α composition", "training", "agreement", "snapshot",
    "report",
)  # fmt: skip


def build(
    settings: FiguresSchema, data: StoreData, request: Request, staging: Staging, progress=None
) -> Result:
    """Write every table, figure and ``report.md`` into ``staging``.

    ``progress``: a bar (:func:`beexp.experiment.progress.progress_bar`, ``total=len(SECTIONS)``)
    advanced
    once per section of :data:`SECTIONS` as it is done; None: no progress reporting.
    """

    def done(section: str) -> None:
        if progress is not None:
            following = SECTIONS.index(section) + 1
            progress.set_postfix_str(
                SECTIONS[following] if following < len(SECTIONS) else "", refresh=False
            )
            progress.update()

    result = Result()
    report = Report("beexp figures: thesis §5 from the result store")
    report.notes.extend(data.notes)
    fmt = dict(formats=tuple(settings.formats), dpi=settings.dpi)
    episodes, methods = data.episodes, data.methods

    overview = report.section("Store")
    command = " ".join(["beexp figures", *request.overrides])
    overview.text(
        f"Made by `{command}` (bootstrap seed {settings.seed}, "
        f"{settings.bootstrap.resamples} resamples, {round(100 * settings.bootstrap.confidence)} % "
        "intervals), from the store only."
    )
    counts = episodes.groupby("method").agg(n=("episode", "size"), run_id=("run_id", "first"))
    overview.text(
        f"Store `{data.root}`: {len(methods)} method(s), "
        + ", ".join(
            f"{m} ({counts.at[m, 'n']} episodes, `{counts.at[m, 'run_id']}`)" for m in methods
        )
        + "."
    )
    if len(set(counts["n"])) > 1:
        report.notes.append(
            "Methods have different episode counts; paired comparisons use the common episodes."
        )
    _note_env_differences(data, report)

    # Table 5.1 and the paired comparisons.
    section = report.section("Method comparison (Table 5.1)")
    table = tables.comparison_table(episodes, methods, settings.bootstrap.confidence)
    section.table(table, write_table(table, staging))
    if request.reference is not None:
        paired = tables.paired_comparison(
            episodes,
            methods,
            request.reference,
            settings.paired.metrics,
            settings.bootstrap.resamples,
            settings.bootstrap.confidence,
            settings.seed,
        )
        section.table(paired, write_table(paired, staging))
        report.notes.append(f"Reference method: {request.reference} ({request.reference_reason}).")
        mismatched = int(paired.data["mismatched"].sum()) if len(paired.data) else 0
        if mismatched:
            message = (
                f"{mismatched} episode pairs differ in reset seed or start cell: those methods "
                "were not run on the same episodes (different seed or env), so their pairing is "
                "not valid."
            )
            report.notes.append(message)
            result.warnings.append(message)
    else:
        report.notes.append(f"Paired comparison skipped: {request.reference_reason}.")
    done("comparison")

    # Time to coverage (Fig. 5.4).
    section = report.section("Time to coverage (Fig. 5.4)")
    table = tables.time_to_coverage_table(episodes, methods)
    section.table(table, write_table(table, staging))
    censored = int(table.data[[c for c in table.data if c.endswith("_censored")]].to_numpy().sum())
    figure = figures.time_to_coverage_cdf(episodes, methods)
    section.figure(
        save_figure(figure, staging, "time_to_coverage_cdf", **fmt),
        "CDF of motion steps to 50/90/95/98 % coverage (Fig. 5.4a); censored episodes keep the "
        "curve below 1, their count is in the legend.",
    )
    figure = figures.time_to_coverage_violin(episodes, methods)
    section.figure(
        save_figure(figure, staging, "time_to_coverage_violin", **fmt),
        "Violins of motion steps to each threshold (Fig. 5.4b); censored episodes excluded, "
        "their count in brackets.",
    )
    report.notes.append(
        f"Censoring: {censored} (episode, threshold) pairs never reached the threshold; they are "
        "counted in the CDFs (plateau below 1) and excluded from the violins."
    )
    done("time to coverage")

    _schedule_section(settings, data, report, staging, fmt)
    done("α composition")
    _training_section(settings, data, report, staging, fmt)
    done("training")
    _agreement_section(request, data, report, staging, fmt)
    done("agreement")
    _snapshot_section(settings, data, request, report, staging, fmt, result)
    done("snapshot")

    staging.path("report.md").write_text(report.render(), encoding="utf-8")
    done("report")
    return result


def _note_env_differences(data: StoreData, report: Report) -> None:
    """Note when the runs were not made on the same env and seed (pairing then fails)."""
    if data.runs is None or "config" not in data.runs:
        return
    identities = set()
    for config in data.runs["config"]:
        try:
            parsed = yaml.safe_load(config) or {}
        except (TypeError, yaml.YAMLError):
            continue
        env = parsed.get("env") or {}
        identities.add((repr(sorted(env.items())), parsed.get("seed")))
    if len(identities) > 1:
        report.notes.append(
            "The runs differ in env settings or seed: episode i is not the same map and start "
            "for every method, so paired comparisons are not paired on the same episodes."
        )


def _schedule_section(settings, data: StoreData, report: Report, staging, fmt) -> None:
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


def _training_section(settings, data: StoreData, report: Report, staging, fmt) -> None:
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


def _agreement_section(request: Request, data: StoreData, report: Report, staging, fmt) -> None:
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


def _snapshot_section(
    settings, data: StoreData, request: Request, report, staging, fmt, result
) -> None:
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
            f"Replay matches the store: {shot.steps} motion steps, {shot.decision_steps} decisions."
        )
    else:
        message = (
            f"snapshot replay of {method} episode {index} differs from the store: "
            f"{shot.steps} steps / {shot.decision_steps} decisions replayed, "
            f"{shot.stored_steps} / {shot.stored_decision_steps} stored (code or config changed "
            "since the run?)"
        )
        section.note("Warning: " + message)
        result.warnings.append(message)
