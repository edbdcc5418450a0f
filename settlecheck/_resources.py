"""Locate the top-level data folders (``rules/``, ``templates/``, ``sample_projects/``).

In a built wheel they are installed as the (namespace) packages ``settlecheck.rulesets``,
``settlecheck.templates`` and ``settlecheck.samples`` (``[tool.setuptools.package-dir]`` in
``pyproject.toml``); in a source checkout they sit beside the ``settlecheck`` package.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

_SOURCE_NAMES = {"rulesets": "rules", "templates": "templates", "samples": "sample_projects"}


def data_dir(name: str) -> Path:
    """Folder of the packaged data ``name`` (one of rulesets, templates, samples)."""
    try:
        spec = importlib.util.find_spec(f"settlecheck.{name}")
    except ModuleNotFoundError:
        spec = None
    if spec is not None and spec.submodule_search_locations:
        return Path(list(spec.submodule_search_locations)[0])
    return Path(__file__).resolve().parent.parent / _SOURCE_NAMES[name]
