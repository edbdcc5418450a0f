"""Locate the top-level data folders (``rules/``, ``templates/``, ``sample_projects/``).

In a built wheel they are installed as the packages ``settlecheck.rulesets``, ``settlecheck.templates``
and ``settlecheck.samples`` (``[tool.setuptools.package-dir]`` in ``pyproject.toml``); in a source
checkout they sit beside the ``settlecheck`` package.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

_SOURCE_NAMES = {"rulesets": "rules", "templates": "templates", "samples": "sample_projects"}


def data_dir(name: str) -> Path:
    """Folder of the packaged data ``name`` (one of rulesets, templates, samples)."""
    try:
        return Path(str(resources.files(f"settlecheck.{name}")))
    except ModuleNotFoundError:
        return Path(__file__).resolve().parent.parent / _SOURCE_NAMES[name]
