"""The clairvoyant head-room bound of a candidate set (docs/headroom.md).

At every decision of an episode, each option of a *candidate set* is tried on a copy of the
env (:meth:`beexp.sim.env.ExplorationEnv.clone`), the episode is finished from there with a
*completing* heuristic on the true map, and the option whose finished episode has the fewest
motion steps is taken (ties: the first option). It is a one-step lookahead with foresight of
the ground truth, which no policy has: what a policy choosing among the same options could at
best gain over the completing heuristic, found greedily, so a bound to aim at rather than a
proof of optimality. Its episodes are labelled ``clairvoyant[<set>/<completion>]`` and are
never stored as a method's.

Candidate sets:

* a list of scorers (``thesis``: BE α 0.2 and 5, the thesis' actions; ``mixed``: those and
  the nearest frontier, ``model_mixed``'s; ``five``: ``model_five``'s five α): the options
  are the candidates those scorers pick (a candidate two scorers pick is tried once);
* ``all``: every reachable candidate of the decision.

:func:`bound_episode` runs one episode; :func:`run_bounds` many, over processes.
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass

import numpy as np

from beexp.errors import BeexpError
from beexp.experiment.methods import load_method
from beexp.experiment.rollout import make_env, play_out, run_episode, time_to_coverage
from beexp.sim.env import ExplorationEnv

CANDIDATE_SETS = {
    "thesis": ("behavioral:0.2", "behavioral:5.0"),
    "mixed": ("behavioral:0.2", "behavioral:5.0", "nearest"),
    "five": tuple(f"behavioral:{a}" for a in (0.2, 0.5, 1.0, 2.0, 5.0)),
    "all": None,
}


@dataclass
class BoundEpisode:
    """One episode of the bound (or of a plain method on the same seed, ``label``)."""

    label: str
    env: str
    seed: int
    steps: int
    path_m: float
    coverage: float
    outcome: str
    decisions: int
    looked_ahead: int  # decisions with two or more distinct options
    t95: float  # first motion step with coverage >= 0.95 (NaN: never)
    wall_s: float


def bound_label(candidates: str, completion: str) -> str:
    return f"clairvoyant[{candidates}/{completion}]"


def _completion_scorer(completion: str) -> str:
    method = load_method(completion)
    if method.policy != "constant" or len(method.scorers) != 1:
        raise BeexpError(
            f"completion={completion!r}: needs a method of one scorer and a constant policy "
            "(e.g. nearest_frontier, alpha_0.2)"
        )
    return str(method.scorers[0])


def _env(env_settings: dict, scorers) -> ExplorationEnv:
    """The env of ``env_settings`` with ``scorers`` as its actions and no observation (the
    lookahead reads none; the episodes are the same)."""
    return ExplorationEnv(**{**env_settings, "scorers": list(scorers), "observation": "none"})


def _finish(env: ExplorationEnv, action: int, info: dict, done: bool) -> int:
    """Motion steps at the end of the episode when ``action`` takes every later decision."""
    return int(play_out(env, action, info, done)[1]["steps"])


def bound_episode(
    env_name: str, env_settings: dict, candidates: str, completion: str, seed: int
) -> BoundEpisode:
    """One episode of the clairvoyant bound of ``candidates`` finished by ``completion``
    (module docstring), reset with ``seed``."""
    start = time.perf_counter()
    finisher = _completion_scorer(completion)
    if candidates not in CANDIDATE_SETS:
        raise BeexpError(f"candidates={candidates!r}: allowed {', '.join(CANDIDATE_SETS)}")
    option_scorers = CANDIDATE_SETS[candidates] or ()
    scorers = list(dict.fromkeys([*option_scorers, finisher]))
    finish_action = scorers.index(finisher)
    env = _env(env_settings, scorers)
    _, info = env.reset(seed=int(seed))
    coverage, done, decisions, looked_ahead = [], False, 0, 0
    while not done:
        if option_scorers:  # the candidate each scorer picks, each distinct one once
            options, seen = [], set()
            for k in range(len(option_scorers)):
                trial = env.clone()
                out = trial.step(k)
                if out[4]["decision"].chosen not in seen:
                    seen.add(out[4]["decision"].chosen)
                    options.append((k, trial, out))
        else:
            options = []
            for i in range(len(env.candidates)):
                trial = env.clone()
                options.append((i, trial, trial.step_to_candidate(i)))
        if len(options) > 1:
            looked_ahead += 1
            finished = [_finish(t, finish_action, o[4], o[2] or o[3]) for _, t, o in options]
            best = options[int(np.argmin(finished))][0]
        else:
            best = options[0][0]
        step = env.step(best) if option_scorers else env.step_to_candidate(best)
        _, _, terminated, truncated, info = step
        coverage += info["decision"].step_coverage
        done, decisions = terminated or truncated, decisions + 1
    label = bound_label(candidates, completion)
    return BoundEpisode(
        label,
        env_name,
        int(seed),
        int(info["steps"]),
        float(info["path_m"]),
        float(info["coverage"]),
        info["outcome"],
        decisions,
        looked_ahead,
        time_to_coverage(coverage)[0.95],
        time.perf_counter() - start,
    )


def method_episode(env_name: str, env_settings: dict, method_name: str, seed: int) -> BoundEpisode:
    """One episode of a constant heuristic on the same seed, the bound's paired reference
    (:func:`beexp.experiment.rollout.run_episode`)."""
    _completion_scorer(method_name)  # a constant heuristic
    method = load_method(method_name)
    result = run_episode(make_env(method, **{**env_settings, "observation": "none"}), method, seed)
    return BoundEpisode(
        method_name,
        env_name,
        int(seed),
        result.steps,
        result.path_m,
        result.final_coverage,
        result.outcome,
        result.n_decisions,
        0,
        result.time_to_coverage[0.95],
        result.wall_s,
    )


def _run(task) -> dict:
    kind, *args = task
    episode = bound_episode(*args) if kind == "bound" else method_episode(*args)
    return asdict(episode)


def run_bounds(
    envs: dict[str, dict],
    seeds: list[int],
    candidate_sets: list[str],
    completion: str,
    references: list[str],
    workers: int = 1,
) -> list[dict]:
    """The bound of every candidate set and every reference method on every env (name →
    settings) and seed, as rows of :class:`BoundEpisode`, over ``workers`` processes."""
    tasks = []
    for name, settings in envs.items():
        for seed in seeds:
            tasks += [("bound", name, settings, c, completion, seed) for c in candidate_sets]
            tasks += [("method", name, settings, m, seed) for m in references]
    if workers <= 1:
        return [_run(t) for t in tasks]
    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(_run, tasks))
