"""``beexp store check --repair``: carry out what :func:`beexp.experiment.store_check.check_store`
found. Corrupt files move aside into ``<root>/quarantine/`` (same relative path; nothing is
deleted but orphan temporaries) and the runs to re-run are named: re-running a run's command
resumes it, so it recomputes exactly what was moved aside.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from beexp.experiment.store import unwritable_store
from beexp.experiment.store_check import QUARANTINE, REMOVE, CheckReport, Problem


@dataclass
class RepairReport:
    """What :func:`repair_store` did: files moved (source, destination), temporaries removed,
    problems it could not repair, and the runs to re-run (run id → how)."""

    root: Path
    moved: list[tuple[Path, Path]] = field(default_factory=list)
    removed: list[Path] = field(default_factory=list)
    left: list[Problem] = field(default_factory=list)
    reruns: dict[str, str] = field(default_factory=dict)

    def summary(self) -> str:
        """The final line of ``beexp store check --repair``."""
        left = f"; {len(self.left)} problem(s) left that --repair cannot fix" if self.left else ""
        again = f"; re-run {len(self.reruns)} run(s) (listed above)" if self.reruns else ""
        return (
            f"{self.root}: moved {len(self.moved)} file(s) to {self.root / QUARANTINE}/, "
            f"removed {len(self.removed)} temporary file(s){again}{left}"
        )


def repair_store(report: CheckReport) -> RepairReport:
    """Repair what ``report`` found: move corrupt files into ``<root>/quarantine/``, remove
    orphan temporaries, name the runs to re-run. Never deletes anything else.

    Raises:
        BeexpError: the OS refused a move (a read-only store), one line.
    """
    root = report.root
    done = RepairReport(root)
    moved: set[Path] = set()
    for problem in report.problems:
        if problem.action is None and problem.rerun is None:
            done.left.append(problem)
            continue
        try:
            if problem.action == REMOVE:
                problem.path.unlink(missing_ok=True)
                done.removed.append(problem.path)
            for source in problem.moves:
                if source not in moved and source.exists():
                    target = _quarantine_path(root, source)
                    target.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(source, target)
                    moved.add(source)
                    done.moved.append((source, target))
        except PermissionError as exc:
            raise unwritable_store(root, exc) from None
        if problem.rerun:
            done.reruns[problem.rerun] = report.reruns[problem.rerun]
    return done


def _quarantine_path(root: Path, source: Path) -> Path:
    """Where ``source`` goes: ``<root>/quarantine/<its path in the store>``, with ``.1``,
    ``.2``, … appended when an earlier repair put a file of that name there."""
    target = root / QUARANTINE / source.relative_to(root)
    n = 0
    while target.exists():
        n += 1
        target = target.with_name(f"{source.name}.{n}")
    return target
