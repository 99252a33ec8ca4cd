"""The command line's Hydra habits: version, help, ``--cfg job``, shell completion, logging,
terminal-only progress bars, and ``beexp demo`` on the store's episode seeds.

Commands run as subprocesses (``python -m beexp.cli ...``) in ``tmp_path``, so Hydra's
``outputs/`` lands there; episodes are kept tiny.
"""

from __future__ import annotations

import importlib.metadata
import io
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from beexp.cli.hydra_app import split_hydra_args
from beexp.sim.env import SIMULATION_VERSION

FAST = ("env.max_steps=15", "progress=false")
TINY_TRAIN = (
    "env.map_rows=40", "env.map_cols=40", "train.episodes=2", "train.checkpoint_every=2",
    "train.hidden=16", "train.buffer_capacity=300", "train.learning_starts=10",
    "train.batch_size=8", "train.target_update=10", "train.eval_every=2", "train.eval_episodes=1",
    "train.train_frequency=1", "train.bf16=false", "train.threads=1", "train.device=cpu",
)  # fmt: skip


def _env(**extra: str) -> dict:
    env = dict(os.environ)
    env.pop("HYDRA_FULL_ERROR", None)  # would turn one-line errors into tracebacks
    env["OMP_NUM_THREADS"] = "1"
    env.update(extra)
    return env


def beexp(cwd: Path, *args: str, env: dict | None = None, timeout: float = 120, **kwargs):
    """``beexp <args>`` in ``cwd``; returns the finished process (not checked)."""
    cwd.mkdir(parents=True, exist_ok=True)
    kwargs.setdefault("capture_output", True)
    return subprocess.run(
        [sys.executable, "-m", "beexp.cli", *args],
        cwd=cwd,
        text=True,
        timeout=timeout,
        env=env or _env(),
        check=False,
        **kwargs,
    )


def ok(proc) -> subprocess.CompletedProcess:
    assert proc.returncode == 0, f"{proc.args} failed:\n{proc.stdout}\n{proc.stderr}"
    assert "Traceback" not in (proc.stderr or ""), proc.stderr
    return proc


def one_line_error(proc, *words: str) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


# ---------------------------------------------------------------------------- 1. version
@pytest.mark.parametrize("args", [["--version"], ["-V"], ["eval", "--version"]])
def test_version_names_the_package_and_the_simulation(tmp_path, args):
    proc = ok(beexp(tmp_path, *args))
    lines = proc.stdout.splitlines()
    assert lines[0] == f"beexp {importlib.metadata.version('beexp')}"
    assert lines[1] == f"simulation version {SIMULATION_VERSION}"
    assert not (tmp_path / "outputs").exists()


# ------------------------------------------------------------------------------- 2. help
def test_project_help_lists_the_commands_with_examples(tmp_path):
    proc = ok(beexp(tmp_path, "--help"))
    for command in ("eval", "train", "figures", "demo"):
        assert re.search(rf"^  {command} +\S", proc.stdout, re.M), command
    assert "beexp eval -m method=alpha_0.2,alpha_5.0 episodes=100 workers=2" in proc.stdout
    assert "--version" in proc.stdout and "-sc install=bash" in proc.stdout
    assert beexp(tmp_path).returncode == 2  # no command: the same text, status 2


@pytest.mark.parametrize(
    "command, opening, words",
    [
        ("eval", "beexp eval: run `episodes` paired episodes",
         ["beexp eval -m method=alpha_0.2,alpha_5.0 episodes=100 workers=2",
          "method: alpha_0.2, ", "outputs/eval/", "eval.log", "store.root"]),
        ("train", "beexp train: train the DQN",
         ["beexp train -m ablation=", "ablation: dueling_coverage, ", "runs/checkpoints/",
          "train.log"]),
        ("figures", "usage: beexp figures", ["--cfg job", "Examples:", "report.md"]),
        ("demo", "usage: beexp demo", ["examples:", "beexp demo --episodes 5", "episode i"]),
    ],
)  # fmt: skip
def test_command_help_opens_with_its_own_text(tmp_path, command, opening, words):
    proc = ok(beexp(tmp_path, command, "--help"))
    assert proc.stdout.startswith(opening), proc.stdout[:300]
    for word in words:
        assert word in proc.stdout, word
    if command in ("eval", "train"):  # our text first, Hydra's config dump last
        assert proc.stdout.index("Examples:") < proc.stdout.index("== Config groups")
        assert proc.stdout.index("== Config groups") < proc.stdout.index("== Config (")
    assert not (tmp_path / "outputs").exists()


