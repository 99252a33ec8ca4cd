"""Double DQN with a dueling head and prioritized replay (thesis §4.4): settings and TD update."""

from __future__ import annotations

import torch
from torch import nn

from beexp.agents.config import DQNConfig
from beexp.errors import BeexpError


def linear_decay(start: float, end: float, fraction: float, progress: float) -> float:
    """Linear from ``start`` to ``end`` over the first ``fraction`` of training, then ``end``."""
    return end + (start - end) * max(0.0, 1.0 - progress / fraction)


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise BeexpError("train.device=cuda but no CUDA device is available: use auto or cpu")
    return torch.device(name)


def native_bf16(device: torch.device) -> bool:
    """Whether ``device`` computes bfloat16 natively: CUDA with bf16 support, or a CPU with
    AVX512-BF16 or AMX tiles. Elsewhere torch emulates bf16 autocast: on the AVX2-only
    development CPU an update took ~11× as long as in fp32 (docs/train.md)."""
    if device.type == "cuda":
        return bool(torch.cuda.is_bf16_supported())
    probes = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")  # torch.cpu, private
    return any(bool(getattr(torch.cpu, name, lambda: False)()) for name in probes)


def use_bf16(config: DQNConfig, device: torch.device) -> bool:
    """``config.bf16``, or where it is null (the default) :func:`native_bf16`."""
    return native_bf16(device) if config.bf16 is None else bool(config.bf16)


def double_dqn_target(next_q_online, next_q_target, reward, terminal, gamma):
    """y = r + γ (1 − done) Q_θ⁻(s', argmax_a' Q_θ(s', a')) (Double DQN, thesis §4.4).

    ``gamma`` is a float or a per-sample tensor (γ^Δsteps for semi-MDP discounting).
    """
    best = next_q_online.argmax(dim=1, keepdim=True)
    return reward + gamma * (1.0 - terminal) * next_q_target.gather(1, best).squeeze(1)


def td_update(
    online: nn.Module,
    target: nn.Module,
    optimizer,
    batch: dict,
    config: DQNConfig,
    device: torch.device,
) -> dict:
    """One Double-DQN gradient step on a replay batch; returns loss, mean Q and |δ| per sample.

    The whole TD update in one place: the Double DQN target (γ per decision, or γ^Δsteps with
    ``discount=step``; no bootstrap after a terminal transition, bootstrap after truncation),
    the importance-weighted Huber (or squared) TD error of Eq. 4.9, the gradient clipped to
    norm ``grad_clip``.
    """

    def tensor(name, dtype=torch.float32):
        return torch.as_tensor(batch[name], dtype=dtype, device=device)

    obs, next_obs = tensor("obs"), tensor("next_obs")
    action = tensor("action", torch.int64)
    reward, terminal, weight = tensor("reward"), tensor("terminal"), tensor("weight")
    # γ per decision (the thesis), or γ^Δsteps over the decision's motion steps (semi-MDP).
    gamma = config.gamma if config.discount == "decision" else config.gamma ** tensor("duration")
    bf16 = use_bf16(config, device)
    autocast = torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16)
    with torch.no_grad(), autocast:
        y = double_dqn_target(
            online(next_obs).float(), target(next_obs).float(), reward, terminal, gamma
        )
    with autocast:
        q = online(obs).float().gather(1, action[:, None]).squeeze(1)
    td = y - q
    if config.loss == "huber":
        per_sample = nn.functional.smooth_l1_loss(q, y, reduction="none")
    else:
        per_sample = td.pow(2)
    loss = (weight * per_sample).mean()
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    nn.utils.clip_grad_norm_(online.parameters(), config.grad_clip)
    optimizer.step()
    return {
        "loss": float(loss.detach()),
        "q_mean": float(q.detach().mean()),
        "td_abs": td.detach().abs().cpu().numpy(),
    }


def make_optimizer(network: nn.Module, config: DQNConfig, device: torch.device):
    fused = config.fused_adam and device.type in ("cpu", "cuda")
    try:
        return torch.optim.Adam(network.parameters(), lr=config.lr, fused=fused)
    except (RuntimeError, TypeError):  # a torch build without fused Adam for this device
        return torch.optim.Adam(network.parameters(), lr=config.lr)


def rollout_update(online: nn.Module, optimizer, batch: dict, config: DQNConfig, device) -> dict:
    """One gradient step of ``train.algorithm=rollout``: the Huber (or squared) error between
    Q(s, i) and the scaled Monte-Carlo return G_i of every candidate row i of the batch's
    tables (G_i: choose i, then the nearest frontier to the episode's end; undiscounted, so
    Q is Q^nearest(s, i) of Eq. 4.1's return), averaged over the rows with a candidate; the
    gradient clipped to norm ``grad_clip``. Returns the loss and the mean Q of those rows."""
    obs = torch.as_tensor(batch["obs"], dtype=torch.float32, device=device)
    returns = torch.as_tensor(batch["returns"], dtype=torch.float32, device=device)
    valid = torch.isfinite(returns)
    target = torch.where(valid, returns, torch.zeros_like(returns))
    autocast = torch.autocast(device.type, dtype=torch.bfloat16, enabled=use_bf16(config, device))
    with autocast:
        q = online(obs).float()
    q_valid, y_valid = q[valid], target[valid]
    if config.loss == "huber":
        loss = nn.functional.smooth_l1_loss(q_valid, y_valid)
    else:
        loss = (q_valid - y_valid).pow(2).mean()
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    nn.utils.clip_grad_norm_(online.parameters(), config.grad_clip)
    optimizer.step()
    return {"loss": float(loss.detach()), "q_mean": float(q_valid.detach().mean())}
