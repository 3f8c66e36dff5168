"""Experiments built on the library: the paper reproduction and Monte Carlo campaigns.

Nothing in :mod:`flexrocket_env.dynamics`, :mod:`flexrocket_env.envs` or :mod:`agents` imports
from here; the command line (:mod:`flexrocket_env.cli`) does.
"""
