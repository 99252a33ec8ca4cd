"""Every shipped config composes against its schema (STYLE §7: compose every config)."""

import pytest
from omegaconf import OmegaConf

from beexp.errors import BeexpError
from beexp.experiment.config import builtin_config_dir, group_options
from beexp.experiment.methods import Method
from beexp.sim.settings import EnvConfig
from support.jobs import compose_config


def composed(app, overrides):
    return compose_config(app, *overrides)[0]


def test_the_shipped_groups_are_the_documented_ones():
    assert set(group_options("env")) == {
        "default",
        "office_open",
        "office_furnished",
        "office_random",
        "classroom",
        "mixed_random",
        "ros",
        "ros_sample",
        "ros_floor",
        "ros_tb3",
        "ros_hall",
    }
    assert set(group_options("ablation")) == {
        "dueling_per_coverage",
        "dueling_per_shannon",
        "per_coverage",
        "dueling_coverage",
    }
    methods = set(group_options("method"))
    assert {f"alpha_{a}" for a in ("0.2", "0.5", "0.8", "1.0", "2.0", "3.0", "5.0")} <= methods
    assert {
        "model",
        "model_mixed",
        "model_five",
        "shannon",
        "renyi",
        "random_alpha",
        "nearest_frontier",
        "random_frontier",
    } <= methods
    assert (builtin_config_dir() / "__init__.py").is_file()  # Hydra's pkg:// needs a package


@pytest.mark.parametrize("method", group_options("method"))
def test_every_method_config_is_a_valid_method(method):
    cfg = composed("eval", [f"method={method}"])
    built = Method(method, tuple(cfg.method.scorers), cfg.method.policy)
    assert built.scorers and built.policy in ("constant", "uniform", "model")


@pytest.mark.parametrize("env", group_options("env"))
def test_every_env_config_gives_valid_env_settings(env):
    settings = OmegaConf.to_container(composed("eval", [f"env={env}"]).env, resolve=True)
    if env == "ros":  # needs the user's map
        with pytest.raises(BeexpError, match="map_path"):
            EnvConfig(**settings)
    else:
        assert EnvConfig(**settings).layout == settings["layout"]


@pytest.mark.parametrize("ablation", group_options("ablation"))
def test_every_ablation_composes_for_training(ablation):
    cfg = composed("train", [f"ablation={ablation}"])
    assert cfg.ablation.reward_mode in ("coverage", "shannon")
    assert cfg.method.policy == "model" and cfg.train.episodes == 3000


def test_the_reward_is_chosen_by_the_ablation_alone():
    from support.jobs import compose_job

    train = compose_job("train", "ablation=dueling_per_shannon")
    assert train.env_kwargs["reward_mode"] == "shannon"
    assert compose_job("train").env_kwargs["reward_mode"] == "coverage"
    # A trained model's eval earns its ablation's reward; a heuristic's ignores the ablation.
    heuristic = compose_job("eval", "method=alpha_0.2", "ablation=dueling_per_shannon")
    assert heuristic.env_kwargs["reward_mode"] == EnvConfig.reward_mode
    assert heuristic.run_id == compose_job("eval", "method=alpha_0.2").run_id


def test_schema_rejects_unknown_keys_and_wrong_types():
    from hydra.errors import ConfigCompositionException

    with pytest.raises(ConfigCompositionException):
        composed("eval", ["env.not_a_setting=1"])
    with pytest.raises(ConfigCompositionException):
        composed("eval", ["env.n_beams=many"])
