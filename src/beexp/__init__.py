"""beexp: behavioral-entropy frontier exploration with a learned risk attitude.

Importing the package registers the gymnasium environment ``beexp/Exploration-v0``.
"""

from beexp import _numba_cache

_numba_cache.configure()  # before any numba import: a read-only install caches elsewhere

import gymnasium  # noqa: E402

__version__ = "0.2.0"

ENV_ID = "beexp/Exploration-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="beexp.sim.env:ExplorationEnv")
