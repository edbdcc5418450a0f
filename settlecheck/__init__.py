"""settlecheck: pier-settlement safety threshold of high-speed railway bridges.

Train-track-bridge coupled vertical dynamics (Chen, Zhai, Cai et al., Sci China Tech Sci 58(2), 2015),
code-limit rules, critical settlement and compliance report.

The Python API (docs/api.md)::

    import settlecheck

    project = settlecheck.load_project("project.toml")
    study = settlecheck.run_study(project, jobs=1)      # -> StudyResult (SI units)
    study.governing.settlement                          # governing threshold [m]
    settlecheck.write_report(study, "out", pdf=False)
    settlecheck.check(study).passed                     # the CI verdict

The names below are imported on first use, so ``import settlecheck`` stays light.
"""

__version__ = "0.5.0"
MODEL_VERSION = "vertical-4"
"""Bumped whenever a change alters numbers; part of every cache key."""
SPATIAL_MODEL_VERSION = "spatial-3"
"""Version of the spatial model (``[analysis] model = "spatial"``), recorded as ``MODEL_VERSION+SPATIAL_MODEL_VERSION``
in the results and in the result cache key of spatial studies."""

_API = {
    "load_project": "settlecheck.api",
    "run_study": "settlecheck.api",
    "simulate": "settlecheck.api",
    "simulation_case": "settlecheck.api",
    "indices": "settlecheck.api",
    "write_results": "settlecheck.api",
    "write_report": "settlecheck.api",
    "check": "settlecheck.api",
    "reproduce": "settlecheck.api",
    "run_monitoring": "settlecheck.api",
    "write_monitoring": "settlecheck.api",
    "ReportFiles": "settlecheck.report.files",
    "StudyResult": "settlecheck.results",
    "GoverningCase": "settlecheck.results",
    "DesignCheck": "settlecheck.results",
    "GroupResult": "settlecheck.analysis.results",
    "Case": "settlecheck.analysis.cases",
    "SimulationResult": "settlecheck.analysis.simulate",
    "ResolvedProject": "settlecheck.config.project",
    "InputError": "settlecheck.errors",
}

__all__ = ["MODEL_VERSION", "SPATIAL_MODEL_VERSION", "__version__", *_API]


def __getattr__(name: str):
    """Lazy import of the public API (PEP 562)."""
    if name in _API:
        import importlib

        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'settlecheck' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
