"""scripts/mutants.py: every mutant names a line that its module holds exactly once, so a
mutation run cannot stop on a line that moved, and every mutation changes the line."""

import pytest

from support.scripts import SCRIPTS, load_script

ROOT = SCRIPTS.parent
mutants = load_script("mutants")


@pytest.mark.parametrize("mutant", mutants.MUTANTS, ids=[m[4] for m in mutants.MUTANTS])
def test_the_mutated_line_is_in_its_module_once(mutant):
    path, line, mutated, tests, _ = mutant
    assert (ROOT / path).read_text().count(line) == 1
    assert mutated != line
    assert all((ROOT / t).is_file() for t in tests if t.startswith("tests/"))
