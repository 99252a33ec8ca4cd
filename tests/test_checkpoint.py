"""Checkpoints (weights-only, architecture checks) and the shipped model."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from beexp.agents.checkpoint import FORMAT, check_compatible, load_checkpoint, save_checkpoint
from beexp.agents.policy import GreedyQPolicy, architecture, build_network
from beexp.agents.replay import quantized_observation
from beexp.errors import BeexpError
from support.agents import (
    SCORERS,
)


# ----------------------------------------------------------------- checkpoints
class Payload:
    """Unpickling this runs ``open(marker, "w")``: a weights-only loader must refuse it."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def tiny_checkpoint(path, shape=(40, 40), hidden=16, dueling=True, scorers=SCORERS, seed=0):
    torch.manual_seed(seed)
    arch = architecture((6, *shape), len(scorers), hidden, dueling)
    net = build_network(arch)
    save_checkpoint(
        path, {"architecture": arch, "scorers": list(scorers), "network": net.state_dict()}
    )
    return net, arch


def test_checkpoint_round_trip(tmp_path):
    net, arch = tiny_checkpoint(tmp_path / "a" / "model.pt", seed=1)
    assert not any(p.name.startswith(".tmp") for p in (tmp_path / "a").iterdir())
    payload = load_checkpoint(tmp_path / "a" / "model.pt")
    assert payload["format"] == FORMAT and payload["architecture"] == arch
    x = torch.rand(3, 6, 40, 40, generator=torch.Generator().manual_seed(0))
    fresh = build_network(arch)
    assert not torch.allclose(fresh(x), net(x))  # a fresh network differs ...
    fresh.load_state_dict(payload["network"])
    torch.testing.assert_close(fresh(x), net(x), rtol=0, atol=0)  # ... until loaded
    policy = GreedyQPolicy(tmp_path / "a" / "model.pt", (6, 40, 40), SCORERS)
    with torch.no_grad():
        torch.testing.assert_close(policy.network(x), net(x), rtol=0, atol=0)
    obs = x[0].numpy()
    with torch.no_grad():
        expected = int(net(torch.as_tensor(quantized_observation(obs))[None]).argmax())
    assert policy(obs, {}) == expected


