"""What an archived result needs to be reproduced: the SHA-256 of every input file a study reads, and the
software that computed it (package version, git commit of a checkout, Python, numpy, scipy, numba, platform).

Nothing here touches the network; ``git`` is asked only about the checkout settlecheck is installed from, and its
absence gives "unknown" (docs/reproducibility.md).
"""

from __future__ import annotations

import hashlib
import platform
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from settlecheck.config import library
from settlecheck.config.project import ResolvedProject

GIT_TIMEOUT_S = 5.0
"""Time allowed to each ``git`` query [s] (a hanging file system must not stop a study)."""


@dataclass(frozen=True)
class InputFile:
    """One file a study read.

    Attributes
    ----------
    role : str
        What the file is (``project``, ``rule set``, ``verification``, ``vehicle``, ``girder``, ...).
    name : str
        How the project names it (library id, path, or the file name of the project).
    path : str
        Absolute path of the file read.
    sha256 : str
        SHA-256 of its bytes (hex).
    """

    role: str
    name: str
    path: str
    sha256: str

    def to_json(self) -> dict:
        """Display form (results.json ``inputs.files``)."""
        return {"role": self.role, "name": self.name, "path": self.path, "sha256": self.sha256}


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def combined_sha256(files: tuple[InputFile, ...]) -> str:
    """One SHA-256 over every input file: of the lines ``role<TAB>name<TAB>sha256`` in the given order."""
    text = "".join(f"{f.role}\t{f.name}\t{f.sha256}\n" for f in files)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _data_refs(rp: ResolvedProject) -> list[tuple[str, str, str]]:
    """(role, library kind, name as given) of every library data set the project reads."""
    p = rp.project
    t = p.track
    refs = [("rail", "rails", t.rail), ("fastener", "fasteners", t.fastener)]
    if rp.spectrum is not None:
        refs.append(("spectrum", "spectra", t.irregularity.spectrum))
    for s in t.sections:
        refs.append(("support stack", "stacks", s.stack))
    for ln in p.line:
        for g in ln.girders if ln.girders is not None else (ln.girder,):
            refs.append(("girder", "girders", g))
    for fl in p.fleet:
        if fl.vehicle is None:  # an inline [fleet.vehicle] is part of the project file
            refs.append(("vehicle", "vehicles", fl.train))
    for v in p.variants:
        if v.vehicle is not None:
            refs.append(("variant vehicle", "vehicles", v.vehicle))
        if v.fastener is not None:
            refs.append(("variant fastener", "fasteners", v.fastener))
    return refs + _spatial_refs(rp)


def _spatial_refs(rp: ResolvedProject) -> list[tuple[str, str, str]]:
    """(role, library kind, id) of the data sets only the spatial model reads: lateral spectra, spatial vehicle
    sets and their wheel and rail profiles."""
    from settlecheck.analysis.context import spatial_spectra, spatial_vehicle_of

    if rp.project.analysis.model != "spatial":
        return []
    refs = [("lateral spectrum", "spectra", sp.id) for sp in spatial_spectra(rp).values() if sp is not None]
    for i in range(len(rp.trains)):
        sv = spatial_vehicle_of(rp, i)
        refs.append(("spatial vehicle", "spatial_vehicles", sv.id))
        refs += [("profile", "profiles", sv.wheel_profile), ("profile", "profiles", sv.rail_profile)]
    return refs


def input_files(rp: ResolvedProject, rule_sets: tuple[tuple[str, Path], ...] = ()) -> tuple[InputFile, ...]:
    """Every file a study of ``rp`` reads, each once, with its SHA-256.

    Parameters
    ----------
    rp : ResolvedProject
        The project.
    rule_sets : tuple of (name, Path)
        The rule-set files (the rules layer resolves them), as named in ``[rules] sets``.

    Returns
    -------
    tuple of InputFile
        The project file first, then rule sets, the verification file, library data and CSV files.
    """
    entries: list[tuple[str, str, Path]] = [("project", Path(rp.file).name, Path(rp.file))]
    entries += [("rule set", name, Path(path)) for name, path in rule_sets]
    if rp.verification is not None:
        entries.append(("verification", rp.project.rules.verification, Path(rp.verification.path)))
    for role, kind, name in _data_refs(rp):
        key = name if name.endswith(".toml") else name.lower()
        entries.append((role, name, library.locate(kind, key, base_dir=rp.base_dir, file=rp.file)))
    irr = rp.project.track.irregularity
    if irr.profile_csv is not None:
        entries.append(("irregularity CSV", irr.profile_csv, rp.base_dir / irr.profile_csv))
    for d in rp.project.track.defects:
        if d.kind == "csv":
            entries.append(("defect CSV", d.path, rp.base_dir / d.path))
    emb = rp.project.track.embankment
    if emb is not None and emb.path is not None:
        entries.append(("embankment CSV", emb.path, rp.base_dir / emb.path))
    out, seen = [], set()
    for role, name, path in entries:
        path = path.resolve()
        if (role, str(path)) in seen:
            continue
        seen.add((role, str(path)))
        out.append(InputFile(role, str(name), str(path), file_sha256(path)))
    return tuple(out)


def _git(root: Path, *args: str) -> str | None:
    """Output of ``git -C root args`` (None: git missing, not a checkout, or no answer in time)."""
    exe = shutil.which("git")
    if exe is None:
        return None
    try:
        done = subprocess.run(
            [exe, "-C", str(root), *args], capture_output=True, text=True, timeout=GIT_TIMEOUT_S, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def source_checkout() -> dict:
    """The git state of the checkout settlecheck runs from: ``commit`` (hex or "unknown") and ``dirty`` (True,
    False, or None when unknown). An installed wheel (no ``.git`` beside the package) gives "unknown"."""
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return {"commit": "unknown", "dirty": None, "note": "not installed from a git checkout"}
    commit = _git(root, "rev-parse", "HEAD")
    if commit is None:
        return {"commit": "unknown", "dirty": None, "note": "git not available or not answering"}
    status = _git(root, "status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": None if status is None else bool(status), "note": ""}


def software_environment() -> dict:
    """Versions of settlecheck and of the libraries that compute the numbers, the platform and the checkout."""
    import numba
    import numpy
    import scipy

    from settlecheck import __version__

    return {
        "settlecheck": __version__,
        "git": source_checkout(),
        "python": platform.python_version(),
        "python_implementation": sys.implementation.name,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "platform": platform.platform(),
        "machine": platform.machine(),
    }
