"""The one build setting pyproject.toml cannot express: ship the top-level ``networks/`` folder.

The OpenStreetMap extracts stay in ``networks/`` at the top of the checkout (with the ODbL
attribution in ``networks/README.md``); the wheel carries them as the package data
``covert_sumo/networks/`` (``[tool.setuptools.package-data]`` in pyproject.toml), where
:mod:`covert_sumo.settings` finds them. ``[tool.setuptools.packages.find]`` cannot add a package
that lives outside its search folder, so the package list is built here. Everything else is in
pyproject.toml.
"""

from setuptools import find_namespace_packages, setup

setup(
    packages=[*find_namespace_packages(include=["covert_sumo", "covert_sumo.*"], exclude=["*.__pycache__"]),
              "covert_sumo.networks"],
    package_dir={"covert_sumo.networks": "networks"},
)