def one_line_error(path) -> str:
    with pytest.raises(BeexpError) as info:
        load_checkpoint(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    return message


def test_checkpoint_loader_refuses_pickled_objects(tmp_path):
    marker = tmp_path / "code-ran"
    path = tmp_path / "evil.pt"
    torch.save({"format": FORMAT, "x": Payload(marker)}, path)
    assert "cannot be read safely" in one_line_error(path)
    assert not marker.exists()
    torch.load(path, weights_only=False)  # control: a full unpickle does run the code
    assert marker.exists()


def test_checkpoint_loader_refuses_bad_files(tmp_path):
    good = tmp_path / "good.pt"
    tiny_checkpoint(good)
    data = good.read_bytes()
    (tmp_path / "truncated.pt").write_bytes(data[: len(data) // 2])
    assert "cannot be read safely" in one_line_error(tmp_path / "truncated.pt")
    rng = np.random.default_rng(0)
    (tmp_path / "random.pt").write_bytes(rng.integers(0, 256, 4096, dtype=np.uint8).tobytes())
    one_line_error(tmp_path / "random.pt")
    torch.save({"network": {"w": torch.zeros(2)}}, tmp_path / "foreign.pt")
    assert "not a beexp DQN checkpoint" in one_line_error(tmp_path / "foreign.pt")
    torch.save(torch.zeros(3), tmp_path / "tensor.pt")
    assert "not a beexp DQN checkpoint" in one_line_error(tmp_path / "tensor.pt")
    assert "does not exist" in one_line_error(tmp_path / "missing.pt")


@pytest.mark.parametrize(
    "change",
    [
        {"hidden": 32},
        {"dueling": False},
        {"shape": [40, 48]},
        {"n_actions": 3},
        {"in_channels": 8},
    ],
)
def test_check_compatible_refuses_other_architectures(tmp_path, change):
    _, arch = tiny_checkpoint(tmp_path / "m.pt")
    payload = load_checkpoint(tmp_path / "m.pt")
    check_compatible(payload, arch, SCORERS, "m.pt")  # the same architecture passes
    key = next(iter(change))
    with pytest.raises(BeexpError, match=f"another architecture: {key}=") as info:
        check_compatible(payload, {**arch, **change}, SCORERS, "m.pt")
    assert "\n" not in str(info.value)


def test_check_compatible_refuses_another_alpha_set(tmp_path):
    _, arch = tiny_checkpoint(tmp_path / "m.pt")
    payload = load_checkpoint(tmp_path / "m.pt")
    for scorers in (["behavioral:0.2", "behavioral:3.0"], SCORERS[::-1], SCORERS[:1]):
        with pytest.raises(BeexpError, match="trained for actions"):
            check_compatible(payload, arch, scorers, "m.pt")


def test_greedy_policy_refuses_another_observation_shape(tmp_path):
    tiny_checkpoint(tmp_path / "m.pt")
    with pytest.raises(BeexpError, match="another architecture: shape="):
        GreedyQPolicy(tmp_path / "m.pt", (6, 100, 100), SCORERS)
    with pytest.raises(BeexpError, match="trained for actions"):
        GreedyQPolicy(tmp_path / "m.pt", (6, 40, 40), ["behavioral:0.2", "behavioral:1.0"])


@pytest.mark.parametrize(
    "name, scorers, observation",
    [
        ("model.pt", ("behavioral:0.2", "behavioral:5.0"), "full"),
        ("model_window.pt", ("behavioral:0.2", "behavioral:5.0"), "window"),
    ],
)
def test_a_greedy_policy_runs_on_one_thread_with_the_q_values_of_any_thread_count(
    name, scorers, observation
):
    """The greedy policy sets one torch thread (batch-1 forward passes, parallel episodes from
    the workers); the shipped grid networks' Q values are bit for bit those of more threads, so
    no stored episode depends on the count."""
    from beexp.agents.shipped import models_dir
    from beexp.sim.env import ExplorationEnv

    env = ExplorationEnv(scorers=list(scorers), observation=observation)
    before = torch.get_num_threads()
    try:
        policy = GreedyQPolicy(models_dir() / name, env.observation_space.shape, scorers,
                               observation)  # fmt: skip
        assert torch.get_num_threads() == 1
        frames, (frame, _) = [], env.reset(seed=3)
        for k in range(6):
            frames.append(frame)
            frame, *_ = env.step(k % 2)
        batch = torch.as_tensor(np.stack(frames))
        q = {}
        for threads in (1, 2, 4):
            torch.set_num_threads(threads)
            with torch.no_grad():
                q[threads] = torch.cat([policy.network(batch[i : i + 1]) for i in range(6)])
        assert all(torch.equal(q[1], q[t]) for t in q)
    finally:
        torch.set_num_threads(before)


# --------------------------------------------------------------- shipped model
def test_exported_model_is_small_weights_only_and_checksummed(tmp_path):
    from beexp.agents import shipped

    net, arch = tiny_checkpoint(tmp_path / "best.pt")
    path = shipped.export(tmp_path / "best.pt", "tiny", tmp_path / "models")
    payload = torch.load(path, map_location="cpu", weights_only=True)  # loads weights-only
    assert all(t.dtype == torch.float16 for t in payload["network"].values())
    found, name, entry = shipped.shipped_checkpoint(SCORERS, tmp_path / "models")
    assert (found, name, entry["file"]) == (path, "tiny", "tiny.pt")
    assert shipped.manifest(tmp_path / "models")["tiny"]["sha256"] == shipped.sha256(path)
    # the greedy policy of the shipped file acts like the float16-rounded network
    policy = GreedyQPolicy(path, (6, 40, 40), SCORERS)
    x = torch.rand(5, 6, 40, 40, generator=torch.Generator().manual_seed(2))
    rounded = build_network(arch)
    rounded.load_state_dict({k: v.half().float() for k, v in net.state_dict().items()})
    with torch.no_grad():
        torch.testing.assert_close(policy.network(x), rounded(x))
    # another action set finds nothing; a changed byte is refused in one line
    assert shipped.shipped_checkpoint(["behavioral:0.2"], tmp_path / "models") is None
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(BeexpError, match="differs from the manifest") as info:
        shipped.shipped_checkpoint(SCORERS, tmp_path / "models")
    assert "\n" not in str(info.value)


def test_every_shipped_model_matches_its_manifest_and_has_a_card():
    """Each entry of the package's MANIFEST.json names a file of that SHA-256 with its card
    beside it (``<name>.md`` titled with the name), and every checkpoint file of the folder
    has an entry."""
    from beexp.agents import shipped

    folder = shipped.models_dir()
    entries = shipped.manifest(folder)
    assert {entry["file"] for entry in entries.values()} == {p.name for p in folder.glob("*.pt")}
    for name, entry in entries.items():
        assert shipped.sha256(folder / entry["file"]) == entry["sha256"], name
        card = folder / f"{name}.md"
        assert card.read_text().startswith(f"# Model card: `{name}` (`{entry['file']}`)"), name


def test_of_two_shipped_models_for_one_action_set_the_methods_own_is_used(tmp_path):
    from beexp.agents import shipped

    tiny_checkpoint(tmp_path / "best.pt")
    for name in ("model_office", "model", "a_first"):
        shipped.export(tmp_path / "best.pt", name, tmp_path / "models")
    assert shipped.shipped_checkpoint(SCORERS, tmp_path / "models", prefer="model")[1] == "model"
    assert shipped.shipped_checkpoint(SCORERS, tmp_path / "models")[1] == "a_first"


def test_model_checkpoint_order_explicit_store_then_shipped(trained, tmp_path, monkeypatch):
    """checkpoint=PATH or a training run id, else the newest run (of ablation=), else the
    shipped model; each policy gets its own method label."""
    from beexp.agents import shipped
    from beexp.experiment.model_source import locate_checkpoint

    job, root, _ = trained
    best = job.checkpoint_dir() / "best.pt"
    tiny_checkpoint(tmp_path / "best.pt")
    shipped.export(tmp_path / "best.pt", "tiny", tmp_path / "models")
    monkeypatch.setattr(shipped, "models_dir", lambda: tmp_path / "models")
    short = job.run_id.removeprefix("train-")
    by_path = locate_checkpoint(root, "model", SCORERS, str(best))
    by_run = locate_checkpoint(root, "model", SCORERS, job.run_id)
    newest = locate_checkpoint(root, "model", SCORERS)
    for source in (by_path, by_run, newest):
        assert source.path == str(best) and source.train_run == job.run_id
        assert source.method_label("model") == f"model@{short}"
        assert source.ablation == "dueling_per_coverage" and source.sha256 == sha256_of(best)
    assert "newest training run" in newest.how and "training run" in by_run.how
    latest = locate_checkpoint(root, "model", SCORERS, str(job.checkpoint_dir() / "latest.pt"))
    assert latest.tag == f"{short}:latest"  # another file of the run: another label
    assert locate_checkpoint(root, "model", SCORERS, ablation="dueling_per_coverage") == newest
    shipped_model = locate_checkpoint(tmp_path / "empty", "model", SCORERS)
    assert shipped_model.path == str(tmp_path / "models" / "tiny.pt")
    assert shipped_model.tag == "shipped:tiny" and "shipped model 'tiny'" in shipped_model.how
    for bad, words in (
        ("train-none-0123456789", "no training run of that id"),
        (str(tmp_path / "nope.pt"), "does not exist"),
        (str(tmp_path), "is a folder"),
    ):
        with pytest.raises(BeexpError, match=words):
            locate_checkpoint(root, "model", SCORERS, bad)
    with pytest.raises(BeexpError, match="no trained model"):
        locate_checkpoint(tmp_path / "empty", "model", ["behavioral:0.2", "shannon"])
    with pytest.raises(BeexpError, match="of ablation 'per_coverage'"):
        locate_checkpoint(root, "model", SCORERS, ablation="per_coverage")


def sha256_of(path) -> str:
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def test_a_checkpoint_whose_tensors_do_not_fit_its_architecture_is_one_line(tmp_path):
    """It unpickles safely and names the right architecture, but holds another network."""
    _, arch = tiny_checkpoint(tmp_path / "m.pt", hidden=16)
    payload = load_checkpoint(tmp_path / "m.pt")
    other = build_network({**arch, "hidden": 8}).state_dict()
    save_checkpoint(tmp_path / "bad.pt", {**payload, "network": other})
    with pytest.raises(BeexpError, match="does not fit its recorded architecture") as info:
        GreedyQPolicy(tmp_path / "bad.pt", (6, 40, 40), SCORERS)
    assert "\n" not in str(info.value) and "size mismatch" in str(info.value)
    with pytest.raises(BeexpError, match="is a folder"):
        load_checkpoint(tmp_path)
