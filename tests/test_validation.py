"""Inputs that would exhaust the machine, non-finite numbers and silently accepted values are
refused before any work, in one line (docs/eval.md, "Validation before anything runs").

Command-line cases run ``beexp.cli.main`` in-process and read its one line on stderr (exit
status 2); API cases expect a :class:`BeexpError`.
"""

from __future__ import annotations

import logging
import math
import re

import numpy as np
import pytest

from beexp.cli import main
from beexp.errors import BeexpError, MapError
from beexp.sim import budget
from beexp.sim.scoring.entropy import entropy_is_finite, largest_finite_param
from beexp.sim.scoring.scorers import Scorer, check_utility_rows
from beexp.sim.settings import EnvConfig


@pytest.fixture(autouse=True)
def default_limit(monkeypatch):
    monkeypatch.delenv(budget.LIMIT_VARIABLE, raising=False)


def cli_error(capsys, *args: str) -> str:
    """The one line ``beexp <args>`` ends with; asserts exit status 2 and nothing else."""
    capsys.readouterr()
    assert main(list(args)) == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("beexp: error: "), err
    return lines[0].removeprefix("beexp: error: ")


def free_pgm(path, side: int):
    """A free square map of ``side`` × ``side`` pixels with a wall border, as a PGM."""
    from PIL import Image

    image = np.full((side, side), 254, np.uint8)
    image[0, :] = image[-1, :] = image[:, 0] = image[:, -1] = 0
    Image.fromarray(image).save(path)
    return path


# ----------------------------------------------------------- A. inputs that exhaust memory
def test_episodes_above_the_limit_are_refused(capsys, tmp_path):
    line = cli_error(capsys, "eval", "episodes=99999999999999999999", f"store.root={tmp_path}")
    assert line == "episodes=99999999999999999999: must be <= 10000000 (at most 10^7 a job)"
    assert not (tmp_path / "runs").exists()


def test_a_sensor_range_whose_ray_trie_cannot_fit_is_refused(capsys, tmp_path):
    line = cli_error(capsys, "eval", "env.sensor_range_m=1000", f"store.root={tmp_path}")
    assert line.startswith("the env (map 100 x 100 cells, n_beams=360 and sensor_range_m=1000.0,")
    assert "GB of memory" in line and "above the limit of 4 GB per episode process" in line
    assert "lower sensor_range_m or visibility_range_m" in line
    assert "BEEXP_MAX_MEMORY_GB=" in line
    with pytest.raises(BeexpError, match=r"sensor_range_m=1000.0.*above the limit of 4 GB"):
        EnvConfig(sensor_range_m=1000.0)
    with pytest.raises(BeexpError, match="rays .* GB"):
        EnvConfig(n_beams=2_000_000, sensor_range_m=20.0)


def test_a_huge_map_file_is_refused_before_its_pixels_are_read(capsys, tmp_path):
    path = free_pgm(tmp_path / "huge.pgm", 5000)
    line = cli_error(
        capsys, "eval", "env=ros", f"env.map_path={path}", f"store.root={tmp_path / 'runs'}"
    )
    assert line == (
        f"map '{path}' (5000 x 5000 pixels at 0.1 m, up to 5002 x 5002 cells at "
        "resolution_m=0.1) needs about 8.41 GB of memory (image 0.8 GB, map 7.61 GB), above "
        "the limit of 4 GB per episode process: crop the image to the known area or use a "
        "coarser resolution_m, or raise the limit with BEEXP_MAX_MEMORY_GB=9"
    )
    from beexp.sim.maps import load_map

    with pytest.raises(MapError, match="above the limit"):
        load_map(path)


def test_a_huge_generated_map_is_refused_and_the_limit_can_be_raised(monkeypatch):
    with pytest.raises(BeexpError, match=r"map 5000 x 5000 cells.*map 6\.4 GB.*smaller map"):
        EnvConfig(map_rows=5000, map_cols=5000)
    monkeypatch.setenv(budget.LIMIT_VARIABLE, "20")
    assert EnvConfig(map_rows=5000, map_cols=5000).map_rows == 5000
    monkeypatch.setenv(budget.LIMIT_VARIABLE, "0.001")
    with pytest.raises(BeexpError, match=r"above the limit of 0\.001 GB"):
        EnvConfig()
    monkeypatch.setenv(budget.LIMIT_VARIABLE, "lots")
    with pytest.raises(BeexpError, match="BEEXP_MAX_MEMORY_GB='lots': must be a number of GB > 0"):
        EnvConfig()


