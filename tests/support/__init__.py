"""Helpers the tests share (not tests themselves): composing jobs as the CLI does
(:mod:`support.jobs`), the learner tests' tiny runs and networks (:mod:`support.agents`) and
synthetic result stores (:mod:`support.stores`) and the scripts loaded as modules
(:mod:`support.scripts`). Fixtures stay in ``tests/conftest.py``."""
