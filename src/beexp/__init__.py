"""beexp: behavioral-entropy frontier exploration with a learned risk attitude.

Importing the package registers the gymnasium environment ``beexp/Exploration-v0``.
"""

import gymnasium

__version__ = "0.1.0"

ENV_ID = "beexp/Exploration-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="beexp.env:ExplorationEnv")