def test_the_estimate_bounds_the_trie_and_counts_every_part():
    assert budget.ray_cells(360, 20.0) == 7201  # the trie of the defaults has 1905 nodes
    parts = EnvConfig().memory_estimate()[0]
    assert set(parts) == {"map", "rays", "padding", "frames", "disc"}
    assert parts["map"] == 100 * 100 * budget.BYTES_PER_CELL
    assert parts["frames"] == 2 * 3 * 100 * 100 * budget.BYTES_PER_FRAME_VALUE
    assert parts["disc"] == 11**2 * budget.BYTES_PER_DISC_CELL  # inflation 0.5 m: 5 cells
    window = EnvConfig(observation="window", window_m=10.0).memory_estimate()[0]["frames"]
    assert window == (3 * 3 * 100**2 * budget.BYTES_PER_FRAME_VALUE
                      + 100**2 * budget.BYTES_PER_WINDOW_CELL)  # fmt: skip


def test_a_costmap_disc_or_window_beyond_memory_is_refused():
    with pytest.raises(BeexpError, match=r"disc 19\.2 GB.*lower inflation_radius_m and robot"):
        EnvConfig(inflation_radius_m=1000.0)
    with pytest.raises(BeexpError, match=r"frames 120 GB.*lower frame_stack, observation_cells or"):
        EnvConfig(observation="window", window_m=1000.0, resolution_m=0.01)


def test_setting_up_a_large_map_is_announced(caplog):
    with caplog.at_level(logging.INFO, logger="beexp"):
        assert not budget.announce_map((1000, 1000), "file:small.pgm")
        assert budget.announce_map((1001, 1000), "file:big.pgm")
    assert [r.getMessage() for r in caplog.records] == [
        "map file:big.pgm: 1001 x 1000 cells (1.0 M): setting it up (reachable and observable "
        "cells) takes a while"
    ]


# ------------------------------------------- the physical ranges of the settings (RANGES)
@pytest.mark.parametrize(
    "settings, message",
    [
        ({"resolution_m": 1e-308}, "resolution_m=1e-308: must lie in [0.001, 10] m"),
        ({"resolution_m": 20.0}, "resolution_m=20.0: must lie in [0.001, 10] m"),
        ({"resolution_m": 0.0}, "resolution_m=0.0: must lie in [0.001, 10] m"),
        ({"cells_at_resolution_m": 1e308},
         "cells_at_resolution_m=1e+308: must lie in [0.001, 10] m, or null"),
        ({"sensor_range_m": 1e308}, "sensor_range_m=1e+308: must lie in (0, 1000] m"),
        ({"sensor_range_m": 0.0}, "sensor_range_m=0.0: must lie in (0, 1000] m"),
        ({"visibility_range_m": 1001.0}, "visibility_range_m=1001.0: must lie in (0, 1000] m"),
        ({"robot_radius_m": -0.1}, "robot_radius_m=-0.1: must lie in [0, 1000] m"),
        ({"inflation_radius_m": 1e308}, "inflation_radius_m=1e+308: must lie in [0, 1000] m"),
        ({"motion_step_m": 1e308}, "motion_step_m=1e+308: must lie in (0, 1000] m"),
        ({"window_m": 1e308}, "window_m=1e+308: must lie in (0, 1000] m"),
        ({"start_clearance_m": 1e308}, "start_clearance_m=1e+308: must lie in [0, 1000] m"),
        ({"start_clearance_m": -1.0}, "start_clearance_m=-1.0: must lie in [0, 1000] m"),
        ({"step_penalty": 1e308},
         "step_penalty=1e+308: must lie in [-1e9, 1e9] (so that a return stays finite)"),
        ({"coverage_weight": -1e10},
         "coverage_weight=-10000000000.0: must lie in [-1e9, 1e9] (so that a return stays "
         "finite)"),
        ({"w_unit": 1e308}, "w_unit=1e+308: must lie in (0, 1e9]"),
        ({"w_inflation": -1.0}, "w_inflation=-1.0: must lie in [0, 1e9]"),
        ({"max_steps": 10**7 + 1}, "max_steps=10000001: must lie in [1, 1e7] motion steps"),
        ({"max_steps_per_m2": 1e300},
         "max_steps_per_m2=1e+300: must lie in [0, 1e7] motion steps per m² (0: max_steps only)"),
        ({"max_steps_per_m2": 1e6},
         "max_steps_per_m2=1000000.0: a budget of 100000000 motion steps on a 100 x 100 map "
         "(100 m² if all of it is observable), above 10000000 (10^7): need max_steps_per_m2 "
         "<= 1e+05 on it"),
        ({"map_sides_m": [1e308], "layout": "office", "observation": "window"},
         "map_sides_m=[1e+308]: each side must lie in (0, 1000] m, not 1e+308"),
    ],
)  # fmt: skip
def test_settings_outside_their_physical_range_are_refused(settings, message):
    with pytest.raises(BeexpError, match=f"^{re.escape(message)}$"):
        EnvConfig(**settings)


