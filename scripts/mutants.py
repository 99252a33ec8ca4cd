"""A hand-made mutation run: one-line mutations of env, rollout, runner and analysis, each
checked by the test files that cover the module (docs/testing.md).

    python scripts/mutants.py            # prints one row per mutant and the kill rate
    python scripts/mutants.py coverage   # only the mutants whose description contains "coverage"

Each mutant replaces one exact source line, runs ``pytest -x -q -p no:cacheprovider`` on its
test files with the ``ci`` hypothesis profile, and restores the file (also on Ctrl-C). A mutant
is killed when the tests fail.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENV_TESTS = ["tests/test_env.py", "tests/test_motion.py"]
RUNNER_TESTS = ["tests/test_eval.py", "-k", "rerun or fewer_episodes or resum"]
ROLLOUT_TESTS = ["tests/test_rollout.py", "tests/test_env.py"]
# (file, original line's text, mutated text, tests, what the mutation means)
MUTANTS = [
    (
        "src/beexp/sim/navigation/motion.py",
        "out_coverage[taken] = known_counted / n_counted if n_counted else 1.0",
        "out_coverage[taken] = known_counted / np.count_nonzero(~occupied)",
        ENV_TESTS,
        "coverage over all free cells",
    ),
    (
        "src/beexp/sim/scoring/scorers.py",
        "row = -path_m",
        "row = path_m",
        [*ENV_TESTS, "tests/test_scorers.py"],
        "nearest picks the farthest",
    ),
    (
        "src/beexp/sim/settings.py",
        "return reward - self.failure_penalty if failed else reward",
        "return reward",
        ENV_TESTS,
        "failure penalty never paid",
    ),
    (
        "src/beexp/sim/settings.py",
        "reward -= self.step_penalty * steps",
        "reward -= self.step_penalty * 1",
        ENV_TESTS,
        "step penalty per decision",
    ),
    (
        "src/beexp/sim/navigation/motion.py",
        "elif steps >= budget:",
        "elif steps > budget:",
        ENV_TESTS,
        "max_steps off by one",
    ),
    (
        "src/beexp/sim/navigation/motion.py",
        "target = min(s + step_cells, arc[-1])",
        "target = min(s + step_cells + 1.0, arc[-1])",
        ENV_TESTS,
        "motion step one cell long",
    ),
    (
        "src/beexp/sim/navigation/motion.py",
        "if not replanned and path_blocked(path[at:], log_odds, footprint, occupied_log_odds):",
        "if False:",
        ENV_TESTS,
        "never re-plan",
    ),
    (
        "src/beexp/sim/navigation/motion.py",
        "if replanned and s == 0.0:",
        "if False:",
        ENV_TESTS,
        "re-plan a stalled path again (no progress rule)",
    ),
    (
        "src/beexp/sim/scoring/scorers.py",
        "row = -euclidean_m()",
        "row = -path_m",
        [*ENV_TESTS, "tests/test_scorers.py"],
        "euclidean uses path length",
    ),
    (
        "src/beexp/experiment/rollout.py",
        "out[threshold] = float(reached[0] + 1) if len(reached) else math.nan",
        "out[threshold] = float(reached[0]) if len(reached) else math.nan",
        ROLLOUT_TESTS,
        "time to coverage off by one",
    ),
    (
        "src/beexp/experiment/rollout.py",
        "result.return_ += reward",
        "result.return_ = reward",
        ROLLOUT_TESTS,
        "return keeps the last reward only",
    ),
    (
        "src/beexp/experiment/runner.py",
        "todo = [i for i in range(job.episodes) if i not in done]",
        "todo = list(range(job.episodes))",
        ["tests/test_eval.py"],
        "resume re-runs everything",
    ),
    (
        "src/beexp/experiment/runner.py",
        "episodes=max(job.episodes, max(done) + 1 if done else 0),",
        "episodes=job.episodes,",
        ["tests/test_eval.py"],
        "runs.episodes may drop",
    ),
    (
        "src/beexp/analysis/tables.py",
        'joined = left.merge(right, on="episode", suffixes=("", "_ref")).sort_values("episode")',
        "joined = pd.concat([left.reset_index(drop=True), "
        'right.reset_index(drop=True).add_suffix("_ref")], axis=1)',
        ["tests/test_tables.py"],
        "pairs joined by row position",
    ),
    (
        "src/beexp/analysis/stats.py",
        "confidence_level=confidence,",
        "confidence_level=2 * confidence - 1,",
        ["tests/test_tables.py", "tests/test_stats.py"],
        "bootstrap interval at the wrong level",
    ),
    (
        "src/beexp/analysis/stats.py",
        "p = k / n",
        "p = k / (n + 1)",
        ["tests/test_stats.py", "tests/test_tables.py", "tests/test_schedule.py"],
        "Wilson point estimate biased",
    ),
]


def main() -> int:
    env = {**os.environ, "HYPOTHESIS_PROFILE": "ci"}
    chosen = [m for m in MUTANTS if not sys.argv[1:] or any(w in m[4] for w in sys.argv[1:])]
    killed = 0
    print("| module | mutation | tests | killed |\n| --- | --- | --- | --- |")
    for path, old, new, tests, meaning in chosen:
        file = ROOT / path
        text = file.read_text()
        if text.count(old) != 1:
            sys.exit(f"{path}: the line to mutate is not there exactly once: {old!r}")
        try:
            file.write_text(text.replace(old, new))
            run = subprocess.run(
                [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests],
                cwd=ROOT, env=env, capture_output=True, text=True,
            )  # fmt: skip
        finally:
            file.write_text(text)
        dead = run.returncode != 0
        killed += dead
        files = " ".join(Path(t).name for t in tests if t.startswith("tests/"))
        verdict = "yes" if dead else "**no**"
        print(f"| {path.split('/')[-1]} | {meaning} | {files} | {verdict} |", flush=True)
    print(f"\nkilled {killed} of {len(chosen)} ({100 * killed / len(chosen):.0f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