# -------------------------------------------------------------------------- 3. --cfg job
@pytest.mark.parametrize(
    "args, check",
    [
        (["eval", "--cfg", "job", "method=shannon", "episodes=3"],
         lambda c: c["episodes"] == 3 and c["method"]["scorers"] == ["shannon"]),
        (["train", "--cfg", "job", "train.episodes=7"], lambda c: c["train"]["episodes"] == 7),
        (["figures", "--cfg", "job", "out=paper", "dpi=72"],
         lambda c: c["out"] == "paper" and c["dpi"] == 72 and "hydra" not in c),
        (["figures", "-c", "job", "--resolve"], lambda c: c["store"]["root"] == "runs"),
    ],
)  # fmt: skip
def test_cfg_job_prints_the_composed_config_and_runs_nothing(tmp_path, args, check):
    proc = ok(beexp(tmp_path, *args))
    config = yaml.safe_load(proc.stdout)
    assert check(config), proc.stdout
    assert not (tmp_path / "outputs").exists() and not (tmp_path / "runs").exists()


@pytest.mark.parametrize(
    "args, words",
    [
        (["eval", "--cfg", "job", "method=nope"], ["beexp: error:", "'nope'", "alpha_0.2"]),
        (["train", "--cfg", "job", "bogus=1"], ["beexp: error:", "'bogus'"]),
        (["train", "--cfg", "job", "env.reward_mode=shannon"], ["beexp: error:", "ablation"]),
        (["figures", "--cfg", "job", "dpi=1"], ["beexp figures: error:", "dpi=1"]),
        (["figures", "--cfg", "hydra"], ["beexp figures: error:", "--cfg job"]),
        (["figures", "--cfg"], ["beexp figures: error:", "--cfg job"]),
        (["eval", "-m", "method=alpha_0.2,shannon", "--cfg", "job"], ["-m and --cfg", "drop -m"]),
    ],
)
def test_cfg_job_with_a_bad_override_is_one_line(tmp_path, args, words):
    one_line_error(beexp(tmp_path, *args), *words)


def test_hydra_flags_are_not_taken_for_overrides():
    assert split_hydra_args(["-sc", "install=bash"]) == (["install=bash"], [], True)
    assert split_hydra_args(["--cfg", "job", "method=x"]) == (["method=x"], [], True)
    assert split_hydra_args(["-c", "job", "--resolve", "-p", "env"]) == ([], [], True)
    assert split_hydra_args(["--info", "defaults", "a=1"]) == (["a=1"], [], True)
    assert split_hydra_args(["-m", "--config-dir", "d", "a=1,2"]) == (["a=1,2"], ["d"], False)


# ------------------------------------------------------------------- 4. shell completion
@pytest.mark.parametrize("args", [["eval"], ["train"], []])
def test_completion_install_prints_a_bash_script_for_beexp(tmp_path, args):
    proc = ok(beexp(tmp_path, *args, "-sc", "install=bash"))
    assert "hydra_bash_completion()" in proc.stdout
    assert proc.stdout.rstrip().endswith("-F hydra_bash_completion beexp")
    assert "complete -p beexp" in proc.stdout
    assert not (tmp_path / "outputs").exists()