def test_the_ends_of_the_ranges_are_allowed(monkeypatch):
    monkeypatch.setenv(budget.LIMIT_VARIABLE, "1000")
    EnvConfig(resolution_m=0.001, cells_at_resolution_m=None, layout_cell_m=None, n_beams=8,
              visibility_beams=8,
              sensor_range_m=0.01, visibility_range_m=0.01, motion_step_m=0.01,
              robot_radius_m=0.0, inflation_radius_m=0.0, window_m=0.01)  # fmt: skip
    EnvConfig(resolution_m=10.0, map_rows=40, map_cols=40, motion_step_m=1000.0,
              sensor_range_m=1000.0, visibility_range_m=1000.0, inflation_radius_m=1000.0,
              start_clearance_m=1000.0, cells_at_resolution_m=10.0)  # fmt: skip
    weights = ("coverage_weight", "entropy_weight", "step_penalty", "failure_penalty")
    EnvConfig(max_steps=10**7, w_unit=1e9, w_inflation=1e9, w_unknown=1e9,
              **{w: -1e9 for w in weights})  # fmt: skip
    EnvConfig(max_steps_per_m2=1e5)  # 10^7 steps on the 100 m² map, at most


def test_the_budget_of_a_valid_setting_is_unchanged():
    config = EnvConfig(max_steps_per_m2=5.4)
    assert config.budget(100) == 500 and config.budget(9240) == 500
    assert config.budget(10_000) == 540 and config.budget(10**6) == 54_000


# ------------------------------------------------------------- B. non-finite numbers
def test_alpha_and_gamma_whose_entropy_overflows_are_refused(capsys, tmp_path):
    (tmp_path / "conf" / "method").mkdir(parents=True)
    (tmp_path / "conf" / "method" / "m.yaml").write_text("scorers: [behavioral:1e308]\n")
    line = cli_error(capsys, "eval", "--config-dir", str(tmp_path / "conf"), "method=m")
    assert line == (
        "method 'm': scorer behavioral:1e+308: alpha must lie in (0, 211.2] for the log-odds "
        "clamp [-20.0, 20.0] (beyond, the behavioral entropy of a cell overflows)"
    )
    with pytest.raises(BeexpError, match=r"behavioral:1000.0: alpha must lie in \(0, 211.2\]"):
        Scorer.parse("behavioral:1000")
    with pytest.raises(BeexpError, match=r"renyi:1e\+308: gamma must lie in \(0, 1\) or \(1, 1074"):
        Scorer.parse("renyi:1e308")
    # the bounds are the kernel's own: allowed at the bound, refused just above
    assert Scorer.parse("behavioral:211.2").param == 211.2
    assert Scorer.parse("renyi:1074").param == 1074.0
    assert not entropy_is_finite("behavioral", 211.3, -20.0, 20.0)
    assert not entropy_is_finite("renyi", 1076.0, -20.0, 20.0)
    # a wider clamp narrows α's range, and EnvConfig checks at its own clamp
    assert largest_finite_param("behavioral", -100.0, 100.0) < 211.2
    with pytest.raises(BeexpError, match=r"alpha must lie in \(0, 1\d\d\.?\d*\] for the log-odds"):
        EnvConfig(log_odds_min=-100.0, log_odds_max=100.0, scorers=["behavioral:200"])
    with pytest.raises(BeexpError, match=r"log-odds clamp \[-1000.0, 20.0\]: .* 709.7"):
        EnvConfig(log_odds_min=-1000.0)


