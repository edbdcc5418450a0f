"""Content-addressed cache of rendered reports (docs/performance.md, 'Cached reports').

A report is a function of the study's results, the templates, the report code and the settings (PDF or not).
The key is the sha256 of the results (results.json without the fields that change from run to run while the
numbers do not: the time stamp, the run count and the cache statistics), of every template file, of every
module of :mod:`settlecheck.report` and of :mod:`settlecheck.study` (which computes the report's data), of the
package and model versions, of the installed jinja2, matplotlib and WeasyPrint versions and of the PDF flag.
An entry is a
folder ``<cache>/reports/<key[:2]>/<key>/`` with the files of the report (report.html, report.pdf, the governing
time histories) and a manifest of their sha256; it is written into a temporary folder and renamed, so a reader
sees a complete entry or none, and an entry whose files do not match the manifest is ignored and rebuilt.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

from settlecheck import MODEL_VERSION, __version__
from settlecheck._resources import data_dir

VOLATILE_RESULTS = ("generated", "runs", "execution")
"""results.json fields that differ between two runs of the same study (not part of the key)."""
MANIFEST = "manifest.json"


def _file_digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _tree_digest(folder: Path, pattern: str) -> dict[str, str]:
    return {str(p.relative_to(folder)): _file_digest(p) for p in sorted(folder.rglob(pattern)) if p.is_file()}


def _renderer_versions() -> dict[str, str | None]:
    """Installed versions of the libraries that draw the report (from the package metadata: nothing imported)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in ("jinja2", "matplotlib", "weasyprint"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def report_key(results: dict, pdf: bool) -> str:
    """sha256 [hex] of everything a rendered report depends on.

    Parameters
    ----------
    results : dict
        ``StudyResult.to_json()``.
    pdf : bool
        Whether the report includes report.pdf.
    """
    stable = {k: v for k, v in results.items() if k not in VOLATILE_RESULTS}
    blob = json.dumps(
        {
            "results": stable,
            "pdf": bool(pdf),
            "templates": _tree_digest(data_dir("templates"), "*"),
            "report_code": _tree_digest(Path(__file__).parent, "*.py"),
            "study_code": _tree_digest(Path(__file__).parent.parent / "study", "*.py"),  # it computes the report data
            "version": __version__,
            "model": MODEL_VERSION,
            "renderers": _renderer_versions(),
        },
        sort_keys=True,
        default=float,
        separators=(",", ":"),
    )
    return hashlib.sha256(blob.encode()).hexdigest()


class ReportCache:
    """Rendered reports under ``<cache dir>/reports`` (``directory`` None disables it)."""

    def __init__(self, directory: str | Path | None):
        self.dir = None if directory is None else Path(directory) / "reports"

    def _entry(self, key: str) -> Path:
        return self.dir / key[:2] / key

    def get(self, key: str) -> dict[str, Path] | None:
        """File name -> path of the cached report ``key``, or None (absent, incomplete or corrupted)."""
        if self.dir is None:
            return None
        entry = self._entry(key)
        try:
            manifest = json.loads((entry / MANIFEST).read_text(encoding="utf-8"))
            if manifest.get("key") != key:
                return None
            files = {name: entry / name for name in manifest["files"]}
            if any(_file_digest(p) != manifest["files"][name] for name, p in files.items()):
                return None
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return None
        return files

    def put(self, key: str, files: list[Path]) -> None:
        """Store copies of ``files`` as the report ``key`` (atomic; a failure to write leaves no entry)."""
        if self.dir is None:
            return
        entry = self._entry(key)
        try:
            entry.parent.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(dir=entry.parent, suffix=".tmp"))
        except OSError:
            return  # an unwritable cache only costs the reuse
        try:
            digests = {}
            for f in files:
                shutil.copyfile(f, tmp / f.name)
                digests[f.name] = _file_digest(tmp / f.name)
            (tmp / MANIFEST).write_text(json.dumps({"key": key, "files": digests}), encoding="utf-8")
            if entry.exists():
                shutil.rmtree(entry, ignore_errors=True)
            os.replace(tmp, entry)
        except OSError:
            shutil.rmtree(tmp, ignore_errors=True)
