"""The layering of docs/architecture.md: no import circles anywhere in the package, and the
layer contracts of pyproject.toml (``lint-imports``, run by ``make test``) hold, and no module
is over 450 lines."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

REPO = Path(__file__).resolve().parents[1]


def test_no_module_imports_itself_through_others():
    graph = grimp.build_graph("beexp")
    circles = []
    for module in sorted(graph.modules):
        for imported in graph.find_modules_directly_imported_by(module):
            chain = graph.find_shortest_chain(importer=imported, imported=module)
            if chain:
                circles.append((module, *chain))
    assert circles == []


def test_the_import_contracts_hold():
    lint = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if lint is None:
        pytest.skip("import-linter is not installed (pip install -e '.[dev]')")
    proc = subprocess.run([lint], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "0 broken" in proc.stdout


def test_the_simulator_imports_without_pandas_torch_or_hydra():
    code = (
        "import sys, beexp.sim.env, beexp.sim.plain, beexp.sim.render; "
        "bad = {'pandas', 'torch', 'hydra', 'omegaconf', 'pyarrow'} & set(sys.modules); "
        "print(sorted(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_no_module_is_over_450_lines():
    """A module that grows past 450 lines holds more than one concept (docs/architecture.md):
    split it by concept before adding to it."""
    src = Path(__file__).resolve().parents[1] / "src" / "beexp"
    long = {str(p.relative_to(src)): n for p in src.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 450}  # fmt: skip
    assert long == {}
