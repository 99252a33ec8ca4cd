"""The soak: many episodes of every heuristic over many maps, checking that every decision
makes progress and that every truncated episode spent its budget driving
(docs/testing.md, "The soak").

    python -m beexp.experiment.soak            # the full soak (make soak): >= 2,000 episodes
    python -m beexp.experiment.soak --small    # the small one the test suite runs

A case is one map family at one resolution and size (generated offices and classrooms at
0.1, 0.05 and 0.025 m and 10–20 m sides; every shipped map at its own resolution and at
finer ones); every heuristic method runs its episodes on every case. Each decision is
checked against the progress rule of docs/simulation.md ("Motion"):

* **over the re-plan bound**: two re-plans of one decision with no distance driven between
  them (the env's ``replans_at_m`` not strictly increasing). The bound holds by construction
  when a re-planned path that is blocked again before the robot moved ends the decision; a
  decision over it is a livelock in the making.
* **truncated, unexplained**: an episode that ran out of budget while more than
  ``STALL_SHARE`` of its budget went to decisions that did not move the robot (a stall, not
  exploration). A truncated episode whose budget went into driving is *explained*: the map
  was larger than the budget could cover with that method.
* **runaway**: an episode still running after ``budget + RUNAWAY_DECISIONS`` decisions (the
  soak stops it): decisions that take no motion step and never end the episode.

The report gives the counts per case and method, the largest re-plan count of one decision,
and each truncated episode with its explanation; :func:`main` exits 1 when any check fails.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

from beexp.experiment.methods import available_methods, load_method, make_policy
from beexp.experiment.rollout import make_env, policy_rng
from beexp.experiment.seeds import episode_seed

STALL_SHARE = 0.05  # budget share of non-moving decisions above which a truncation is a stall
RUNAWAY_DECISIONS = 1000  # decisions beyond the step budget after which an episode is a runaway
SHIPPED_MAPS = ("sample_office", "generated_floor", "turtlebot3_world", "mrpt_uwb_hall")


@dataclass(frozen=True)
class Case:
    """One map family at one resolution: ``env`` are the env settings (besides the scorers),
    ``episodes`` per method; ``start``: a start cell for every episode (None: drawn)."""

    name: str
    env: dict
    episodes: int
    start: tuple | None = None


def _generated(layout: str, resolution_m: float, side_m: float, episodes: int) -> Case:
    cells = round(side_m / resolution_m)
    env = dict(layout=layout, resolution_m=resolution_m, map_rows=cells, map_cols=cells)
    env.update(max_steps_per_m2=5.4)  # the ros* configs' budget: larger maps get more steps
    return Case(f"{layout} {side_m:g} m @ {resolution_m:g} m", env, episodes)


def _shipped(name: str, resolution_m: float, episodes: int) -> Case:
    env = dict(
        map_path=f"pkg://beexp/data/maps/{name}.yaml",
        resolution_m=resolution_m,
        max_steps_per_m2=5.4,  # the ros* env configs' budget
    )
    return Case(f"{name} @ {resolution_m:g} m", env, episodes)


def full_cases() -> list[Case]:
    """The full soak: 2,160 episodes with the 9 heuristics (240 per method)."""
    return [
        _generated("office", 0.1, 10, 20),
        _generated("classroom", 0.1, 10, 20),
        _generated("office", 0.1, 20, 10),
        _generated("office", 0.05, 10, 20),
        _generated("classroom", 0.05, 10, 20),
        _generated("office", 0.05, 15, 10),
        _generated("office", 0.025, 10, 10),
        _generated("classroom", 0.025, 10, 10),
        _shipped("sample_office", 0.1, 20),
        _shipped("sample_office", 0.05, 10),
        _shipped("turtlebot3_world", 0.1, 20),
        _shipped("turtlebot3_world", 0.05, 10),
        _shipped("turtlebot3_world", 0.025, 10),
        _shipped("mrpt_uwb_hall", 0.1, 20),
        _shipped("mrpt_uwb_hall", 0.05, 20),
        _shipped("generated_floor", 0.1, 4),
        _shipped("generated_floor", 0.05, 6),
    ]


def small_cases() -> list[Case]:
    """The soak of the test suite: a few episodes on a generated map at 0.05 m and on the real
    hall at 0.05 m, where blocked re-plans are frequent."""
    return [_generated("office", 0.05, 6, 1), _shipped("mrpt_uwb_hall", 0.05, 1)]


def heuristics() -> list[str]:
    """Every shipped method that needs no trained network."""
    return [m for m in available_methods() if load_method(m).policy != "model"]


@dataclass
class EpisodeCheck:
    """What the soak found in one episode."""

    case: str
    method: str
    episode: int
    outcome: str
    steps: int
    budget: int
    coverage: float
    decisions: int
    max_replans: int
    over_bound: int  # decisions with two re-plans and no distance driven between them
    stalled_steps: int  # motion steps of decisions that did not move the robot
    ends: Counter = field(default_factory=Counter)  # decision_end → decisions
    runaway: bool = False

    @property
    def unexplained(self) -> bool:
        """A truncation that a stall, not the map's size, explains (module docstring)."""
        stalled = self.stalled_steps > STALL_SHARE * self.budget
        return self.runaway or (self.outcome == "truncated" and stalled)

    def explanation(self) -> str:
        if self.runaway:
            return f"runaway: {self.decisions} decisions, {self.steps} steps"
        cause = "stalled" if self.unexplained else "budget spent driving"
        return (
            f"{cause}: {self.steps}/{self.budget} steps, {self.stalled_steps} in decisions "
            f"that did not move the robot, coverage {self.coverage:.3f}"
        )


