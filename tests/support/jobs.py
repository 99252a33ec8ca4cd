"""Configs and jobs composed as the CLI composes them."""

from __future__ import annotations


def compose_config(app: str, *overrides: str):
    """(config, group choices) of ``beexp <app> <overrides>``, composed as the CLI does."""
    from beexp.experiment.jobs import compose

    return compose(app, overrides)


def compose_job(app: str, *overrides: str):
    """The validated EvalJob/TrainJob ``beexp <app> <overrides>`` would run (as the CLI)."""
    from beexp.experiment.jobs import compose_job as build

    return build(app, *overrides)