def test_a_non_finite_utility_is_never_acted_on():
    rng = np.random.default_rng(0)
    path_m = np.array([1.0, 2.0])
    with pytest.raises(BeexpError, match="scorer shannon: a candidate's utility is nan"):
        Scorer.parse("shannon").utilities(np.array([0.5, math.nan]), path_m, None, rng)
    with pytest.raises(BeexpError, match="utility is inf"):
        Scorer.parse("nearest").utilities(None, np.array([1.0, -math.inf]), None, rng)
    row = Scorer.parse("random").utilities(None, path_m, None, rng)  # its own −∞ is fine
    assert np.isinf(row).sum() == 1
    scorers = [Scorer.parse("behavioral:0.2"), Scorer.parse("renyi:2")]
    check_utility_rows(np.ones((2, 3)), scorers)
    with pytest.raises(BeexpError, match=r"^scorer renyi:2.0: a candidate's utility is -inf"):
        check_utility_rows(np.array([[1.0, 2.0], [0.5, -math.inf]]), scorers)


def nan_checkpoint(path, shape=(100, 100)):
    """A well-formed checkpoint for ``method=model`` on the default env, one weight NaN."""
    import torch

    from beexp.agents.checkpoint import save_checkpoint
    from beexp.agents.policy import architecture, build_network

    scorers = ["behavioral:0.2", "behavioral:5.0"]
    arch = architecture((6, *shape), len(scorers), 16, True)
    net = build_network(arch)
    state = net.state_dict()
    name = next(iter(state))
    with torch.no_grad():
        state[name].view(-1)[0] = math.nan
    save_checkpoint(path, {"architecture": arch, "scorers": scorers, "network": state})
    return net, name


def test_a_checkpoint_with_nan_weights_is_refused(capsys, tmp_path):
    pytest.importorskip("torch")
    path = tmp_path / "nan.pt"
    _, name = nan_checkpoint(path)
    line = cli_error(
        capsys, "eval", "method=model", f"checkpoint={path}", f"store.root={tmp_path / 'runs'}"
    )
    assert line == (
        f"checkpoint '{path}': non-finite weights ({name} holds NaN or inf): it cannot act; "
        "retrain or use another checkpoint"
    )


def test_a_non_finite_q_value_is_refused():
    torch = pytest.importorskip("torch")
    from beexp.agents.policy import architecture, build_network, greedy_action

    net = build_network(architecture((6, 40, 40), 2, 16, True))
    observation = np.zeros((6, 40, 40), np.float32)
    assert greedy_action(net, observation, torch.device("cpu")) in (0, 1)
    with torch.no_grad():
        next(net.parameters()).fill_(math.nan)
    with pytest.raises(BeexpError, match=r"non-finite Q values \[nan, nan\]"):
        greedy_action(net, observation, torch.device("cpu"))


# ------------------------------------------------------------ C. accepted silently before
def test_an_unknown_top_level_key_is_refused(capsys, tmp_path):
    assert cli_error(capsys, "eval", "+foo=1", f"store.root={tmp_path}") == (
        "unknown setting 'foo': beexp eval has no such key (`beexp eval --cfg job` lists them)"
    )
    assert "'method.foo'" in cli_error(capsys, "eval", "+method.foo=1")
    assert "'train.foo'" in cli_error(capsys, "train", "++train.foo=1")


def test_cfg_job_validates_before_printing(capsys):
    assert cli_error(capsys, "eval", "--cfg", "job", "seed=-1") == (
        "seed=-1: must be an integer in [0, 2^63)"
    )
    assert cli_error(capsys, "eval", "--cfg", "job", "workers=0") == "workers=0: must be >= 1"