def check_episode(case: Case, method_name: str, episode: int) -> EpisodeCheck:
    """Run one episode of ``method_name`` on ``case`` and check its decisions."""
    method = load_method(method_name)
    env = _env(case, method_name)
    seed = episode_seed(0, episode)
    policy = make_policy(method, policy_rng(seed), None, env.observation_space.shape, "none")
    options = None if case.start is None else {"start": case.start}
    observation, info = env.reset(seed=seed, options=options)
    budget = info["budget"]
    check = EpisodeCheck(case.name, method_name, episode, "running", 0, budget, 0.0, 0, 0, 0, 0)
    path_m, steps = 0.0, 0
    done = False
    while not done:
        if check.decisions >= budget + RUNAWAY_DECISIONS:
            check.runaway = True
            break
        observation, _, terminated, truncated, info = env.step(policy(observation, info))
        done = terminated or truncated
        check.decisions += 1
        decision = info["decision"]
        at_m = decision.replans_at_m
        check.max_replans = max(check.max_replans, decision.replans)
        check.over_bound += any(b <= a for a, b in zip(at_m, at_m[1:], strict=False))
        if info["path_m"] == path_m:
            check.stalled_steps += info["steps"] - steps
        path_m, steps = info["path_m"], info["steps"]
        check.ends[decision.decision_end] += 1
    check.outcome, check.steps, check.coverage = info["outcome"], steps, float(info["coverage"])
    return check


_ENVS: dict = {}


def _env(case: Case, method_name: str):
    """The env of ``case`` with ``method_name``'s scorers, kept per process (map set-up once)."""
    key = (case.name, method_name)
    if key not in _ENVS:
        _ENVS[key] = make_env(load_method(method_name), observation="none", **case.env)
    return _ENVS[key]


def _run(task) -> list[EpisodeCheck]:
    case, method = task
    checks = [check_episode(case, method, i) for i in range(case.episodes)]
    _ENVS.clear()  # one map's set-up at a time per process
    return checks


def run_soak(cases: list[Case], methods: list[str], workers: int = 1) -> list[EpisodeCheck]:
    """Every episode of every case and method, over ``workers`` processes (a case and method
    per task, so that a process sets up each map once per method)."""
    tasks = [(c, m) for c in cases for m in methods]
    if workers <= 1:
        return [check for t in tasks for check in _run(t)]
    with ProcessPoolExecutor(workers) as pool:
        return [check for checks in pool.map(_run, tasks) for check in checks]


def report(checks: list[EpisodeCheck]) -> tuple[str, bool]:
    """The soak's report (Markdown) and whether every check passed."""
    rows = {}
    for c in checks:
        row = rows.setdefault(
            (c.case, c.method), dict(n=0, truncated=0, unexplained=0, over=0, max_rp=0, dec=0)
        )
        row["n"] += 1
        row["dec"] += c.decisions
        row["truncated"] += c.outcome == "truncated"
        row["unexplained"] += c.unexplained
        row["over"] += c.over_bound
        row["max_rp"] = max(row["max_rp"], c.max_replans)
    ends = Counter()
    for c in checks:
        ends.update(c.ends)
    over = sum(c.over_bound for c in checks)
    unexplained = sum(c.unexplained for c in checks)
    truncated = [c for c in checks if c.outcome == "truncated" or c.runaway]
    lines = [
        f"{len(checks)} episodes, {sum(c.decisions for c in checks)} decisions; "
        f"decisions over the re-plan bound: {over}; truncated: {len(truncated)}, "
        f"unexplained: {unexplained}",
        "",
        "decision ends: " + ", ".join(f"{k} {v}" for k, v in sorted(ends.items(), key=str)),
        "",
        "| case | method | episodes | decisions | truncated | unexplained | over bound | "
        "most re-plans in a decision |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for (case, method), r in rows.items():
        lines.append(
            f"| {case} | {method} | {r['n']} | {r['dec']} | {r['truncated']} | "
            f"{r['unexplained']} | {r['over']} | {r['max_rp']} |"
        )
    if truncated:
        lines += ["", "Truncated episodes:", ""]
        lines += [
            f"* {c.case}, {c.method}, episode {c.episode}: {c.explanation()}" for c in truncated
        ]
    return "\n".join(lines), over == 0 and unexplained == 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--small", action="store_true", help="the test suite's small soak")
    parser.add_argument("--workers", type=int, default=2, help="episode processes (default 2)")
    parser.add_argument("--out", help="also write the report to this Markdown file")
    args = parser.parse_args(argv)
    cases = small_cases() if args.small else full_cases()
    start = time.perf_counter()
    checks = run_soak(cases, heuristics(), max(1, args.workers))
    text, passed = report(checks)
    minutes = (time.perf_counter() - start) / 60
    text += f"\n\n{'passed' if passed else 'FAILED'} in {minutes:.1f} min ({args.workers} workers)"
    print(text)
    if args.out:
        with open(args.out, "w") as out:
            out.write(text + "\n")
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
