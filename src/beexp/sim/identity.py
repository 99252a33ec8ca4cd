"""Which env settings make a run's identity (its run id, docs/simulation.md): every setting,
but those added after simulation version 2 while they hold the value that keeps the behaviour
from before them (:data:`beexp.sim.settings.NEUTRAL_SETTINGS`), so that the run ids and results
made before a setting existed stay valid."""

from __future__ import annotations

from beexp.sim.settings import NEUTRAL_SETTINGS, EnvConfig, scales_layout


def identity_settings(env_kwargs: dict) -> dict:
    """The env settings that make a run's identity: ``env_kwargs`` without the settings of
    :data:`NEUTRAL_SETTINGS` that hold their neutral value, and without
    ``cells_at_resolution_m`` when it equals the map's resolution (the same episodes as
    None), and without ``layout_cell_m`` where no layout is drawn in other cells than the
    map's (:func:`scales_layout`)."""
    resolution = env_kwargs.get("resolution_m", EnvConfig.resolution_m)

    def neutral(key, value) -> bool:
        if key == "cells_at_resolution_m" and value == resolution:
            return True
        if key == "layout_cell_m":
            return not scales_layout(env_kwargs)
        if isinstance(value, list):  # a list from a config, a tuple as the default
            value = tuple(value)
        return key in NEUTRAL_SETTINGS and value == NEUTRAL_SETTINGS[key]

    return {k: v for k, v in env_kwargs.items() if not neutral(k, v)}