@pytest.mark.parametrize(
    "line, expected",
    [
        ("beexp eval method=", {"method=alpha_0.2", "method=model", "method=nearest_frontier"}),
        ("beexp eval -m method=alpha_0.2 env=", {"env=default", "env=ros"}),
        ("beexp train ablation=", {"ablation=dueling_per_shannon", "ablation=per_coverage"}),
        ("beexp train train.epi", {"train.episodes="}),
        ("beexp figures snapshot.epi", {"snapshot.episode="}),
        ("beexp ", {"eval", "train", "figures", "demo"}),
        ("beexp demo --methods ", {"alpha_0.2", "shannon"}),
    ],
)
def test_completion_query_completes_the_subcommands_config(tmp_path, line, expected):
    """What the installed script runs: ``beexp -sc query=bash`` with the line in COMP_LINE."""
    proc = ok(beexp(tmp_path, "-sc", "query=bash", env=_env(COMP_LINE=line)))
    assert expected <= set(proc.stdout.split()), proc.stdout
    assert proc.stderr == ""


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_installed_completion_completes_method_in_bash(tmp_path):
    """Install the script in a real bash and run its completion function as <TAB> does."""
    shim = tmp_path / "bin" / "beexp"  # `beexp` on PATH, whatever the venv's bin is
    shim.parent.mkdir()
    shim.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m beexp.cli "$@"\n')
    shim.chmod(0o755)
    script = r"""
eval "$(beexp -sc install=bash)"
complete -p beexp
tab() { COMP_LINE="$1"; COMP_POINT=${#1}; read -ra COMP_WORDS <<< "$1"
        COMP_CWORD=$(( ${#COMP_WORDS[@]} - 1 )); COMPREPLY=(); hydra_bash_completion
        echo "$1 => ${COMPREPLY[*]}"; }
tab "beexp eval method=alpha_"
tab "beexp train ablation=per"
"""
    env = _env(PATH=f"{shim.parent}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run(["bash", "-c", script], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=120, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert re.match(r"complete .*-F hydra_bash_completion beexp$", lines[0]), lines[0]
    method = lines[1].split(" => ")[1].split()
    assert "method=alpha_0.2" in method and "method=alpha_5.0" in method, lines[1]
    assert all(m.startswith("method=alpha_") for m in method), lines[1]
    assert lines[2].split(" => ")[1].split() == ["ablation=per_coverage"], lines[2]


# ------------------------------------------------------------- 5./6. logging and progress
def test_eval_summary_reaches_the_job_log_and_no_bar_off_a_terminal(tmp_path):
    run_dir, root = tmp_path / "job", tmp_path / "runs"
    err = tmp_path / "stderr.txt"
    with err.open("w") as stderr:  # a file, not a terminal
        proc = beexp(tmp_path, "eval", "episodes=2", "env.max_steps=15", "progress=true",
                     f"store.root={root}", f"hydra.run.dir={run_dir}", capture_output=False,
                     stdout=subprocess.PIPE, stderr=stderr)  # fmt: skip
    text = err.read_text()
    assert proc.returncode == 0, text
    assert "\r" not in text and "Traceback" not in text, text
    log = (run_dir / "eval.log").read_text()
    assert re.search(r"\[beexp\]\[INFO\] - alpha_0\.2: 2 episodes in [\d.]+ s \([\d.]+ ep/s\) "
                     rf"→ {re.escape(str(root))}/", log), log  # fmt: skip
    assert re.search(r" - eval-alpha_0\.2-\w+: 2 episodes in ", log), log
    assert re.search(r" - method +n +steps", log) and re.search(r" - alpha_0\.2 +2 ", log), log
    for line in log.splitlines():  # the console (stdout) has the same records
        assert line.split(" - ", 1)[1] in proc.stdout


def test_train_summary_reaches_the_job_log(tmp_path):
    pytest.importorskip("torch")
    run_dir = tmp_path / "job"
    proc = ok(beexp(tmp_path, "train", *TINY_TRAIN, "progress=true", "seed=3",
                    f"store.root={tmp_path / 'runs'}", f"hydra.run.dir={run_dir}",
                    timeout=300))  # fmt: skip
    assert "\r" not in proc.stderr
    log = (run_dir / "train.log").read_text()
    assert re.search(r"\[beexp\]\[INFO\] - train-\S+: 2 training episodes; .*checkpoints in ", log)


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_is_drawn_on_a_terminal_only(monkeypatch):
    from beexp.experiment.progress import progress_bar, sweep_position

    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert progress_bar(3, "x", enabled=True).disable  # not a terminal
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert progress_bar(3, "x", enabled=False).disable  # progress=false forces it off
    bar = progress_bar(3, "x", enabled=True, leave=True)
    assert not bar.disable
    bar.update(3)
    bar.close()
    assert "3/3" in terminal.getvalue()
    assert sweep_position() is None  # no Hydra sweep here


def test_figures_reports_each_section_to_its_progress_bar(tmp_path, monkeypatch):
    from beexp.analysis import pipeline
    from beexp.analysis.app import main as figures_main
    from beexp.experiment import progress

    class Bar:  # what beexp figures asks of its bar
        def __init__(self, total, desc, enabled=True, **kwargs):
            self.total, self.n, self.postfix, self.closed = total, 0, [], False
            made.append(self)

        def update(self, n=1):
            self.n += n

        def set_postfix_str(self, text, refresh=True):
            self.postfix.append(text)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.closed = True

    made: list[Bar] = []
    root = tmp_path / "runs"
    ok(beexp(tmp_path, "eval", "episodes=2", *FAST, f"store.root={root}"))
    monkeypatch.setattr(progress, "progress_bar", Bar)
    fast = ["formats=[png]", "dpi=30", "bootstrap.resamples=50", "snapshot.enabled=false"]
    assert figures_main([f"store.root={root}", f"out={tmp_path / 'out'}", *fast]) == 0
    (bar,) = made
    assert bar.total == bar.n == len(pipeline.SECTIONS) and bar.closed
    assert bar.postfix == [*pipeline.SECTIONS, ""]  # the section now running, then none


# ----------------------------------------------------------------------------- 7. demo
def test_demo_episode_is_the_stores_episode(tmp_path):
    """``beexp demo`` episode 0 and ``beexp eval`` episode 0 with the same seed: same numbers."""
    demo = ok(beexp(tmp_path, "demo", "--episodes", "1", "--seed", "3", "--methods", "alpha_5.0",
                    "--out", str(tmp_path / "demo")))  # fmt: skip
    row = next(line for line in demo.stdout.splitlines() if line.startswith("alpha_5.0"))
    steps, decisions = (float(v) for v in re.findall(r"([\d.]+) ±", row)[:2])
    root = tmp_path / "runs"
    ok(beexp(tmp_path, "eval", "method=alpha_5.0", "episodes=1", "seed=3", "progress=false",
             f"store.root={root}"))  # fmt: skip
    episode = pd.read_parquet(root / "episodes").iloc[0]
    assert (steps, decisions) == (episode["steps"], episode["n_decisions"])
