"""The training loop: tables, files, validation, crash-resume, a learning test, CLI errors."""

from __future__ import annotations

import copy
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from scipy import stats

from beexp.agents.checkpoint import load_checkpoint
from beexp.agents.config import DQNConfig
from beexp.agents.dqn import double_dqn_target, linear_decay, make_optimizer, td_update
from beexp.agents.policy import GreedyQPolicy, build_network
from beexp.errors import BeexpError
from beexp.experiment.schema import columns
from beexp.experiment.seeds import episode_seed
from beexp.experiment.store import Store
from beexp.experiment.train import Trainer, run_train
from beexp.sim.env import ExplorationEnv
from support.agents import (
    SCORERS,
    TINY_TRAIN,
    compose_train,
    subprocess_env,
    tiny_batch,
    tiny_nets,
    train_cmd,
)


# -------------------------------------------------------------------- training
def test_training_writes_table_and_files(trained):
    job, root, table = trained
    c = job.dqn
    assert list(table["episode"]) == [0, 1, 2, 3]
    assert list(table.columns) == list(columns("training"))  # the schema, in its order
    assert (table["run_id"] == job.run_id).all() and (table["method"] == "model").all()
    assert (table["ablation"] == "dueling_per_coverage").all()
    expected_eps = [linear_decay(c.eps_start, c.eps_end, c.eps_fraction, e / 4) for e in range(4)]
    np.testing.assert_allclose(table["epsilon"], expected_eps)
    decisions = table["n_decisions"].cumsum().to_numpy()
    # one update per decision from the learning_starts-th decision on
    np.testing.assert_array_equal(
        table["updates"], np.maximum(0, decisions - c.learning_starts + 1)
    )
    # a greedy validation every 2 episodes
    assert table["eval_steps"].notna().tolist() == [False, True, False, True]
    assert table["eval_success"].dropna().between(0, 1).all()
    no_update = (table["updates"].diff().fillna(table["updates"]) == 0).to_numpy()
    assert table["loss"].isna().to_numpy().tolist() == no_update.tolist()
    assert (table["steps"] > 0).all() and table["final_coverage"].between(0, 1).all()
    assert (table["wall_s"] > 0).all()
    folder = job.checkpoint_dir()
    assert folder == root / "checkpoints" / job.run_id
    for name in ("latest.pt", "best.pt", "replay-e000004.npz"):
        assert (folder / name).is_file(), name
    assert [p.name for p in folder.glob("replay*")] == ["replay-e000004.npz"]  # old ones gone
    latest = load_checkpoint(folder / "latest.pt")
    assert latest["episode"] == 4 and latest["updates"] == table["updates"].iloc[-1]
    assert latest["decisions"] == table["n_decisions"].sum()
    assert latest["replay_file"] == "replay-e000004.npz"
    with np.load(folder / "replay-e000004.npz") as replay:
        assert replay["scalars"][1] == min(c.buffer_capacity, (table["n_decisions"] + 1).sum())
    runs = Store(root).load("runs", run_id=job.run_id)
    assert runs["status"].tolist() == ["complete"] and runs["kind"].tolist() == ["train"]
    parts = sorted(p.name for p in (root / "training").glob("*.parquet"))
    assert parts == [f"part-{job.run_id}-c00000.parquet", f"part-{job.run_id}-c00001.parquet"]


def test_training_best_checkpoint_is_usable_and_rerun_is_idempotent(trained):
    job, root, table = trained
    best = job.checkpoint_dir() / "best.pt"
    from beexp.experiment.model_source import newest_best_checkpoint

    assert newest_best_checkpoint(root) == (best, job.run_id)
    assert newest_best_checkpoint(root, "dueling_per_coverage") == (best, job.run_id)
    with pytest.raises(BeexpError, match="no trained model of ablation 'per_coverage'"):
        newest_best_checkpoint(root, "per_coverage")
    policy = GreedyQPolicy(best, (6, 40, 40), SCORERS)
    assert policy(np.zeros((6, 40, 40), np.float32), {}) in (0, 1)
    again = run_train(job)  # complete: nothing is trained again, nothing is duplicated
    assert len(again) == 4
    pd.testing.assert_frame_equal(again.reset_index(drop=True), table.reset_index(drop=True))


