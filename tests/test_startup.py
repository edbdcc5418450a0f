"""Start-up: a command imports only what it uses (docs/performance.md, 'Start-up')."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

SAMPLE = Path(__file__).parents[1] / "sample_projects" / "quick.toml"

_PROBE = """
import json, sys
from settlecheck.cli import main
code = 0
try:
    main(["validate", sys.argv[1]])
except SystemExit as exc:
    code = exc.code
heavy = ["numba", "settlecheck._kernels", "scipy.signal", "scipy.integrate", "scipy.optimize", "matplotlib",
         "jinja2", "weasyprint", "dask", "settlecheck.report.figures", "settlecheck.study"]
print(json.dumps({"code": code, "loaded": [m for m in heavy if m in sys.modules]}))
"""


def test_validate_loads_no_compiled_code_and_no_report_libraries():
    out = subprocess.run([sys.executable, "-c", _PROBE, str(SAMPLE)], capture_output=True, text=True, check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got == {"code": 0, "loaded": []}, out.stdout + out.stderr


_SIMULATE_PROBE = """
import json, sys
from settlecheck import api
rp = api.study_project(sys.argv[1])
res = api.simulate(rp, "CRH380A", 350.0)
heavy = ["scipy.linalg", "numba.np.linalg", "numba.np.arraymath", "matplotlib"]
print(json.dumps({"peak_N": float(res.wheel_force.max()), "loaded": [m for m in heavy if m in sys.modules]}))
"""


def test_a_simulation_loads_its_cached_kernel_without_scipy_linalg_or_numba_registries():
    """A run from the compile cache: no scipy.linalg (the rail solves are numpy, the kernel uses no numba array
    reduction, whose module loads scipy.linalg's BLAS) and no refresh of numba's target context (which imports
    numba.np.linalg among all of numba's implementations); the first subprocess compiles where the cache is
    cold, the second must load."""
    runs = [
        json.loads(
            subprocess.run(
                [sys.executable, "-c", _SIMULATE_PROBE, str(SAMPLE)], capture_output=True, text=True, check=True
            )
            .stdout.strip()
            .splitlines()[-1]
        )
        for _ in range(2)
    ]
    assert runs[1]["loaded"] == [], runs
    assert runs[1]["peak_N"] == runs[0]["peak_N"] > 0.0
