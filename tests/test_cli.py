"""Commands: excitation, simulate, bench entry, python -m, exit codes."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from settlecheck.cli import main


def test_excitation_command(wuhan, tmp_path):
    r = CliRunner().invoke(main, ["excitation", str(wuhan), "-o", str(tmp_path)], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    data = json.loads((tmp_path / "excitation.json").read_text())
    assert data["schema_version"] == 1
    p = data["parameters"]
    assert p["rail_EI_Nm2"] == pytest.approx(2.059e11 * 3.217e-5)
    assert p["fastener_stiffness_N_per_m"] == 6e7 and p["fastener_spacing_m"] == 0.6
    assert set(p["girders"]) == {"pc_box_24m", "pc_box_32m"}
    assert p["girders"]["pc_box_32m"] == {"length_m": 32.6, "span_m": 31.5, "bearing_offset_m": 0.55}
    lines = {ln["line"]: ln for ln in data["lines"]}
    for name in ("24 m", "32 m"):
        rows = lines[name]["deformation"]
        assert [r["settlement_mm"] for r in rows] == pytest.approx([5, 10, 15, 20, 25, 30])
        for row in rows:
            # the girder ends over the settled pier go down by d (1 + l_b1/l_b0); the rail smooths that kink
            assert (
                row["settlement_mm"]
                < row["peak_mm"]
                < row["settlement_mm"] * (1 + 0.55 / (23.5 if name == "24 m" else 31.5))
            )
            assert row["frequency_hz"]["350"] == pytest.approx(350 / 3.6 / row["length_m"])
    # the deformation area of a 32 m line is longer than that of a 24 m line
    assert lines["32 m"]["deformation"][0]["length_m"] > lines["24 m"]["deformation"][0]["length_m"]
    irr = data["irregularity"][0]
    assert irr["target_rms_mm"] == pytest.approx(0.715, abs=0.002) and irr["seed"] == [20150202, 0]
    csv = np.loadtxt(tmp_path / "rail_deformation_32_m.csv", delimiter=",", skiprows=1)
    head = (tmp_path / "rail_deformation_32_m.csv").read_text().splitlines()[0]
    assert head.startswith("x_m,z_mm") and csv.shape[1] == 7
    for f in ("rail_deformation_24_m.svg", "rail_deformation_32_m.svg", "irregularity_r0.svg", "irregularity_r0.csv"):
        assert (tmp_path / f).stat().st_size > 1000
    assert "f@350" in r.output and "32 m" in r.output


def test_simulate_command(wuhan, tmp_path):
    r = CliRunner().invoke(
        main,
        ["simulate", str(wuhan), "--train", "CRH2C", "--speed", "250", "--settlement", "20", "-o", str(tmp_path)],
        catch_exceptions=False,
    )
    assert r.exit_code == 0, r.output
    assert "car-body vertical acceleration, over bogie" in r.output and "wheel unloading rate" in r.output
    npz = np.load(next(tmp_path.glob("*.npz")))
    assert npz["carbody_acc"].shape[1:] == (8, 3) and npz["wheel_force"].shape[1] == 32
    assert next(tmp_path.glob("*.csv")).read_text().startswith("t_s,x_lead_m,car1_centre_acc_m_s2")
    assert next(tmp_path.glob("*.svg")).stat().st_size > 1000


@pytest.mark.parametrize(
    "args,key",
    [
        (["--train", "CRH9"], "--train"),
        (["--train", "CRH2C", "--speed", "-3"], "--speed"),
        (["--train", "CRH2C", "--realization", "5"], "--realization"),
    ],
)
def test_simulate_bad_arguments(wuhan, tmp_path, args, key):
    base = ["simulate", str(wuhan), "--speed", "250"]
    r = CliRunner().invoke(main, base + args + ["-o", str(tmp_path)])
    assert r.exit_code == 2 and key in r.output


def test_python_dash_m_and_exit_code_for_usage_error():
    r = subprocess.run([sys.executable, "-m", "settlecheck", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and "settlecheck" in r.stdout
    r = subprocess.run([sys.executable, "-m", "settlecheck", "no-such-command"], capture_output=True, text=True)
    assert r.returncode == 2
    r = subprocess.run(
        [sys.executable, "-m", "settlecheck", "validate", "/nonexistent.toml"], capture_output=True, text=True
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr and "not found" in r.stderr


def test_cache_clear(tmp_path, quick):
    f = tmp_path / "q.toml"
    f.write_text(quick.read_text())
    from settlecheck.analysis.cache import ResultCache, task_key

    ResultCache(tmp_path / ".settlecheck-cache", owner=f).put(task_key({"a": 1}), {"x": 1})
    (tmp_path / ".settlecheck-cache" / "ab").mkdir(parents=True)
    (tmp_path / ".settlecheck-cache" / "ab" / "abc.json").write_text("{}")  # not a cache entry's name: kept
    r = CliRunner().invoke(main, ["cache", "clear", str(f)])
    assert r.exit_code == 0 and "removed 1" in r.output
    assert (tmp_path / ".settlecheck-cache" / "ab" / "abc.json").exists()


def _fake_result():
    from types import SimpleNamespace

    t = np.linspace(0.0, 2.0, 801)
    wave = np.sin(7.0 * t)
    return SimpleNamespace(
        t=t,
        carbody_acc=np.stack([np.stack([wave, 0.5 * wave, -wave], axis=1)] * 2, axis=1),
        wheel_force=6.5e4 + 1e3 * np.stack([wave, -wave, wave, 0.2 * wave], axis=1),
        static_load=np.full(4, 6.5e4),
        girder_disp=-1e-4 * np.stack([wave**2, 0.5 * wave**2], axis=1),
    )


def test_figure_process_draws_the_figure_of_the_figure_function(monkeypatch):
    """simulate draws its figure in a forked process (docs/performance.md): the same SVG as drawn in this
    process, the same where it cannot fork (a thread imports matplotlib), and a failure there is raised here."""
    from settlecheck import cli
    from settlecheck.report import figures

    res = _fake_result()
    here = figures.time_histories(res, "a fake run")
    assert cli._FigureProcess.start().render(res, "a fake run")() == here
    import multiprocessing

    with monkeypatch.context() as m:
        m.setattr(multiprocessing, "get_all_start_methods", lambda: ["spawn"])
        proc = cli._FigureProcess.start()
        assert proc._conn is None and proc.render(res, "a fake run")() == here

    def broken(res, title):
        raise ValueError("no figure today")

    monkeypatch.setattr(figures, "time_histories", broken)
    with pytest.raises(RuntimeError, match="no figure today"):
        cli._FigureProcess.start().render(res, "a fake run")()