def test_killed_training_resumes_to_the_same_result(trained, tmp_path):
    job, _, reference = trained
    root = tmp_path / "runs"
    cmd = train_cmd(root, *TINY_TRAIN)
    latest = root / "checkpoints" / job.run_id / "latest.pt"
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=subprocess_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)  # fmt: skip
    deadline = time.monotonic() + 120
    while not latest.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL, err.decode()
    assert load_checkpoint(latest)["episode"] == 2  # killed between two checkpoints
    done = subprocess.run(cmd, cwd=tmp_path, env=subprocess_env(), capture_output=True,
                          text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    table = Store(root).load("training", run_id=job.run_id).sort_values("episode")
    assert table["episode"].tolist() == [0, 1, 2, 3]
    pd.testing.assert_frame_equal(
        table.drop(columns="wall_s").reset_index(drop=True),
        reference.drop(columns="wall_s").reset_index(drop=True),
    )
    mine = load_checkpoint(latest)
    theirs = load_checkpoint(job.checkpoint_dir() / "latest.pt")
    for key in ("network", "target"):
        for name, tensor in theirs[key].items():
            assert torch.equal(mine[key][name], tensor), (key, name)
    x = torch.rand(4, 6, 40, 40, generator=torch.Generator().manual_seed(1))
    nets = []
    for payload in (mine, theirs):
        net = build_network(payload["architecture"])
        net.load_state_dict(payload["network"])
        nets.append(net)
    with torch.no_grad():
        torch.testing.assert_close(nets[0](x), nets[1](x), rtol=0, atol=0)


class Killed(Exception):
    """Stands for a kill at one point of checkpointing."""


def kill_at(monkeypatch, target: str, call: int):
    """Make the ``call``-th call of ``beexp.experiment.train.<target>`` raise :class:`Killed`
    (before it runs: the file it would write is never written)."""
    import beexp.experiment.train as trainer_module

    owners = {"savez": trainer_module.np, "unlink": Path, "write_table": trainer_module.Store}
    owner, name = owners.get(target, trainer_module), target
    original = getattr(owner, name)
    count = {"n": 0}

    def wrapper(*args, **kwargs):
        count["n"] += 1
        if count["n"] == call:
            raise Killed(f"{target} #{call}")
        return original(*args, **kwargs)

    monkeypatch.setattr(owner, name, wrapper)


@pytest.mark.parametrize(
    "target, call",
    [
        ("write_table", 3),  # (1: the runs row, 2: the first chunk) the second chunk's rows
        ("savez", 2),  # rows written, replay not
        ("save_checkpoint", 1),  # the validation's best.pt at episode 2 not written
        ("save_checkpoint", 2),  # rows and replay written, latest.pt of episode 2 not
        ("save_checkpoint", 3),  # episode 4: best.pt (if better) or latest.pt not written
        ("unlink", 1),  # latest.pt written, the old replay file not yet deleted
    ],
)
def test_a_kill_at_any_point_of_checkpointing_resumes_to_the_same_run(
    trained, tmp_path, monkeypatch, target, call
):
    job, _, reference = trained
    root = tmp_path / "runs"
    mine = compose_train(*TINY_TRAIN, f"store.root={root}")
    with monkeypatch.context() as patch:
        kill_at(patch, target, call)
        with pytest.raises(Killed):
            run_train(mine)
    table = run_train(mine)  # the same command again
    pd.testing.assert_frame_equal(
        table.drop(columns="wall_s").reset_index(drop=True),
        reference.drop(columns="wall_s").reset_index(drop=True),
    )
    for name in ("latest.pt", "best.pt"):
        a = load_checkpoint(mine.checkpoint_dir() / name)
        b = load_checkpoint(job.checkpoint_dir() / name)
        assert a["episode"] == b["episode"], name
        for key, tensor in b["network"].items():
            assert torch.equal(a["network"][key], tensor), (name, key)


def test_resume_refuses_a_replay_that_does_not_match_latest(trained, tmp_path):
    import shutil

    job, root, _ = trained
    copy_root = tmp_path / "runs"
    shutil.copytree(root, copy_root)
    mine = compose_train(*TINY_TRAIN, f"store.root={copy_root}", "train.episodes=6")
    folder = mine.checkpoint_dir()
    shutil.copytree(job.checkpoint_dir(), folder)
    replay = folder / "replay-e000004.npz"
    with np.load(replay) as arrays:
        data = dict(arrays)
    data["scalars"] = data["scalars"] + np.array([1, 0, 0, 0])
    np.savez(replay, **data)
    with pytest.raises(BeexpError, match="refusing to resume") as info:
        Trainer(mine).resume()
    assert "\n" not in str(info.value)
    replay.unlink()
    with pytest.raises(BeexpError, match="replay-e000004.npz, which is missing"):
        Trainer(mine).resume()


@pytest.mark.parametrize("frequency, gradient_steps", [(1, 1), (2, 1), (4, 1), (4, 3)])
def test_updates_follow_train_frequency_and_gradient_steps(tmp_path, frequency, gradient_steps):
    job = compose_train(
        *TINY_TRAIN,
        f"store.root={tmp_path / 'runs'}",
        "train.episodes=3",
        "train.eval_every=0",
        f"train.train_frequency={frequency}",
        f"train.gradient_steps={gradient_steps}",
    )
    table = run_train(job)
    starts = job.dqn.learning_starts
    for decisions, updates in zip(table["n_decisions"].cumsum(), table["updates"], strict=True):
        phases = sum(1 for d in range(starts, decisions + 1) if d % frequency == 0)
        assert updates == gradient_steps * phases


def test_validation_replays_the_same_episodes_none_of_them_trained_or_evaluated(tmp_path):
    from beexp.experiment.seeds import episode_seed as eval_seed
    from beexp.experiment.seeds import training_seed, validation_seed

    job = compose_train(*TINY_TRAIN, f"store.root={tmp_path / 'runs'}", "train.episodes=4")
    trainer = Trainer(job)
    seen = {"train": [], "validation": []}
    for env, key in ((trainer.env, "train"), (trainer.validation_env, "validation")):
        reset = env.reset

        def recording(*args, _reset=reset, _key=key, **kwargs):
            seen[_key].append(kwargs["seed"])
            return _reset(*args, **kwargs)

        env.reset = recording
    for _ in range(4):
        trainer.run_episode()
    validations = [seen["validation"][i : i + 2] for i in range(0, len(seen["validation"]), 2)]
    assert len(validations) == 2 and validations[0] == validations[1]  # the same every time
    assert seen["train"] == [training_seed(3, e) for e in range(4)]
    assert validations[0] == [validation_seed(3, i) for i in range(2)]
    # Disjoint over a whole thesis run: 3000 training, 50 validation, 500 evaluation episodes.
    training = {training_seed(3, e) for e in range(3000)}
    validation = {validation_seed(3, i) for i in range(50)}
    evaluation = {eval_seed(3, i) for i in range(500)}
    assert not (training & validation) and not (training & evaluation)
    assert not (validation & evaluation)


def test_truncation_bootstraps_and_termination_does_not(tmp_path):
    """The replay stores the env's termination only; the TD target follows it."""
    job = compose_train(*TINY_TRAIN, f"store.root={tmp_path / 'runs'}", "env.max_steps=6")
    trainer = Trainer(job)
    trainer.run_episode()  # truncated: 6 motion steps cannot explore the map
    n = trainer.decisions
    assert not trainer.replay.terminal[n - 1]  # its last transition bootstraps
    free = compose_train(*TINY_TRAIN, f"store.root={tmp_path / 'free'}")
    finishing = Trainer(free)
    finishing.run_episode()
    m = finishing.decisions
    assert finishing.replay.terminal[m - 1] and not finishing.replay.terminal[: m - 1].any()
    batch = {"reward": torch.tensor([1.0, 1.0]), "terminal": torch.tensor([0.0, 1.0])}
    q_next = torch.tensor([[2.0, 3.0], [2.0, 3.0]])
    y = double_dqn_target(q_next, q_next, batch["reward"], batch["terminal"], 0.5)
    torch.testing.assert_close(y, torch.tensor([1.0 + 0.5 * 3.0, 1.0]))


def test_step_discount_is_gamma_to_the_motion_steps():
    """discount=step: y = r + γ^Δsteps Q(s', a*); decision: y = r + γ Q(s', a*)."""
    online, target = tiny_nets()
    batch = tiny_batch(n=4)
    batch["duration"] = np.array([1, 2, 5, 27], np.float32)
    with torch.no_grad():
        next_q = target(torch.as_tensor(batch["next_obs"]))
        best = online(torch.as_tensor(batch["next_obs"])).argmax(1)
        bootstrap = next_q.gather(1, best[:, None]).squeeze(1).numpy()
        q = (
            online(torch.as_tensor(batch["obs"]))
            .gather(1, torch.as_tensor(batch["action"])[:, None])
            .squeeze(1)
            .numpy()
        )
    for discount, gamma in (("decision", np.full(4, 0.9)), ("step", 0.9 ** batch["duration"])):
        config = DQNConfig(
            gamma=0.9, discount=discount, loss="mse", lr=1e-9, fused_adam=False, bf16=False
        )
        net, tgt = copy.deepcopy(online), copy.deepcopy(target)
        out = td_update(net, tgt, make_optimizer(net, config, torch.device("cpu")), batch,
                        config, torch.device("cpu"))  # fmt: skip
        y = batch["reward"] + gamma * (1 - batch["terminal"]) * bootstrap
        np.testing.assert_allclose(out["td_abs"], np.abs(y - q), rtol=1e-5, atol=1e-6)


# -------------------------------------------------------------------- learning
# On the fixed office map at 56 × 56 with a pure time reward (coverage_weight = 0: the return
# is minus the motion steps to explore the map), α = 0.2 explores faster than α = 5.0 in all
# 30 paired episodes probed in development; always-0.2 beats uniform random α by 7.5 steps on
# the eval seeds below. Trained (20 episodes, ~320 updates): +7.2 ± 7.3 steps over random,
# Wilcoxon p = 4e-5; the untrained network (always α = 5.0): -5.9, p = 1.
LEARN = (
    "env.map_rows=56",
    "env.map_cols=56",
    "env.coverage_weight=0",
    "env.step_penalty=1",
    "train.reward_scale=0.05",
    "train.gamma=0.9",
    "train.episodes=20",
    "train.hidden=64",
    "train.buffer_capacity=5000",
    "train.learning_starts=100",
    "train.target_update=50",
    "train.lr=5e-4",
    "train.checkpoint_every=5",
    "train.eps_fraction=0.5",
    "train.batch_size=32",
    "train.train_frequency=1",
    "train.bf16=false",
    "train.eval_every=0",
    "train.threads=1",
    "train.device=cpu",
    "seed=0",
    "progress=false",
)


def paired_returns(env, policy, seeds):
    """Returns of ``policy(observation, rng)`` on episodes reset with ``seeds``."""
    out, actions = [], []
    for seed in seeds:
        rng = np.random.default_rng([seed, 7])
        obs, info = env.reset(seed=seed)
        done, total = False, 0.0
        while not done:
            action = policy(obs, rng)
            actions.append(action)
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            done = terminated or truncated
        out.append(total)
    return np.array(out), np.array(actions)


def test_trained_policy_beats_random_alpha(tmp_path):
    job = compose_train(*LEARN, f"store.root={tmp_path / 'runs'}")
    table = run_train(job)
    assert len(table) == 20
    env = ExplorationEnv(**job.env_kwargs, scorers=list(job.method.scorers))
    seeds = [episode_seed(777, i) for i in range(30)]  # not the training seeds
    greedy = GreedyQPolicy(job.checkpoint_dir() / "latest.pt", env.observation_space.shape,
                           job.method.scorers)  # fmt: skip
    trained_returns, actions = paired_returns(env, lambda o, rng: greedy(o, None), seeds)
    random_returns, _ = paired_returns(env, lambda o, rng: int(rng.integers(2)), seeds)
    difference = trained_returns - random_returns
    p = stats.wilcoxon(difference, alternative="greater").pvalue
    message = (
        f"trained {trained_returns.mean():.2f} vs random {random_returns.mean():.2f}, "
        f"paired difference {difference.mean():.2f} ± {difference.std():.2f}, "
        f"Wilcoxon p={p:.2g}, α=0.2 in {np.mean(actions == 0):.0%} of decisions"
    )
    assert difference.mean() > 0 and p < 0.01, message


# ------------------------------------------------------------------ CLI errors
@pytest.fixture(scope="module")
def bad_checkpoints(trained, tmp_path_factory):
    """A checkpoint trained on 40 × 40 (not the default 100 × 100) and a truncated one."""
    job, _, _ = trained
    folder = tmp_path_factory.mktemp("bad")
    data = (job.checkpoint_dir() / "best.pt").read_bytes()
    (folder / "truncated.pt").write_bytes(data[: len(data) // 2])
    return {"other_arch": job.checkpoint_dir() / "best.pt", "truncated": folder / "truncated.pt"}


CLI_CASES = {
    "unknown_ablation": (
        ["train", "ablation=nope"],
        ["unknown ablation 'nope'", "dueling_coverage", "dueling_per_coverage",
         "dueling_per_shannon", "per_coverage"],
    ),
    "not_trainable": (["train", "method=alpha_0.2"], ["'alpha_0.2' is not trainable"]),
    "bad_loss": (["train", "train.loss=foo"], ["train.loss='foo'", "huber", "mse"]),
    # the shipped model is for {0.2, 5.0}: another action set has nothing to fall back on
    "empty_store": (["eval", "method=model", "method.scorers=[behavioral:0.2,behavioral:1.0]"],
                    ["no trained model for actions", "in the store"]),
    "other_arch": (["eval", "method=model", "checkpoint={other_arch}"],
                   ["another architecture", "shape=[40, 40] (need [100, 100])"]),
    "truncated": (["eval", "method=model", "checkpoint={truncated}"],
                  ["cannot be read safely", "truncated"]),
}  # fmt: skip


@pytest.mark.parametrize(
    "args, needles",
    list(CLI_CASES.values()),
    ids=list(CLI_CASES),
)
def test_cli_bad_input_is_one_line_and_writes_nothing(args, needles, bad_checkpoints, tmp_path,
                                                       capsys, monkeypatch):  # fmt: skip
    from beexp.cli import main

    root = tmp_path / "runs"
    monkeypatch.chdir(tmp_path)
    argv = [a.format(**bad_checkpoints) for a in args] + ["progress=false", f"store.root={root}"]
    capsys.readouterr()
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("beexp: error: "), err
    assert "Traceback" not in err + out
    for needle in needles:
        assert needle in lines[0], lines[0]
    assert not root.exists()
    assert not (tmp_path / "outputs").exists()


def test_cli_bad_input_exit_status_in_a_subprocess(bad_checkpoints, tmp_path):
    root = tmp_path / "runs"
    for args in (
        ["eval", "method=model", f"checkpoint={bad_checkpoints['truncated']}"],
        ["train", "ablation=nope"],
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "beexp.cli", *args, f"store.root={root}"],
            cwd=tmp_path, env=subprocess_env(), capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert proc.returncode == 2, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert "Traceback" not in proc.stderr
    assert not root.exists()


def test_the_training_curves_are_tensorboard_scalars_equal_to_the_training_table(trained):
    """With the tensorboard extra (tensorboard=auto), every stored training row is a scalar
    at its episode in <store>/tensorboard/<run id>, read back with TensorBoard's own reader."""
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from beexp.experiment.tensorboard import SCALARS

    job, root, table = trained
    board = EventAccumulator(str(root / "tensorboard" / job.run_id))
    board.Reload()
    tags = set(board.Tags()["scalars"])
    assert {"episode/return", "episode/steps", "train/epsilon", "validation/steps"} <= tags
    for column, tag in SCALARS.items():
        expected = table[["episode", column]].dropna()
        if expected.empty:
            assert tag not in tags
            continue
        events = board.Scalars(tag)
        assert [e.step for e in events] == expected["episode"].tolist()
        np.testing.assert_allclose([e.value for e in events], expected[column], rtol=1e-6)


def test_tensorboard_setting_is_checked_in_one_line(monkeypatch):
    from beexp.experiment import tensorboard

    with pytest.raises(BeexpError, match="tensorboard=maybe: allowed auto, true, false"):
        tensorboard.check_mode("maybe")
    monkeypatch.setattr(tensorboard, "installed", lambda: False)
    with pytest.raises(BeexpError, match="the tensorboard package is not installed"):
        tensorboard.check_mode("true")
    assert tensorboard.check_mode("auto") == "auto"
    assert tensorboard.open_board("auto", "/nonexistent", "run") is None
    assert tensorboard.open_board("false", "/nonexistent", "run") is None
