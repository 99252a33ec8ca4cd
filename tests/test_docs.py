"""The documentation does what it says: README and docs/ snippets run and give the numbers of the
store, docs/scorers.md matches the scorer parser and the method files, the sample map is the
script's output and explores to success, CITATION.cff is complete.

Snippets are taken from the Markdown files themselves (fenced blocks, table code spans), so a
changed doc is a changed test. ``beexp eval`` runs in a subprocess with ``cwd=tmp_path`` and
``store.root=<tmp>/runs``.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import re
import shlex
import subprocess
import sys
import tomllib
from importlib import resources
from pathlib import Path

import pandas as pd
import pytest
import yaml

import beexp
from beexp.errors import BeexpError, MapError
from beexp.experiment.methods import POLICIES, Method, available_methods, load_method
from beexp.experiment.seeds import episode_seed
from beexp.sim import maps
from beexp.sim.scoring.scorers import SCORER_KINDS, Scorer

REPO = Path(__file__).resolve().parents[1]
SAMPLE_MAP = "pkg://beexp/data/maps/sample_office.yaml"
SCORER_RE = re.compile(r"[a-z_]+(:\S+)?")


# ----------------------------------------------------------------------------- helpers
def read(name: str) -> str:
    return (REPO / name).read_text(encoding="utf-8")


def fenced(text: str, lang: str) -> list[str]:
    """The bodies of the ```lang fenced blocks of a Markdown text."""
    return re.findall(rf"^```{lang}\n(.*?)^```", text, flags=re.S | re.M)


def one_block(text: str, lang: str, containing: str) -> str:
    blocks = [b for b in fenced(text, lang) if containing in b]
    assert len(blocks) == 1, f"need one ```{lang} block with {containing!r}, found {len(blocks)}"
    return blocks[0]


def section(text: str, heading: str) -> str:
    """The text under ``## heading`` up to the next ``## `` heading."""
    match = re.search(rf"^## {re.escape(heading)}\n(.*?)(?=^## |\Z)", text, flags=re.S | re.M)
    assert match, f"no section '## {heading}'"
    return match.group(1)


def table_rows(text: str) -> list[list[str]]:
    """Body rows of the first Markdown table in ``text``, as cells (``\\|`` kept in a cell)."""
    lines = [line for line in text.splitlines() if line.startswith("|")]
    rows = [[c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]] for line in lines]
    return rows[2:]  # header and --- rule


def spans(cell: str) -> list[str]:
    return re.findall(r"`([^`]+)`", cell)