def test_negative_threads_are_refused(capsys):
    message = "train.threads=-3: must be >= 0 (0: torch's default; N: N threads)"
    assert cli_error(capsys, "train", "train.threads=-3") == message
    from beexp.agents.config import DQNConfig  # the Python API refuses it alike

    with pytest.raises(BeexpError, match=re.escape(message)):
        DQNConfig(threads=-3)


def test_a_checkpoint_given_to_a_heuristic_is_warned_about_once(capsys, tmp_path, monkeypatch):
    from beexp.experiment import jobs

    monkeypatch.setattr(jobs, "_WARNED", set())
    capsys.readouterr()
    args = ("method=alpha_0.2", "checkpoint=some/model.pt", "episodes=1", "env.max_steps=5")
    job = jobs.compose_job("eval", *args, f"store.root={tmp_path}")
    assert job.model is None  # ignored, and not part of the run id
    assert job.run_id == jobs.compose_job("eval", *args[:1], *args[2:]).run_id
    jobs.compose_job("eval", *args, f"store.root={tmp_path}")  # once per process
    assert capsys.readouterr().err.splitlines() == [
        "beexp: warning: checkpoint=some/model.pt is ignored by method=alpha_0.2 (only a method "
        "with policy: model reads one)"
    ]


def test_a_sweep_warns_only_when_every_job_validated(capsys, tmp_path, monkeypatch):
    from beexp.experiment import jobs

    monkeypatch.setattr(jobs, "_WARNED", set())
    root = tmp_path / "runs"
    line = cli_error(capsys, "eval", "-m", "method=alpha_0.2", "checkpoint=x.pt",
                     "env.fixed_map=open,nope", f"store.root={root}")  # fmt: skip
    assert line == "fixed_map 'nope': allowed furnished, open"
    assert not root.exists()


@pytest.mark.parametrize(
    "settings, message",
    [
        ({"max_steps": 10.5}, "max_steps=10.5: must be an integer, not float"),
        ({"max_steps": True}, "max_steps=True: must be an integer, not bool"),
        ({"sensor_range_m": "2.0"}, "sensor_range_m='2.0': must be a number, not str"),
        ({"strict_frontiers": 1}, "strict_frontiers=1: must be true or false, not int"),
        ({"layout": 3}, "layout=3: must be a string, not int"),
        ({"cells_at_resolution_m": "x"},
         "cells_at_resolution_m='x': must be a number or null, not str"),
        ({"scorers": "shannon"}, "scorers='shannon': must be a list, not str"),
        ({"analysis_alphas": [0.2, math.inf]},
         "analysis_alphas=[0.2, inf]: the items must be finite numbers: inf is not"),
        ({"n_beams": 2**64}, "n_beams=18446744073709551616: must be an integer in [-2^63, 2^63)"),
    ],
)  # fmt: skip
def test_env_settings_of_the_wrong_type_are_refused(settings, message):
    with pytest.raises(BeexpError, match=f"^{re.escape(message)}$"):
        EnvConfig(**settings)


# ------------------------------------------------------------------ valid configs still pass
def test_valid_inputs_still_pass_and_give_the_same_seeds(tmp_path):
    from beexp.experiment.jobs import compose_job

    job = compose_job("eval", "episodes=10000000", "workers=2", f"store.root={tmp_path}")
    assert job.episodes == 10**7
    compose_job("train", "train.threads=0", f"store.root={tmp_path}")
    config = EnvConfig(max_steps=np.int64(20), sensor_range_m=3, map_sides_m=[10, 12.5],
                       layout="office", observation="window", map_path=None)  # fmt: skip
    assert config.max_steps == 20 and config.sensor_range_m == 3
    assert EnvConfig(cells_at_resolution_m=None, scorers=[Scorer.parse("renyi:2")]).scorers
    for spec in ("behavioral:0.2", "behavioral:5.0", "behavioral:1e-300", "renyi:0.5", "shannon"):
        assert str(Scorer.parse(spec)).startswith(spec.split(":")[0])
