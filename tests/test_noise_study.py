"""scripts/noise_study.py: every level's composed env label maps back to that level, and the
tables pair the methods over the episodes all of them played, against a direct computation."""

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from support.jobs import compose_job
from support.scripts import SCRIPTS, load_script
from support.stores import episode_row

SCRIPT = SCRIPTS / "noise_study.py"


def study():
    return load_script("noise_study")


def printed_tables(frame, tmp_path) -> str:
    """What ``noise_study.py tables`` prints for ``frame`` (episode rows) as the episodes file."""
    path = tmp_path / "episodes.parquet"
    frame[list(study().COLUMNS)].to_parquet(path)
    proc = subprocess.run([sys.executable, str(SCRIPT), "tables", "--episodes", str(path)],
                          capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


@pytest.mark.parametrize("map_name", ["office", "unseen offices"])
def test_each_levels_env_label_maps_back_to_it(map_name):
    noise = study()
    for level, presets in noise.LEVELS.items():
        job = compose_job("eval", "method=nearest_frontier", *noise.MAPS[map_name], *presets)
        assert noise.level_of(job.env_label) == (map_name, level)


def test_the_tables_pair_the_episodes_every_method_played(tmp_path):
    noise = study()
    label = compose_job("eval", "method=nearest_frontier", *noise.MAPS["office"],
                        *noise.LEVELS["moderate"]).env_label  # fmt: skip
    rng = np.random.default_rng(1)
    rows = []
    for method, episodes in (("nearest_frontier", 6), ("alpha_0.2", 5)):  # episode 5: one only
        for episode in range(episodes):
            rows.append(episode_row(method, episode, env=label, steps=int(rng.integers(150, 300)),
                                    collisions=int(rng.integers(0, 4))))  # fmt: skip
    frame = pd.DataFrame(rows)[list(noise.COLUMNS)]
    out = printed_tables(frame, tmp_path)
    assert "### office, noise moderate (5 paired episodes" in out
    paired = frame[frame["episode"] < 5]
    mean = paired.groupby("method")["steps"].mean()
    steps = paired.set_index(["method", "episode"])["steps"]
    delta = steps["alpha_0.2"] - steps["nearest_frontier"]
    row = next(line for line in out.splitlines() if line.startswith("| alpha_0.2 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[1]) == pytest.approx(mean["alpha_0.2"], abs=0.05)
    assert cells[-2].startswith(f"{delta.mean():+.1f} [")
    collisions = paired[paired["method"] == "alpha_0.2"]["collisions"].mean()
    assert float(cells[6]) == pytest.approx(collisions, abs=0.05)


def test_the_links_and_the_success_table_are_the_paired_differences(tmp_path):
    noise = study()
    label = compose_job("eval", "method=nearest_frontier", *noise.MAPS["office"],
                        *noise.LEVELS["high"]).env_label  # fmt: skip
    rng = np.random.default_rng(2)
    methods = ("nearest_frontier", "alpha_0.2", "shannon")
    rows = [episode_row(method, episode, env=label, steps=int(rng.integers(150, 500)),
                        outcome=str(rng.choice(["success", "truncated"])))
            for method in methods for episode in range(8)]  # fmt: skip
    frame = pd.DataFrame(rows)[list(noise.COLUMNS)]
    lines = printed_tables(frame, tmp_path).splitlines()
    steps = frame.set_index(["method", "episode"])["steps"]
    link = next(line for line in lines if line.startswith("| alpha_0.2 − shannon |"))
    assert (
        link.split("|")[2]
        .strip()
        .startswith(f"{(steps['alpha_0.2'] - steps['shannon']).mean():+.1f} [")
    )
    assert not any(line.startswith("| shannon − alpha_5.0 |") for line in lines)  # not played
    success = frame.assign(ok=100.0 * (frame["outcome"] == "success")).set_index(
        ["method", "episode"]
    )["ok"]
    start = lines.index(
        next(line for line in lines if line.startswith("### Success at noise high"))
    )
    row = next(line for line in lines[start:] if line.startswith("| shannon |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[1]) == pytest.approx(success["shannon"].mean(), abs=0.05)
    difference = (success["shannon"] - success["nearest_frontier"]).mean()
    assert cells[2].startswith(f"{difference:+.1f} [")


def test_a_shipped_network_is_named_by_its_method_and_a_trained_run_by_its_label():
    noise = study()
    assert noise.method_of("model@shipped") == "model"
    assert noise.method_of("model_frontier@shipped") == "model_frontier"
    assert noise.method_of("alpha_0.2") == "alpha_0.2"
    run = "model@dueling_per_coverage-0123456789"
    assert noise.method_of(run) == run


def test_the_accuracy_through_the_episodes_is_the_mean_per_bin_of_motion_steps():
    noise = study()
    decisions = pd.DataFrame({
        "method": ["a"] * 5 + ["b"], "env": ["e"] * 6, "step": [0, 50, 51, 120, 149, 3],
        "misclassified": [0.1, 0.3, 0.2, 0.4, 0.6, 0.9], "unsafe_free": [0, 0.1, 0, 0.2, 0.2, 0.5],
    })  # fmt: skip
    out = noise.accuracy_by_step(decisions)
    a = out[out["method"] == "a"]
    assert a["first_step"].tolist() == [1, 51, 101] and a["decisions"].tolist() == [2, 1, 2]
    assert a["misclassified"].tolist() == pytest.approx([0.2, 0.2, 0.5])
    assert a["unsafe_free"].tolist() == pytest.approx([0.05, 0.0, 0.2])
    b = out[out["method"] == "b"]
    assert (b["first_step"].tolist(), b["misclassified"].tolist()) == ([1], [0.9])


def test_an_export_keeps_the_earlier_cells_a_store_did_not_replay():
    noise = study()
    kept = pd.DataFrame(
        [
            episode_row(m, e, env=env, steps=100 + e)
            for m, env in (("a", "x"), ("a", "y"), ("b", "x"))
            for e in range(3)
        ]
    )
    played = pd.DataFrame(
        [
            episode_row(m, e, env=env, steps=200 + e)
            for m, env in (("a", "y"), ("c", "x"))
            for e in range(2)
        ]
    )
    out = noise.extended(kept[list(noise.COLUMNS)], played[list(noise.COLUMNS)])
    cells = out.groupby(["method", "env"])["steps"].agg(list).to_dict()
    assert cells == {("a", "x"): [100, 101, 102], ("b", "x"): [100, 101, 102],
                     ("a", "y"): [200, 201], ("c", "x"): [200, 201]}  # fmt: skip
    assert list(out.columns) == list(noise.COLUMNS)


def test_a_trained_network_is_paired_with_the_shipped_one_of_its_method(tmp_path):
    noise = study()
    label = compose_job("eval", "method=nearest_frontier", *noise.MAPS["office"],
                        *noise.LEVELS["high"]).env_label  # fmt: skip
    trained = "model@dueling_per_coverage-0123456789"
    rows = [episode_row("model@shipped", e, env=label, steps=200 + 10 * e) for e in range(4)]
    rows += [episode_row(trained, e, env=label, steps=190 + 5 * e,
                         outcome="success" if e else "truncated") for e in range(3)]  # fmt: skip
    out = printed_tables(pd.DataFrame(rows), tmp_path)
    _, heading, section = out.partition(f"### {trained} against the shipped model")
    assert heading
    lines = section.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("| map |"))
    assert lines[header].count("|") == lines[header + 1].count("|")  # the separator's columns
    row = next(line for line in lines if line.startswith("| office | high |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    # episodes 0-2: trained 190, 195, 200 (mean 195); shipped 200, 210, 220 (mean 210)
    assert cells[2:7] == ["3", "195.0", "66.7", "210.0", "100.0"]
    assert cells[7].startswith("-15.0 [") and cells[8:] == ["—", "—"]  # no baselines played
    assert "| model@" not in out.split("### How the episodes ended")[0]  # not a study row


def test_the_seeds_of_a_trained_configuration_are_one_group_against_the_shipped_network(
    tmp_path,
):
    """Two training runs of one configuration: one row for the group (the mean of the seeds'
    means, the IQM of steps relative to the shipped network on the same episode over both
    seeds), one per seed, and the shipped network at 1; an episode the shipped network ends
    at 0 steps is left out."""
    from scipy import stats

    noise = study()
    label = compose_job("eval", "method=nearest_frontier", *noise.MAPS["office"],
                        *noise.LEVELS["moderate"]).env_label  # fmt: skip
    shipped = [200, 180, 0, 220, 240]  # episode 2 ends before a motion step
    seeds = {"model@dueling_per_coverage-aaaaaaaaaa": [190, 200, 0, 210, 200],
             "model@dueling_per_coverage-bbbbbbbbbb": [210, 160, 0, 200, 230]}  # fmt: skip
    rows = [episode_row("model@shipped", e, env=label, steps=s) for e, s in enumerate(shipped)]
    rows += [episode_row(m, e, env=label, steps=s)
             for m, steps in seeds.items() for e, s in enumerate(steps)]  # fmt: skip
    out = printed_tables(pd.DataFrame(rows), tmp_path)
    _, heading, section = out.partition("### model[2 seeds] over its seeds")
    assert heading
    lines = section.splitlines()
    header = next(line for line in lines if line.startswith("| map |"))
    names = [c.strip() for c in header.strip("|").split("|")]
    table = {}
    for line in lines:
        if line.startswith("| office | moderate |"):
            cells = dict(zip(names, (c.strip() for c in line.strip("|").split("|")), strict=True))
            table[cells["method"]] = cells
    kept = [0, 1, 3, 4]
    ratios = [seeds[m][e] / shipped[e] for m in seeds for e in kept]
    group = table["model[2 seeds]"]
    assert group["runs"] == "2" and group["episodes"] == "4"
    means = [np.mean([seeds[m][e] for e in kept]) for m in seeds]
    assert float(group["steps"]) == pytest.approx(np.mean(means), abs=0.05)
    assert float(group["IQM rel."]) == pytest.approx(stats.trim_mean(ratios, 0.25), abs=5e-4)
    assert group["seed range"] == f"{min(means):.1f}–{max(means):.1f}"
    assert set(seeds) < set(table) and table["model"]["IQM rel."] == "1.000"
