"""The built-in configs, installed as :mod:`flexrocket_env.configs` (package data only).

``vehicles/``, ``baselines/``, ``sb3/`` and ``dispersions/`` hold YAML files that
:func:`flexrocket_env.config.read_config` finds by name.  The distribution maps this folder to
``flexrocket_env.configs`` (``setup.py``), so it never claims the import name ``configs``; this
file only makes the folder a package that ``importlib.resources`` can open, in an editable
install and in a wheel alike.
"""
