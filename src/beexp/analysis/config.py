"""``beexp figures`` settings: the structured schema of ``conf/figures.yaml`` and its composition.

Overrides are Hydra ``key=value`` strings composed onto ``conf/figures.yaml`` with Hydra's
compose API; the schema makes an unknown key or a wrongly typed value fail at composition, and
:func:`validate` checks the ranges. Every failure is a one-line :class:`BeexpError`.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field

from beexp.analysis import thesis
from beexp.errors import BeexpError
from beexp.experiment.config import StoreSchema

FORMATS = ("png", "pdf", "svg")


@dataclass
class BootstrapSchema:
    """Paired bootstrap of Table 5.1's comparisons.

    Attributes:
        resamples: bootstrap resamples of the episode pairs.
        confidence: two-sided level of every interval in the analysis.
    """

    resamples: int = 10_000
    confidence: float = 0.95


@dataclass
class PairedSchema:
    """Paired comparison against the reference; metrics: episodes columns to compare."""

    metrics: list[str] = field(default_factory=lambda: ["steps"])


@dataclass
class CompositionSchema:
    """α composition per step bin (Fig. 5.5).

    Attributes:
        bin_steps: motion steps per bin.
        target_alpha: the α of the logistic trend Pr(α = target | step); null: the largest α.
        confidence: level of the Wilson intervals and the logistic band.
    """

    bin_steps: int = 10
    target_alpha: typing.Optional[float] = None  # noqa: UP045 (OmegaConf wants Optional)
    confidence: float = 0.95


@dataclass
class AgreementSchema:
    """α agreement heatmap (Fig. 4.2); method: one method's decisions, null: all pooled."""

    method: typing.Optional[str] = None  # noqa: UP045


@dataclass
class TrainingSchema:
    """Training curves (Fig. 5.2, 5.3, 5.6); window: moving-average window in episodes."""

    window: int = 50


@dataclass
class SeedsSchema:
    """Training-seed groups (``model[5 seeds]``): IQM of steps relative to the reference with
    95 % bootstrap intervals over runs and episodes, probability of improvement and
    performance profiles (:mod:`beexp.analysis.verdict`).

    Attributes:
        baselines: the methods each group is compared with, after the reference (those in
            the analysed methods; the others are left out).
        resamples: bootstrap resamples of the intervals and the profile bands.
    """

    baselines: list[str] = field(
        default_factory=lambda: ["nearest_frontier", "alpha_0.2", "tuned_heuristic"]
    )
    resamples: int = 2000


@dataclass
class SnapshotSchema:
    """Episode snapshot (Fig. 2.1), replayed from the store.

    Attributes:
        enabled: make the snapshot at all.
        method: method to replay; null: the first analysed method that can be replayed.
        episode: episode index.
        checkpoint: model checkpoint for policy ``model`` (default: the run's own).
        frame_ms: GIF frame duration, milliseconds.
        gif_scale: GIF frames are the renders scaled by this factor (0, 1].
    """

    enabled: bool = True
    method: typing.Optional[str] = None  # noqa: UP045
    episode: int = 0
    checkpoint: typing.Optional[str] = None  # noqa: UP045
    frame_ms: int = 250
    gif_scale: float = 0.5


