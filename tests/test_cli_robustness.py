"""Input robustness on the command line (issue #11): every case is a subprocess with its exit code and message
asserted. ``validate`` runs every check ``run`` makes before its first simulation, with the same message."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from settlecheck.analysis.context import build_context
from settlecheck.analysis.preflight import MAX_MEMORY_BYTES, MAX_RUNS, preflight, simulated_path
from settlecheck.cli import main
from settlecheck.config.project import load_project
from settlecheck.excitation import mapping

ROOT = Path(__file__).resolve().parent.parent
QUICK = (ROOT / "sample_projects" / "quick.toml").read_text(encoding="utf-8")


def cli(*args, cwd=None, env=None, timeout=120):
    """Run ``python -m settlecheck`` in a subprocess; returns the CompletedProcess (text)."""
    e = {**os.environ, "SETTLECHECK_DEBUG": "", **(env or {})}
    return subprocess.run(
        [sys.executable, "-m", "settlecheck", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=e,
        timeout=timeout,
    )


def inproc(*args, env=None):
    """Run the CLI in this process (a cheaper second opinion beside a subprocess); returns the click Result."""
    return CliRunner(env=env).invoke(main, [str(a) for a in args])


def assert_input_error(r, *needles):
    """Exit code 2, no traceback, every needle in stderr."""
    code = r.returncode if hasattr(r, "returncode") else r.exit_code
    assert code == 2, (code, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr, r.stderr
    for n in needles:
        assert n in r.stderr, (n, r.stderr)


def project(tmp_path, text=QUICK, name="p.toml") -> Path:
    f = tmp_path / name
    f.write_text(text, encoding="utf-8")
    return f


def write_profile(path: Path, x0: float, x1: float, bad_row: str | None = None) -> None:
    x = np.arange(x0, x1 + 1e-9, 0.5)
    rows = [f"{v:g},{0.3 * np.sin(v / 7):.6f}" for v in x]
    if bad_row is not None:
        rows.insert(3, bad_row)
    path.write_text("x_m,z_mm\n" + "\n".join(rows) + "\n", encoding="utf-8")


def with_profile(csv_name: str) -> str:
    return QUICK.replace('spectrum = "tbt3352_vertical"', f'spectrum = "none"\nprofile_csv = "{csv_name}"')


# --- item 1: a measured profile must cover the simulated path -------------------------------------------


def test_profile_that_misses_the_track_is_refused(tmp_path):
    write_profile(tmp_path / "far.csv", 10_000.0, 10_400.0)
    f = project(tmp_path, with_profile("far.csv"))
    lo, hi = simulated_path(build_context(load_project(f)))
    # run-in 60 m plus a 3-car train (> 70 m) behind the leading wheel; 4 x 24 m girders + 30 m margin + the train
    assert lo <= -60 - 70 and hi >= 4 * 24 + 30 + 70
    needles = ("far.csv", "10000 .. 10400 m", f"{lo:g} .. {hi:g} m", "track.irregularity.profile_csv")
    assert_input_error(cli("validate", f), *needles)
    assert_input_error(inproc("run", f, "-o", tmp_path / "out"), *needles)


def test_profile_covering_the_path_is_accepted(tmp_path):
    f = project(tmp_path, with_profile("ok.csv"))
    lo, hi = simulated_path(build_context(load_project(project(tmp_path, QUICK, "q.toml"))))
    write_profile(tmp_path / "ok.csv", np.floor(lo), np.ceil(hi))
    r = inproc("validate", f)
    assert r.exit_code == 0 and "valid" in r.stdout, r.output


# --- item 2: validate runs every check that run makes before simulating ------------------------------------


@pytest.mark.parametrize(
    "change,needles",
    [  # the reason comes from the simulation's own stability check (analysis.simulate.check_stability)
        ("elements_per_bay = 3", ["analysis", "elements_per_bay = 3", "refused"]),
        # dt = 1e-3 s: dt sqrt(k_H / m_w) = 1.2 for the 950 kg wheelset of the CRH380A, the explicit wheelset diverges
        ("dt_s = 1e-3", ["analysis", "dt_s = 0.001", "refused"]),
        # the contact response columns reach 5.4 m beyond a wheel at the default step (analysis.simulate.contact_reach)
        ("window_margin_m = 6.0", ["analysis.window_margin_m", "value 6 refused", "use window_margin_m >= 8 m"]),
    ],
)
def test_validate_refuses_unstable_numerics_like_run(tmp_path, change, needles):
    f = project(tmp_path, QUICK.replace("run_in_m = 60.0", f"run_in_m = 60.0\n{change}"))
    rv, rr = cli("validate", f), inproc("run", f, "-o", tmp_path / "out")
    assert_input_error(rv, *needles)
    assert_input_error(rr, *needles)
    assert rv.stderr == rr.stderr  # one validation path: the same message
    assert not (tmp_path / "out" / "results.json").exists()


@pytest.mark.parametrize(
    "row,needles",
    [
        ("12.0,abc", ["line 5", "not a number"]),
        ("12.0,nan", ["line 5", "not finite"]),
        ("-1000,0.1", ["line 5", "must be greater than the previous"]),
    ],
)
def test_validate_reads_the_profile_csv(tmp_path, row, needles):
    f = project(tmp_path, with_profile("m.csv"))
    write_profile(tmp_path / "m.csv", -300.0, 400.0, bad_row=row)
    rv = cli("validate", f)
    # the project file and the key that references the CSV first, then the CSV and its line (review item 14)
    assert_input_error(rv, 'p.toml: track.irregularity.profile_csv = "m.csv": ', "m.csv", *needles)
    assert inproc("run", f, "-o", tmp_path / "out").stderr == rv.stderr


def test_missing_csv_names_the_project_file_and_key(tmp_path):
    assert_input_error(
        cli("validate", project(tmp_path, with_profile("nothere.csv"))),
        'p.toml: track.irregularity.profile_csv = "nothere.csv": ',
        "profile CSV not found",
    )
    text = QUICK.replace("[analysis]", '[[track.defects]]\nkind = "csv"\npath = "gone.csv"\n\n[analysis]', 1)
    assert_input_error(cli("validate", project(tmp_path, text)), 'track.defects[0].path = "gone.csv": ', "not found")


@pytest.mark.parametrize("design", ["50.0", "30.5"])
def test_design_settlement_outside_the_range_is_refused(tmp_path, design):
    f = project(tmp_path, QUICK.replace("design_settlement_mm = 5.0", f"design_settlement_mm = {design}"))
    needles = ("project.design_settlement_mm", f"value {float(design):g} mm", "line[0].settlement_range_mm = [0, 30]")
    assert_input_error(cli("validate", f), *needles)
    assert_input_error(inproc("check", f), *needles)


def test_design_settlement_at_the_range_end_is_accepted(tmp_path):
    f = project(tmp_path, QUICK.replace("design_settlement_mm = 5.0", "design_settlement_mm = 30.0"))
    r = inproc("validate", f)
    assert r.exit_code == 0, r.output


# --- item 5: user mistakes are input errors, named, before any simulation -----------------------------------


def test_schema_version_minus_one(tmp_path):
    r = cli("validate", project(tmp_path, QUICK.replace("schema_version = 1", "schema_version = -1")))
    assert_input_error(r, "schema_version", "-1", "allowed: 1..1")


def test_non_utf8_project_file(tmp_path):
    f = tmp_path / "latin1.toml"
    f.write_bytes(QUICK.replace("Quick check", "Qu\xe9bec check").encode("latin-1"))
    assert_input_error(cli("validate", f), "latin1.toml", "line 8", "not UTF-8", "0xe9")


def test_report_into_an_existing_file_is_refused_before_simulating(tmp_path):
    (tmp_path / "README.md").write_text("keep me\n")
    f = project(tmp_path)
    r = cli("report", f, "-o", "README.md", "--no-pdf", cwd=tmp_path)
    assert_input_error(r, "--output", "README.md", "existing file")
    assert (tmp_path / "README.md").read_text() == "keep me\n"
    assert not (tmp_path / ".settlecheck-cache").exists()  # nothing was simulated


def test_unwritable_output_directory(tmp_path):
    f = project(tmp_path)
    # /proc does not accept new folders, not even for root (a chmod-ed folder would not stop root)
    r = cli("run", f, "-o", "/proc/settlecheck-out")
    assert_input_error(r, "--output", "/proc/settlecheck-out", "cannot create")
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            assert_input_error(cli("run", f, "-o", ro), "--output", "not writable")
        finally:
            ro.chmod(0o700)
    assert not (tmp_path / ".settlecheck-cache").exists()


def test_check_junit_into_a_missing_folder(tmp_path):
    r = cli("check", project(tmp_path), "--junit", "/nonexistent/dir/j.xml")
    assert_input_error(r, "--junit", "/nonexistent/dir", "does not exist")
    assert not (tmp_path / ".settlecheck-cache").exists()


def test_unwritable_cache_folder_falls_back_to_the_user_cache(tmp_path):
    f = project(tmp_path, QUICK + '\n[compute]\ncache_dir = "/proc/settlecheck-cache"\n')
    user = tmp_path / "usercache"
    r = cli("run", f, "-o", tmp_path / "out", env={"XDG_CACHE_HOME": str(user)})
    assert r.returncode == 0, r.stderr
    assert "cache folder /proc/settlecheck-cache is not writable" in r.stderr and str(user / "settlecheck") in r.stderr
    assert len(list((user / "settlecheck").rglob("*.json"))) >= 1


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
def test_project_in_a_read_only_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    f = project(ro)
    ro.chmod(0o500)
    try:
        r = cli("run", f, "-o", tmp_path / "out", env={"XDG_CACHE_HOME": str(tmp_path / "uc")})
    finally:
        ro.chmod(0o700)
    assert r.returncode == 0, r.stderr
    assert "is not writable" in r.stderr and str(tmp_path / "uc" / "settlecheck") in r.stderr


# --- item 7: contradictory or absurd input -------------------------------------------------------------------


def test_settled_pier_and_settlement_profile_together(tmp_path):
    text = QUICK.replace("settled_pier = 2", "settled_pier = 2\nsettlement_profile_mm = [0.0, 0.0, 5.0, 0.0, 0.0]")
    assert_input_error(cli("validate", project(tmp_path, text)), "line[0].settled_pier", "not both")


def test_huge_run_in_is_refused_unless_forced(tmp_path):
    f = project(tmp_path, QUICK.replace("run_in_m = 60.0", "run_in_m = 1e7"))
    needles = ("analysis", "run_in_m = 1e+07", "GiB per worker", "allowed: <= 2 GiB", "--force")
    assert_input_error(cli("validate", f), *needles)
    assert_input_error(inproc("run", f, "-o", tmp_path / "out"), *needles)
    size = preflight(load_project(f), force=True)
    # 2 x 1e7 m of profile at 25 mm alone is 6 GB of float64
    assert size.memory_bytes > 1e10 > MAX_MEMORY_BYTES
    r = inproc("validate", f, "--force")
    assert r.exit_code == 0 and "valid" in r.stdout


def test_half_a_million_speeds_are_refused(tmp_path):
    text = QUICK.replace("speeds_kmh = [350]", "speed_range_kmh = { start = 100, stop = 600, step = 0.001 }")
    r = cli("validate", project(tmp_path, text))
    assert_input_error(r, "fleet[0].speed_range_kmh", "500001 speeds", f"allowed: <= {MAX_RUNS}", "--force")


# --- item 6: Dask scheduler addresses ----------------------------------------------------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_scheduler_closed_port(tmp_path):
    port = _free_port()
    r = cli("run", project(tmp_path), "-o", tmp_path / "out", "--scheduler", f"tcp://127.0.0.1:{port}")
    assert_input_error(r, "--scheduler", f"tcp://127.0.0.1:{port}", "connection refused")


def test_scheduler_not_an_address(tmp_path):
    r = cli("run", project(tmp_path), "-o", tmp_path / "out", "--scheduler", "not-an-address")
    assert_input_error(r, "--scheduler", "'not-an-address' is not a scheduler address", "tcp://host:port")


def test_scheduler_address_where_an_http_server_answers(tmp_path):
    class Quiet(BaseHTTPRequestHandler):
        def do_HEAD(self):
            self.send_response(200)
            self.end_headers()

        def log_message(self, *args):
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    th = threading.Thread(target=server.serve_forever, daemon=True)
    th.start()
    try:
        port = server.server_address[1]
        f = project(tmp_path, QUICK + f'\n[compute]\nscheduler = "tcp://127.0.0.1:{port}"\nconnect_timeout_s = 1.5\n')
        r = cli("run", f, "-o", tmp_path / "out", timeout=60)
        assert_input_error(r, "compute.scheduler", f"127.0.0.1:{port}", "within 1.5 s", "an HTTP server answered")
    finally:
        server.shutdown()


def test_scheduler_without_dask_installed(tmp_path):
    block = (
        "import sys; sys.modules['distributed'] = None; sys.modules['dask.distributed'] = None; "
        "sys.argv = ['settlecheck'] + sys.argv[1:]; from settlecheck.cli import main; main()"
    )
    f = project(tmp_path)
    r = subprocess.run(
        [
            sys.executable,
            "-c",
            block,
            "run",
            str(f),
            "-o",
            str(tmp_path / "out"),
            "--scheduler",
            "tcp://127.0.0.1:8786",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert_input_error(r, "--scheduler", 'pip install "settlecheck[distributed]"')


# --- item 8: excitation CSV in mm ----------------------------------------------------------------------------


def test_excitation_csv_equals_the_closed_form_mapping_in_mm(tmp_path):
    f = project(tmp_path)
    r = cli("excitation", f, "-o", tmp_path / "exc")
    assert r.returncode == 0, r.stderr
    path = tmp_path / "exc" / "rail_deformation_24_m.csv"
    head = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    rp = load_project(f)
    lc = build_context(rp).lines["24 m"]
    x = data[:, 0]
    unit = mapping.rail_deformation_closed_form(
        lc.rail_domain, lc.geom, lc.settlement_shape, rp.fastener.stiffness, rp.rail.bending_stiffness, x
    )
    settlements_mm = [d * 1e3 for d in rp.project.report.profile_settlements]
    assert head[1:] == [f"z_mm_d{d:g}mm" for d in settlements_mm]
    for k, d_mm in enumerate(settlements_mm):
        # z [mm] = d [mm] x unit deformation [m/m]; the peak is about the settlement itself (not 1000 x)
        np.testing.assert_allclose(data[:, k + 1], d_mm * unit, rtol=1e-5, atol=1e-6 * d_mm)
        assert 0.9 * d_mm < np.max(np.abs(data[:, k + 1])) < 1.1 * d_mm


# --- item 10: init -------------------------------------------------------------------------------------------


def test_init_sets_the_name_and_keeps_comments(tmp_path):
    r = cli("init", tmp_path / "Pier 7 study")
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "Pier 7 study" / "project.toml").read_text(encoding="utf-8")
    assert 'name = "Pier 7 study"' in text and "Quick check" not in text
    comments = [ln for ln in text.splitlines() if ln.lstrip().startswith("#")]
    assert len(comments) >= 10 and any("[mm]" in c for c in comments) and any("[m]" in c for c in comments)
    assert load_project(tmp_path / "Pier 7 study" / "project.toml").project.project.name == "Pier 7 study"
    # everything else is the sample, line for line
    sample = QUICK.splitlines()
    got = text.splitlines()
    assert len(sample) == len(got) and sum(a != b for a, b in zip(sample, got)) == 1


def test_validate_output_states_the_size(tmp_path):
    r = inproc("validate", project(tmp_path))
    assert r.exit_code == 0 and "about 4 runs" in r.stdout  # 1 group: d = 0, d_ref, 1 realization + 1 verification


def test_init_help_and_readme_name_every_shipped_sample():
    """Review item 22: the --sample help and the README list every shipped sample project."""
    from settlecheck._resources import data_dir
    from settlecheck.cli import sample_projects

    names = sorted(sample_projects(data_dir("samples")))
    assert {"quick", "wuhan-guangzhou", "basis_spatial", "transition"} <= set(names)
    help_text = " ".join(inproc("init", "--help").output.split())
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    row = next(ln for ln in readme.splitlines() if "settlecheck init DIR" in ln)
    for n in names:
        assert n in help_text and f"`{n}`" in row, n


def test_rules_show_unknown_names_the_command_line():
    r = inproc("rules", "show", "nonexist")
    assert r.exit_code == 2 and "<command line>: rules show NAME: unknown rule set 'nonexist'" in r.output
    assert "<inline>" not in r.output


def test_dimensionless_limits_are_printed_without_a_unit_one():
    """Review item 19: "limit <= 0.8", not "limit <= 0.8 1"; a limit with a unit keeps it."""
    from settlecheck.report.junit import _unit

    out = inproc("rules", "show", "tb10621-2014").output
    assert re.search(r"limit <= 0\.8; index derailment_coefficient", out), out
    assert not re.search(r"limit \S+ [\d.]+ 1;", out)
    assert "limit <= 0.13 g;" in out
    assert _unit("1") == "" and _unit("mm") == " mm"


def test_rules_show_prints_the_notes_that_tie_the_twist_rules_to_the_model():
    """The twist rules' notes (support deformation only, torsion-free girders) and the EN 1990 speed classes are
    printed, not only in the rule files."""
    out = inproc("rules", "show", "en1990-a2").output
    block = out[out.index("EU.EN1990.TWIST:") :]
    assert "notes: Support deformation only; the live-load twist" in block and "torsion-free girders" in block
    assert "applies to: speeds 200.5-600 km/h" in block
    assert "EU.EN1990.TWIST_T1: Deck twist over 3 m, V <= 120 km/h" in out
