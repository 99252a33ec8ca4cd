"""Training curves as TensorBoard scalars (docs/train.md, "Watching a run").

With the ``tensorboard`` extra installed (``pip install beexp[tensorboard]``), ``beexp train``
writes every training row it stores as scalars to ``<store.root>/tensorboard/<run id>/``,
at the step of the training episode, so that ``tensorboard --logdir runs/tensorboard`` shows
every run of a store side by side (a seed sweep, the ablations):

| tag | training column |
| --- | --- |
| ``episode/return``, ``episode/steps``, ``episode/coverage`` | return, steps, final_coverage |
| ``train/epsilon``, ``train/loss``, ``train/q_mean``, ``train/updates`` | ε, loss, Q, updates |
| ``validation/steps``, ``validation/success``, ``validation/return`` | the greedy validation |

Rows are written when the trainer checkpoints them into the store, so a resumed run never
writes an episode twice and the board shows exactly the store's training table. NaN values
(no update yet, no validation at that episode) are left out.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

from beexp.errors import BeexpError

SCALARS = {
    "return": "episode/return",
    "steps": "episode/steps",
    "final_coverage": "episode/coverage",
    "epsilon": "train/epsilon",
    "loss": "train/loss",
    "q_mean": "train/q_mean",
    "updates": "train/updates",
    "eval_steps": "validation/steps",
    "eval_success": "validation/success",
    "eval_return": "validation/return",
}
MODES = ("auto", "true", "false")
BOARD_DIR = "tensorboard"


def installed() -> bool:
    """Whether the ``tensorboard`` package (the extra) can be imported."""
    return importlib.util.find_spec("tensorboard") is not None


def check_mode(mode) -> str:
    """``tensorboard=auto|true|false`` as text; true without the package is refused."""
    text = str(mode).lower()
    if text not in MODES:
        raise BeexpError(f"tensorboard={mode}: allowed auto, true, false")
    if text == "true" and not installed():
        raise BeexpError(
            "tensorboard=true: the tensorboard package is not installed "
            "(pip install 'beexp[tensorboard]', or tensorboard=auto)"
        )
    return text


class TrainingBoard:
    """A run's TensorBoard event folder; :meth:`write` adds training rows as scalars."""

    def __init__(self, folder: Path):
        from torch.utils.tensorboard import SummaryWriter

        self.folder = Path(folder)
        self.writer = SummaryWriter(log_dir=str(self.folder))

    def write(self, rows: list[dict]) -> None:
        for row in rows:
            for column, tag in SCALARS.items():
                value = row.get(column)
                if value is not None and math.isfinite(float(value)):
                    self.writer.add_scalar(tag, float(value), global_step=int(row["episode"]))
        self.writer.flush()

    def close(self) -> None:
        self.writer.close()


def open_board(mode: str, store_root, run_id: str) -> TrainingBoard | None:
    """The run's board, or None when ``mode`` is false, or auto without the package."""
    if mode == "false" or (mode == "auto" and not installed()):
        return None
    return TrainingBoard(Path(store_root) / BOARD_DIR / run_id)