@dataclass
class FiguresSchema:
    """``beexp figures``: tables and figures of thesis §5 from the result store.

    Attributes:
        store: the result store (``store.root``).
        out: output folder (tables/, figures/, report.md).
        reference: method the paired comparisons use; null: ``model``, else the fixed-α method
            with the lowest mean steps.
        methods: methods to analyse, in display order; null: every method in the store.
        runs: run ids: a method with a listed run keeps only its listed runs (needed when a
            method has several); methods without a listed run are kept whole. null: all.
        env_label: keep only runs of this env (the store's env label, e.g. ``default`` or
            ``default[p_free=0.25]``); null: every env. (``env`` is the eval config group.)
        seed: seed of the bootstrap generators.
        formats: figure file formats.
        dpi: raster resolution of the figures.
        expected_methods: the methods of Table 5.1; those missing get a note in the report.
        bounds: a folder of head-room bound episodes (``results/headroom``,
            ``python -m beexp.analysis.headroom``): the clairvoyant bound's rows that pair with
            the store's episodes, as a table beside the comparison (an upper bound, never a
            method); null: none.
    """

    store: StoreSchema = field(default_factory=StoreSchema)
    out: str = "analysis"
    reference: typing.Optional[str] = None  # noqa: UP045
    methods: typing.Optional[list[str]] = None  # noqa: UP045
    runs: typing.Optional[list[str]] = None  # noqa: UP045
    env_label: typing.Optional[str] = None  # noqa: UP045
    seed: int = 0
    formats: list[str] = field(default_factory=lambda: ["png", "pdf"])
    dpi: int = 150
    expected_methods: list[str] = field(default_factory=lambda: list(thesis.METHODS))
    bounds: typing.Optional[str] = None  # noqa: UP045
    bootstrap: BootstrapSchema = field(default_factory=BootstrapSchema)
    paired: PairedSchema = field(default_factory=PairedSchema)
    composition: CompositionSchema = field(default_factory=CompositionSchema)
    agreement: AgreementSchema = field(default_factory=AgreementSchema)
    training: TrainingSchema = field(default_factory=TrainingSchema)
    seeds: SeedsSchema = field(default_factory=SeedsSchema)
    snapshot: SnapshotSchema = field(default_factory=SnapshotSchema)


def register_configs() -> None:
    """Put the schema into Hydra's ConfigStore (idempotent)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="figures_schema", node=FiguresSchema)


def known_keys(schema=FiguresSchema, prefix: str = "") -> set[str]:
    """Every settable dotted key of the schema (``out``, ``snapshot.episode``, ...)."""
    keys = set()
    for f in dataclasses.fields(schema):
        name = prefix + f.name
        keys.add(name)
        if dataclasses.is_dataclass(f.default_factory if callable(f.default_factory) else None):
            keys |= known_keys(f.default_factory, name + ".")
    return keys


def compose(overrides: list[str]) -> FiguresSchema:
    """``conf/figures.yaml`` with ``overrides`` applied, validated, as a :class:`FiguresSchema`.

    Raises:
        BeexpError: an unknown key, a bad value or a malformed override (one line).
    """
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from beexp.experiment.jobs import compose, composition_error

    keys = known_keys()
    for item in overrides:
        if item.startswith("-"):
            raise BeexpError(
                f"unknown option {item!r}: give key=value overrides, e.g. out=analysis"
            )
        key, equals, _ = item.partition("=")
        key = key.lstrip("+~")
        if equals and key not in keys:
            leaves = sorted(k for k in keys if not any(o.startswith(k + ".") for o in keys))
            raise BeexpError(f"unknown key {key!r}: allowed {', '.join(leaves)}")
    register_configs()
    try:
        cfg, _ = compose("figures", list(overrides))
        settings = OmegaConf.to_object(cfg)
    except (HydraException, OmegaConfBaseException) as exc:
        raise BeexpError(composition_error(exc, "figures")) from None
    validate(settings)
    return settings


def validate(settings: FiguresSchema) -> None:
    """Check the ranges that span no data; raises BeexpError naming the bad value."""
    s = settings
    lower_bounds = [
        ("bootstrap.resamples", s.bootstrap.resamples, 1),
        ("dpi", s.dpi, 10),
        ("composition.bin_steps", s.composition.bin_steps, 1),
        ("training.window", s.training.window, 1),
        ("snapshot.episode", s.snapshot.episode, 0),
        ("snapshot.frame_ms", s.snapshot.frame_ms, 1),
    ]
    checks = [
        (value >= low, f"{key}={value}: must be >= {low}") for key, value, low in lower_bounds
    ]
    checks += [
        (
            0 < s.snapshot.gif_scale <= 1,
            f"snapshot.gif_scale={s.snapshot.gif_scale}: must lie in (0, 1]",
        ),
        (bool(s.formats), "formats is empty: give e.g. formats=[png,pdf]"),
    ]
    for name in ("bootstrap", "composition"):
        level = getattr(settings, name).confidence
        checks.append((0 < level < 1, f"{name}.confidence={level}: must lie in (0, 1)"))
    for fmt in settings.formats:
        checks.append((fmt in FORMATS, f"formats: {fmt!r} is not one of {', '.join(FORMATS)}"))
    if settings.composition.target_alpha is not None:
        target = settings.composition.target_alpha
        checks.append((target > 0, f"composition.target_alpha={target}: must be > 0"))
    for ok, message in checks:
        if not ok:
            raise BeexpError(message)
