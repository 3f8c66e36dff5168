"""Package list of the ``flexrocket`` distribution; everything else is in ``pyproject.toml``.

The distribution installs exactly two import packages, ``flexrocket_env`` and ``agents``.  The
repository's top-level ``configs/`` folder ships inside the first as ``flexrocket_env.configs``
(package data: the built-in vehicles, baselines, SB3 hyperparameters and dispersions).  That
renaming needs a ``package_dir`` entry, which setuptools' automatic discovery
(``[tool.setuptools.packages.find]``) does not combine with, so the packages are found here with
``find_packages`` and the mapped one is added.  ``scripts/`` holds plain files only.
"""

from setuptools import find_packages, setup

setup(
    packages=[*find_packages(include=["flexrocket_env*", "agents*"]), "flexrocket_env.configs"],
    package_dir={"flexrocket_env.configs": "configs"},
)
