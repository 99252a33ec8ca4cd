"""The Q-network (plain and dueling) and the Double-DQN TD update of thesis §4.4."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from beexp.agents.config import DQNConfig
from beexp.agents.dqn import double_dqn_target, linear_decay, make_optimizer, td_update
from beexp.agents.network import QNetwork, dueling_aggregate
from beexp.errors import BeexpError
from support.agents import (
    tiny_batch,
    tiny_nets,
)


# ---------------------------------------------------------- network and target
def test_double_dqn_target_by_hand():
    online = torch.tensor([[1.0, 3.0], [5.0, 2.0], [0.0, 0.5]])
    target = torch.tensor([[10.0, 20.0], [30.0, 40.0], [7.0, 8.0]])
    reward = torch.tensor([1.0, 2.0, 3.0])
    terminal = torch.tensor([0.0, 0.0, 1.0])
    y = double_dqn_target(online, target, reward, terminal, 0.9)
    # argmax from the online net (1, 0, 1), value from the target net (20, 30, 8), done masks
    torch.testing.assert_close(y, torch.tensor([1 + 0.9 * 20, 2 + 0.9 * 30, 3.0]))
    # not the vanilla DQN target max_a Q_target (which would give 2 + 0.9 * 40 in row 1)
    assert y[1] != 2 + 0.9 * 40


def test_dueling_aggregate_by_hand():
    value = torch.tensor([[1.0], [2.0]])
    advantage = torch.tensor([[1.0, 3.0], [0.0, -2.0]])
    torch.testing.assert_close(
        dueling_aggregate(value, advantage), torch.tensor([[0.0, 2.0], [3.0, 1.0]])
    )


def test_q_network_shapes_and_thesis_feature_size():
    torch.manual_seed(0)
    net = QNetwork(6, (100, 100), 2, hidden=32)
    assert net.features == 10_368  # 128 × 9 × 9 (thesis Eq. 4.11)
    assert QNetwork(6, (40, 40), 2, hidden=8).features == 128  # 40 → 9 → 3 → 1
    x = torch.rand(5, 6, 100, 100)
    q = net(x)
    assert q.shape == (5, 2)
    h = net.fc(net.encoder(x))
    v, a = net.value(h), net.advantage(h)
    torch.testing.assert_close(q, v + a - a.mean(dim=1, keepdim=True))
    torch.testing.assert_close(q.mean(dim=1, keepdim=True), v)  # mean_a Q(s, a) = V(s)


def test_q_network_plain_head():
    torch.manual_seed(0)
    net = QNetwork(6, (40, 40), 3, hidden=16, dueling=False)
    assert hasattr(net, "head") and not hasattr(net, "value") and not hasattr(net, "advantage")
    x = torch.rand(4, 6, 40, 40)
    q = net(x)
    assert q.shape == (4, 3)
    torch.testing.assert_close(q, net.head(net.fc(net.encoder(x))))


def test_linear_decay_of_epsilon():
    assert linear_decay(1.0, 0.05, 0.5, 0.0) == 1.0
    assert linear_decay(1.0, 0.05, 0.5, 0.25) == pytest.approx(0.525)
    assert linear_decay(1.0, 0.05, 0.5, 0.5) == pytest.approx(0.05)
    assert linear_decay(1.0, 0.05, 0.5, 0.9) == pytest.approx(0.05)


def test_dqn_config_validation():
    with pytest.raises(BeexpError, match="train.loss='foo'"):
        DQNConfig(loss="foo")
    with pytest.raises(BeexpError, match="gamma"):
        DQNConfig(gamma=1.0)
    with pytest.raises(BeexpError, match="eps_start"):
        DQNConfig(eps_start=0.1, eps_end=0.5)


# ------------------------------------------------------------------- TD update
@pytest.mark.parametrize("loss", ["huber", "mse"])
def test_td_update_loss_and_td_error_by_hand(loss):
    online, target = tiny_nets()
    batch = tiny_batch(reward_scale=3.0)
    config = DQNConfig(loss=loss, gamma=0.9, grad_clip=1.0, bf16=False)
    t = {k: torch.as_tensor(v) for k, v in batch.items()}
    with torch.no_grad():
        best = online(t["next_obs"]).argmax(dim=1)
        next_value = target(t["next_obs"]).gather(1, best[:, None]).squeeze(1)
        y = t["reward"] + 0.9 * (1 - t["terminal"]) * next_value
        q = online(t["obs"]).gather(1, t["action"][:, None]).squeeze(1)
    td = (y - q).numpy()
    if loss == "huber":
        per = np.where(np.abs(td) < 1, 0.5 * td**2, np.abs(td) - 0.5)
    else:
        per = td**2
    assert np.abs(td).max() > 1  # both branches of the Huber loss are exercised
    optimizer = make_optimizer(online, config, torch.device("cpu"))
    out = td_update(online, target, optimizer, batch, config, torch.device("cpu"))
    np.testing.assert_allclose(out["td_abs"], np.abs(td), rtol=1e-5, atol=1e-6)
    assert out["loss"] == pytest.approx(float(np.mean(batch["weight"] * per)), rel=1e-5)
    assert out["q_mean"] == pytest.approx(float(q.mean()), rel=1e-5, abs=1e-6)


def test_td_update_repeated_steps_reduce_the_loss():
    online, target = tiny_nets(1)
    batch = tiny_batch(1)
    config = DQNConfig(lr=1e-3, gamma=0.9, bf16=False)
    optimizer = make_optimizer(online, config, torch.device("cpu"))
    assert optimizer.param_groups[0]["lr"] == 1e-3
    losses = [
        td_update(online, target, optimizer, batch, config, torch.device("cpu"))["loss"]
        for _ in range(40)
    ]
    assert losses[-1] < 0.2 * losses[0], losses
    frozen = {k: v.clone() for k, v in target.state_dict().items()}
    td_update(online, target, optimizer, batch, config, torch.device("cpu"))
    for k, v in target.state_dict().items():  # the target network is never trained
        assert torch.equal(v, frozen[k])


def grads_after_one_step(online, target, batch, config):
    net = copy.deepcopy(online)
    optimizer = torch.optim.SGD(net.parameters(), lr=0.1)
    td_update(net, target, optimizer, batch, config, torch.device("cpu"))
    return [p.grad.clone() for p in net.parameters()], net


def test_zero_weight_removes_a_samples_gradient():
    online, target = tiny_nets(2)
    batch = tiny_batch(2, n=8)
    config = DQNConfig(grad_clip=1e9, gamma=0.9, bf16=False)  # no clipping: compare raw gradients
    j = 3
    zeroed = {k: v.copy() for k, v in batch.items()}
    zeroed["weight"][j] = 0.0
    changed = {k: v.copy() for k, v in zeroed.items()}
    changed["reward"][j] = 1e4  # whatever the zero-weighted sample says, it does not count
    changed["obs"][j] = 0.0
    removed = {k: np.delete(v, j, axis=0) for k, v in batch.items()}
    g_zero, net_zero = grads_after_one_step(online, target, zeroed, config)
    g_changed, net_changed = grads_after_one_step(online, target, changed, config)
    g_removed, _ = grads_after_one_step(online, target, removed, config)
    g_full, _ = grads_after_one_step(online, target, batch, config)
    for a, b, c in zip(g_zero, g_changed, g_removed, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-8)
        # the loss is a mean over the batch: B · grad(zeroed) = (B - 1) · grad(removed)
        torch.testing.assert_close(8 * a, 7 * c, rtol=1e-4, atol=1e-7)
    for a, b in zip(net_zero.parameters(), net_changed.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-8)
    # with its weight the sample does contribute
    assert any(not torch.allclose(8 * a, 7 * c) for a, c in zip(g_full, g_removed, strict=True))


def test_gradient_norm_is_clipped():
    online, target = tiny_nets(3)
    batch = tiny_batch(3)
    batch["reward"][:] = 1e6  # squared loss: the raw gradient grows with the TD error
    raw, _ = grads_after_one_step(
        online, target, batch, DQNConfig(loss="mse", grad_clip=1e12, bf16=False)
    )
    raw_norm = torch.linalg.vector_norm(torch.stack([torch.linalg.vector_norm(g) for g in raw]))
    assert raw_norm > 1e3  # clipping has something to do
    clipped, net = grads_after_one_step(
        online, target, batch, DQNConfig(loss="mse", grad_clip=1.0, bf16=False)
    )
    norm = torch.linalg.vector_norm(torch.stack([torch.linalg.vector_norm(g) for g in clipped]))
    assert norm <= 1.0 + 1e-4
    change = torch.linalg.vector_norm(
        torch.cat(
            [(a - b).ravel() for a, b in zip(net.parameters(), online.parameters(), strict=True)]
        )
    )
    assert change <= 0.1 * 1.0 + 1e-5  # SGD lr 0.1 times the clipped norm


def test_bf16_null_follows_the_hardware_and_keeps_old_run_ids(monkeypatch):
    """``train.bf16=null`` (the default) is bf16 where the device computes it natively and
    fp32 elsewhere; the train job resolves it, so its run id is that of the explicit value
    (a run made with the old default ``true`` keeps its id on bf16 hardware)."""
    from beexp.agents import dqn as dqn_module
    from support.jobs import compose_job

    cpu = torch.device("cpu")
    assert dqn_module.use_bf16(DQNConfig(bf16=True), cpu) is True
    assert dqn_module.use_bf16(DQNConfig(bf16=False), cpu) is False
    assert dqn_module.use_bf16(DQNConfig(), cpu) == dqn_module.native_bf16(cpu)
    for native in (True, False):
        monkeypatch.setattr(dqn_module, "native_bf16", lambda device, n=native: n)
        default = compose_job("train", "method=model", "train.device=cpu")
        explicit = compose_job("train", "method=model", "train.device=cpu", f"train.bf16={native}")
        assert default.dqn.bf16 is native and default.run_id == explicit.run_id