def run_cli(cwd: Path, args: list[str], timeout: float = 180) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.pop("HYDRA_FULL_ERROR", None)
    proc = subprocess.run(
        [sys.executable, "-m", "beexp.cli", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        check=False,
    )
    assert proc.returncode == 0, f"beexp {args} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


def documented_eval(line: str, root: Path, **replace: str) -> list[str]:
    """A documented ``beexp eval …`` line as CLI args into ``root``; ``replace`` sets keys."""
    words = shlex.split(line.split("#")[0])
    assert words[:2] == ["beexp", "eval"], line
    args = [w for w in words[1:] if w.split("=")[0] not in replace]
    return [*args, *(f"{k}={v}" for k, v in replace.items()), f"store.root={root}"]


def stored(root: Path, table: str) -> pd.DataFrame:
    return pd.read_parquet(root / table)


# ----------------------------------------------------------------------------- citation
def test_citation_cff_is_complete_and_has_the_package_version():
    cff = yaml.safe_load(read("CITATION.cff"))
    assert cff["cff-version"] == "1.2.0"
    for key in ("message", "title", "type"):
        assert isinstance(cff[key], str) and cff[key].strip(), key
    version = tomllib.loads(read("pyproject.toml"))["project"]["version"]
    assert str(cff["version"]) == version == beexp.__version__
    assert re.fullmatch(r"\d{4}-\d{2}-\d{2}", cff["date-released"])  # a string, as CFF wants
    assert cff["license"] == "MIT" and read("LICENSE").startswith("MIT License")

    def check_authors(authors):
        assert isinstance(authors, list) and authors
        for author in authors:  # a CFF person (family-names) or entity (name)
            assert {"name", "family-names"} & set(author), author

    check_authors(cff["authors"])
    theses = [r for r in cff["references"] if r["type"] == "thesis"]
    assert len(theses) == 1
    check_authors(theses[0]["authors"])
    assert "behavioral entropy based frontier exploration" in theses[0]["title"]


# ----------------------------------------------------------------------------- sample map
@pytest.mark.parametrize(
    "script_name, map_name, max_bytes",
    [
        ("make_sample_map.py", "sample_office", 50_000),
        ("make_floor_map.py", "generated_floor", 100_000),
    ],
)
def test_shipped_maps_are_the_output_of_their_scripts(tmp_path, script_name, map_name, max_bytes):
    script = REPO / "scripts" / script_name
    subprocess.run([sys.executable, str(script), "--out", str(tmp_path)], check=True, timeout=60)
    shipped = resources.files("beexp") / "data" / "maps"
    for name in (f"{map_name}.pgm", f"{map_name}.yaml"):
        made = (tmp_path / name).read_bytes()
        assert made == (shipped / name).read_bytes(), f"{name}: run {script.name} and commit"
        assert len(made) < max_bytes


def test_sample_map_loads_by_package_path():
    grid = maps.load_map(SAMPLE_MAP, 0.1)
    assert grid.shape == (92, 122)  # 9 m x 12 m at 0.1 m and the 1-cell border
    assert maps.layout_problems(grid) == []  # one connected free space, no diagonal leaks
    fine = maps.load_ros_map(maps.resolve_map_path(SAMPLE_MAP), 0.05)
    assert fine.shape == (182, 242)
    with pytest.raises(MapError, match="no installed package 'no_such_package'"):
        maps.load_map("pkg://no_such_package/map.yaml")
    with pytest.raises(MapError, match="does not exist"):
        maps.load_map("pkg://beexp/data/maps/missing.yaml")


def test_the_real_map_ships_unchanged_with_its_licence():
    """The TurtleBot3 world SLAM map (ROBOTIS, Apache-2.0) is shipped as its authors saved it,
    with the licence text beside it, and loads as one connected free space."""
    shipped = resources.files("beexp") / "data" / "maps"
    digests = {
        name: hashlib.sha256((shipped / name).read_bytes()).hexdigest()
        for name in ("turtlebot3_world.pgm", "turtlebot3_world.yaml")
    }
    assert digests == {
        "turtlebot3_world.pgm": "57eaad9291fcf02e068cbcd1874990694838a74a3304755bae1bd7b726c4522f",
        "turtlebot3_world.yaml": "4841b5cc958b92f192cf5cf58445ee7b5f1d94dc63b580e2bc676737050e247d",
    }
    licence = (shipped / "LICENSE-turtlebot3_world").read_text()
    assert "Apache License" in licence and "Version 2.0, January 2004" in licence
    assert "turtlebot3_world" in (shipped / "README.md").read_text()
    grid = maps.load_map("pkg://beexp/data/maps/turtlebot3_world.yaml", 0.1)
    assert grid.shape == (54, 59)  # the scanned arena, its unknown surround cropped
    assert maps.layout_problems(grid) == []


def test_the_mrpt_hall_is_its_original_converted_and_ships_with_its_licence(tmp_path):
    """The real laser map of a hall from MRPT (BSD-3-Clause): the original grid map shipped
    unchanged, the map_server files beside it exactly what scripts/convert_mrpt_gridmap.py
    makes of it, the licence text, and the map loads as a hall with one reachable space."""
    shipped = resources.files("beexp") / "data" / "maps"
    original = shipped / "mrpt_uwb_hall.gridmap.gz"
    assert hashlib.sha256(original.read_bytes()).hexdigest() == (
        "eb7e9b3a611d024a4c9695fb9085be03bf6bd614c0e33bb7890bc938540bc3d3"
    )
    script = REPO / "scripts" / "convert_mrpt_gridmap.py"
    command = [sys.executable, str(script), str(original), "mrpt_uwb_hall", "--out", str(tmp_path)]
    subprocess.run(command, check=True, timeout=60, capture_output=True)
    for name in ("mrpt_uwb_hall.pgm", "mrpt_uwb_hall.yaml"):
        made = (tmp_path / name).read_bytes()
        assert made == (shipped / name).read_bytes(), f"{name}: run {script.name} and commit"
    licence = (shipped / "LICENSE-mrpt").read_text()
    assert "License: BSD-3-clause" in licence and "Jose-Luis Blanco-Claraco" in licence
    assert "mrpt_uwb_hall" in (shipped / "README.md").read_text()
    grid = maps.load_map("pkg://beexp/data/maps/mrpt_uwb_hall.yaml", 0.1)
    assert grid.shape == (193, 154)  # 0.04 m cells resampled to 0.1 m, the surround cropped
    from beexp.sim.env import ExplorationEnv

    env = ExplorationEnv(layout="file", map_path="pkg://beexp/data/maps/mrpt_uwb_hall.yaml")
    env.reset(seed=0)
    assert 120.0 < len(env._world.observable) * 0.01 < 130.0  # m² seen from reachable cells


def test_readme_ros_sample_command_explores_to_success(tmp_path):
    bash = "\n".join(fenced(read("README.md"), "bash"))
    (line,) = [ln for ln in bash.splitlines() if "env=ros_sample" in ln]
    root = tmp_path / "runs"
    args = documented_eval(line, root, progress="false")
    run_cli(tmp_path, args)
    episodes = stored(root, "episodes")
    assert len(episodes) == int(dict(a.split("=", 1) for a in args if "=" in a)["episodes"])
    assert (episodes["outcome"] == "success").all(), episodes
    assert (episodes["final_coverage"] >= 0.95).all()
    assert (episodes["steps"] < 500).all()  # within max_steps, not truncated


# ----------------------------------------------------------------------------- README snippet
def test_readme_python_snippet_is_episode_0_of_the_store(tmp_path):
    snippet = one_block(read("README.md"), "python", "run_episode")
    namespace: dict = {}
    with contextlib.redirect_stdout(io.StringIO()) as out:
        exec(compile(snippet, "README.md", "exec"), namespace)
    result = namespace["result"]
    assert out.getvalue().split()[:2] == [str(result.steps), str(result.path_m)]

    (method,) = re.findall(r'load_method\("([^"]+)"\)', snippet)
    root = tmp_path / "runs"
    run_cli(
        tmp_path, ["eval", f"method={method}", "episodes=1", "progress=false", f"store.root={root}"]
    )
    (row,) = stored(root, "episodes").itertuples()
    assert row.episode == 0 and row.seed == result.seed == episode_seed(0, 0)
    assert (row.steps, row.path_m) == (result.steps, result.path_m)
    assert row.final_coverage == result.final_coverage


# ----------------------------------------------------------------------------- docs/scorers.md
def test_scorer_doc_matches_the_parser():
    doc = read("docs/scorers.md")
    rows = table_rows(section(doc, "Scorer syntax"))
    documented = [
        s for row in rows for cell in row[:2] for s in spans(cell) if SCORER_RE.fullmatch(s)
    ]
    for text in documented:
        assert str(Scorer.parse(text)) == text  # parses, and is written as beexp writes it
    assert {Scorer.parse(spans(row[0])[0]).kind for row in rows} == set(SCORER_KINDS)
    policies = table_rows(section(doc, "Policies"))
    assert {spans(row[0])[0] for row in policies} == set(POLICIES)


def test_scorer_doc_lists_every_method_file():
    doc = read("docs/scorers.md")
    table = {}
    for row in table_rows(section(doc, "Built-in methods")):
        (name,), scorers, (policy,) = spans(row[0]), tuple(spans(row[1])), spans(row[2])
        table[name] = (scorers, policy)
    shipped = {n: (load_method(n).scorers, load_method(n).policy) for n in available_methods()}
    assert table == shipped
    syntax_kinds = {
        Scorer.parse(spans(row[0])[0]).kind for row in table_rows(section(doc, "Scorer syntax"))
    }
    for scorers, _ in shipped.values():
        assert {Scorer.parse(s).kind for s in scorers} <= syntax_kinds


def test_scorer_doc_errors_are_the_messages_raised():
    rows = table_rows(section(read("docs/scorers.md"), "Errors"))
    assert len(rows) >= 8
    for row in rows:
        fragment, message = yaml.safe_load(spans(row[0])[0]), spans(row[1])[-1]
        spec = {"scorers": ["shannon"], "policy": "constant", **fragment}
        with pytest.raises(BeexpError) as raised:
            Method("m", tuple(spec["scorers"]), spec["policy"])
        assert str(raised.value) == message, row[0]


def test_scorer_doc_user_method_runs_from_config_dir(tmp_path):
    block = one_block(read("docs/scorers.md"), "bash", "--config-dir")
    lines = block.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("cat > "))
    target = lines[start].split()[2]
    end = lines.index("EOF", start)
    (tmp_path / target).parent.mkdir(parents=True)
    (tmp_path / target).write_text("\n".join(lines[start + 1 : end]) + "\n")
    spec = yaml.safe_load((tmp_path / target).read_text())
    name = Path(target).stem

    first = next(ln for ln in lines if ln.startswith("beexp eval"))
    root = tmp_path / "runs"
    run_cli(tmp_path, documented_eval(first, root, episodes="2", progress="false"))
    episodes = stored(root, "episodes")
    assert list(episodes["method"]) == [name, name]
    decisions = stored(root, "decisions")
    assert set(decisions["scorer"]) <= {str(Scorer.parse(s)) for s in spec["scorers"]}


# ----------------------------------------------------------------------------- docs/sb3.md
def test_sb3_example_trains_and_predicts():
    pytest.importorskip("stable_baselines3")
    code = one_block(read("docs/sb3.md"), "python", "DQN")
    namespace: dict = {}
    with contextlib.redirect_stdout(io.StringIO()) as out:
        exec(compile(code, "docs/sb3.md", "exec"), namespace)
    model, env, obs = namespace["model"], namespace["env"], namespace["obs"]
    assert model.num_timesteps >= 300
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(int(action))
    outcome, steps, coverage = out.getvalue().split()
    assert outcome in ("success", "incomplete", "truncated")
    assert 0 < int(steps) <= 200 and 0 < float(coverage) <= 1
