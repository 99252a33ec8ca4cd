"""Every analysis of thesis §5 in order, written into a staging folder with the report.

:func:`check_request` validates what depends on the data (reference, snapshot method and
episode, metrics) before anything is written; :func:`build` makes every table and figure and
``report.md``. Items whose inputs are missing (no multi-α method, no training table, a model
without checkpoint) are skipped with a note in the report.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import yaml

from beexp.analysis import figures, sections, snapshot, tables
from beexp.analysis.config import FiguresSchema
from beexp.analysis.data import StoreData, resolve_method
from beexp.analysis.output import Staging, save_figure, write_table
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
    path = checkpoint or snapshot.eval_checkpoint(rows.iloc[0])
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
    if settings.bounds is not None:
        tables.load_bounds(settings.bounds)  # a folder without bound episodes: refused now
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


# The sections of :func:`build`, in order: a progress bar counts them.
SECTIONS = (
    "comparison", "time to coverage", "α composition", "training", "seeds", "agreement",
    "snapshot", "report",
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
    if settings.bounds is not None and request.reference is not None:
        bound = tables.bound_table(
            tables.load_bounds(settings.bounds),
            episodes,
            request.reference,
            settings.bootstrap.resamples,
            settings.bootstrap.confidence,
            settings.seed,
        )
        section.table(bound, write_table(bound, staging))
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

    sections.schedule_section(settings, data, report, staging, fmt)
    done("α composition")
    sections.training_section(settings, data, report, staging, fmt)
    done("training")
    sections.seeds_section(settings, data, request, report, staging, fmt)
    done("seeds")
    sections.agreement_section(request, data, report, staging, fmt)
    done("agreement")
    sections.snapshot_section(settings, data, request, report, staging, fmt, result)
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
