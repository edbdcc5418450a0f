"""Command line: ``settlecheck`` (click).

Exit codes: 0 all rules pass, 1 a rule fails, 2 usage / project-file / data-file error,
3 internal or numerical error, 130 interrupted (finished groups stay in the cache; rerun to resume).
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

from settlecheck.analysis.threads import one_thread_environment

one_thread_environment()  # before numpy loads: one BLAS thread (docs/performance.md, 'BLAS threads')

import click  # noqa: E402

from settlecheck import __version__  # noqa: E402
from settlecheck.errors import (  # noqa: E402
    EXIT_INPUT_ERROR,
    EXIT_INTERRUPTED,
    EXIT_NUMERICAL_ERROR,
    EXIT_RULE_FAILS,
    Interrupted,
    SettlecheckError,
)


def _resume_command() -> str:
    """The command line that was run (re-running it resumes from the cache)."""
    import shlex

    return shlex.join(["settlecheck", *sys.argv[1:]])


def _os_error_text(exc: OSError) -> str:
    """An operating-system error as ``path: reason`` (both paths of a rename)."""
    paths = [str(p) for p in (exc.filename, exc.filename2) if p is not None]
    reason = exc.strerror or str(exc) or type(exc).__name__
    return f"{' -> '.join(paths)}: {reason}" if paths else f"{type(exc).__name__}: {reason}"


def _missing_dependency_text(exc: ImportError) -> str:
    """A dependency that is not installed, with the command that installs it."""
    name = exc.name or str(exc)
    return (
        f"the Python package {name!r} is not installed in this environment ({sys.executable}); settlecheck needs "
        "it: python -m pip install -e . (from the source folder) or python -m pip install settlecheck"
    )


class _Group(click.Group):
    def main(self, *args, **kwargs):
        from settlecheck.analysis.execution import handle_termination_signals, restore_signal_handlers

        saved = handle_termination_signals()  # SIGTERM, SIGHUP: like Ctrl-C
        try:
            return super().main(*args, standalone_mode=False, **kwargs)
        except click.exceptions.Exit as exc:
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            exc.show()
            sys.exit(EXIT_INPUT_ERROR)
        except (click.exceptions.Abort, KeyboardInterrupt) as exc:  # outside a sweep (click turns it into Abort)
            signum = getattr(exc.__cause__ if isinstance(exc, click.exceptions.Abort) else exc, "signum", None)
            click.echo(f"interrupted; finished groups stay in the cache; resume with: {_resume_command()}", err=True)
            sys.exit(EXIT_INTERRUPTED if signum is None else 128 + signum)
        except Interrupted as exc:
            click.echo(f"{exc}; resume with: {_resume_command()}", err=True)
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(exc.exit_code)  # the cache is complete; skip the clean-up a second Ctrl-C could cut short
        except SettlecheckError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(exc.exit_code)
        except OSError as exc:  # a path the user gave (or its file system) refused: an input error, not a bug
            _fail(f"error: {_os_error_text(exc)}", EXIT_INPUT_ERROR)
        except ModuleNotFoundError as exc:
            if (exc.name or "").split(".")[0] == "settlecheck":  # a broken installation of settlecheck itself
                _internal_error(exc)
            _fail(f"error: {_missing_dependency_text(exc)}", EXIT_NUMERICAL_ERROR)
        except Exception as exc:  # an internal error: short message, exit 3
            _internal_error(exc)
        finally:
            restore_signal_handlers(saved)


def _fail(message: str, code: int) -> None:
    """Print ``message`` on stderr and exit with ``code`` (re-raise with SETTLECHECK_DEBUG=1)."""
    click.echo(message, err=True)
    if os.environ.get("SETTLECHECK_DEBUG"):
        raise
    sys.exit(code)


def _internal_error(exc: BaseException) -> None:
    """An internal error: a short message and exit code 3."""
    _fail(
        f"internal error: {type(exc).__name__}: {exc} (please report; rerun with SETTLECHECK_DEBUG=1 for a traceback)",
        EXIT_NUMERICAL_ERROR,
    )


USER_HELP = """Pier-settlement safety threshold of high-speed railway bridges by train-track-bridge dynamics.

\b
Start with a sample project, check it, then write the report:
  settlecheck init myproject
  settlecheck validate myproject/project.toml
  settlecheck report myproject/project.toml      (report.html, report.pdf, results.json in myproject/out/)

Outputs go to out/ beside the project file unless -o/--output is given. 'settlecheck COMMAND --help' describes
each command; 'settlecheck schema' lists every key of the project file.

\b
Exit codes: 0 success (check: every rule passes), 1 a rule fails (check, monitor),
2 input error (the message names the file, the key or option, the value and the allowed range),
3 numerical or internal error, 130 interrupted (finished work stays in the cache; rerun to resume).
"""


@click.group(cls=_Group, help=USER_HELP)
@click.version_option(__version__, prog_name="settlecheck")
def main():
    """settlecheck command group."""


def _check_outputs(project, command, outdir=None, files=None, option="--output", extra=()):
    """No output of ``command`` may overwrite its input files (the project file, the files it references,
    ``extra`` files) or another of its outputs; checked before any simulation (exit 2 naming the option)."""
    from settlecheck.report.outputs import OUTPUT_NAMES, check_output_paths, input_files

    inputs = input_files(project)
    for f in extra:
        if f is not None:
            inputs.setdefault(Path(f).resolve(), f"the input file {f}")
    check_output_paths(outdir, files, inputs=inputs, writes=OUTPUT_NAMES[command], outdir_option=option)


OUTPUT_HELP = "output folder [default: out/ beside the project file]"


def _output_dir(project: str, outdir: str | None) -> str:
    """The output folder: the one given, else ``out/`` beside the project (or line) file, not the current folder."""
    return outdir if outdir is not None else str(Path(project).parent / "out")


def _load(path):
    from settlecheck import api

    return api.study_project(path)


@main.command()
@click.argument("project", type=click.Path())
@click.option("--force", is_flag=True, help="accept a study above the size limits (memory, number of runs)")
def validate(project, force):
    """Validate a project file: every check 'run' makes before simulating (exit 2 naming the key if wrong)."""
    from settlecheck.analysis.preflight import preflight

    rp = _load(project)
    size = preflight(rp, force=force)
    _step_note(size)
    from settlecheck.rules.evaluate import active_rules
    from settlecheck.rules.registry import RuleRegistry

    rules = active_rules(RuleRegistry.discover(), rp)
    _print_notes(rp, rules)
    p = rp.project
    verified = ""
    if rp.verification is not None:
        example = " (EXAMPLE records, not a verification)" if rp.verification.data.verification.example else ""
        verified = f" ({sum(a.verified for a in rules)} verified by records{example})"
    click.echo(
        f"{project}: valid (schema version {p.schema_version}); {len(p.line)} line(s), "
        f"{len(p.fleet)} train(s), {sum(len(t.spec.speed_list) for t in rp.trains)} train-speed pairs, "
        f"{len(rules)} rules{verified}; about {size.runs} runs, {size.memory_bytes / 1024**2:.0f} MiB per worker, "
        f"{_duration(size.cpu_seconds)} CPU time (estimate)"
    )


def _print_notes(rp, rules=None) -> None:
    """Plausibility notes (values that look like a unit mistake) on stderr; they do not stop the command."""
    from settlecheck.rules.plausibility import deformation_notes, override_notes, settlement_notes

    if rules is None:
        from settlecheck.rules.evaluate import active_rules
        from settlecheck.rules.registry import RuleRegistry

        rules = active_rules(RuleRegistry.discover(), rp)
    for text in settlement_notes(rp) + deformation_notes(rp) + override_notes(rp, rules):
        click.echo(f"note: {text}", err=True)


def _duration(seconds: float) -> str:
    """A CPU-time estimate [s] in the unit that reads best."""
    from settlecheck.units import to_hours, to_minutes

    if seconds < 120:
        return "< 1 s" if seconds < 1 else f"{seconds:.0f} s"
    return f"{to_minutes(seconds):.0f} min" if seconds < 7200 else f"{to_hours(seconds):.1f} h"


@main.command()
@click.option("-o", "--output", type=click.Path(), help="write to a file instead of stdout")
def schema(output):
    """Print the JSON Schema of the project file."""
    from settlecheck.config.jsonschema import project_schema
    from settlecheck.report.files import write_json

    if output:
        from settlecheck.report.outputs import check_output_file

        write_json(project_schema(), check_output_file(output, "-o/--output"), indent=2, newline=True)
    else:
        click.echo(json.dumps(project_schema(), indent=2) + "\n", nl=False)


@main.group(invoke_without_command=True)
@click.pass_context
def library(ctx):
    """List the component library (vehicles, rails, fasteners, girders, spectra, support stacks, wheel and rail
    profiles, spatial vehicles) with provenance."""
    if ctx.invoked_subcommand is not None:
        return
    from settlecheck.config import library as lib
    from settlecheck.units import to_kn

    for kind in lib.KINDS:
        click.echo(f"{kind}:")
        for name in lib.list_ids(kind):
            d = lib.load(kind, name)
            pv = d.provenance
            flag = f"  PROXY for {pv.proxy_for}" if pv.proxy else ""
            extra = ""
            if kind == "vehicles":
                extra = f"  P0 = {to_kn(d.cars[d.formation[0]].static_wheel_load):.2f} kN"
            elif kind == "girders":
                extra = f"  f1 = {d.first_frequency_hz:.3f} Hz" + ("  (estimated)" if d.estimated else "")
            click.echo(f"  {name:24s} {d.name}{flag}{extra}")
            click.echo(f"  {'':24s} source: {pv.source[:110]}  [{pv.evidence}]")


@library.command("show")
@click.argument("name")
def library_show(name):
    """Print one data set (searched in every kind)."""
    import tomli_w

    from settlecheck.config import library as lib
    from settlecheck.config._schema import to_dict
    from settlecheck.errors import InputError

    for kind in lib.KINDS:
        if name.lower() in lib.list_ids(kind):
            click.echo(f"# {kind[:-1]} {name}")
            click.echo(tomli_w.dumps(to_dict(lib.load(kind, name.lower()))))
            return
    raise InputError("<library>", name, "no such data set; see 'settlecheck library'")


def _print_transition(tr: dict | None, design_mm: float | None = None) -> None:
    """The embankment at the abutments: its static transition rules (the columns of ``check``), every rule failing
    at its design settlement with value and limit, and the critical embankment settlement, the piers at their
    design settlement ``design_mm`` (nothing without an embankment-abutment transition)."""
    from settlecheck.report.transition import failure_text

    if not tr:
        return
    emb = tr.get("embankment")
    if tr["static_checks"]:
        at = f" {emb['design_settlement_mm']:.2f} mm" if emb else ""
        piers = f" {design_mm:.2f} mm" if design_mm is not None else ""
        click.echo(f"embankment at the abutments, at its design settlement{at} (the piers at theirs{piers}):")
        for s in tr["static_checks"]:
            click.echo(
                f"{'transition':>10s} {'':5s} {s['girder']:>7s} {s['rule_id']:>26s} {s['value']:9.4f} "
                f"{s['limit']:9.4g} {_unit(s['unit']):>5s} {s['utilisation']:6.3f}  {s['status'].upper()}"
            )
    for f in tr.get("design_failures") or []:
        click.echo(f"embankment FAILS: {failure_text(f)}")
    c = tr["critical_embankment"]
    if c is not None and emb:
        where = (
            f"{c['settlement_mm']:.2f} mm ({c['rule_id']}, {c['kind']})"
            if c["settlement_mm"] is not None
            else ("not reached within the settlement range")
        )
        mu = tr.get("max_utilisation")
        util = "" if mu is None else f", utilisation {mu['utilisation']:.2f} ({mu['rule_id']})"
        state = "FAIL" if tr.get("design_failures") else "PASS"
        click.echo(
            f"critical embankment settlement: {where}, design {emb['design_settlement_mm']:.2f} mm{util}, {state}"
        )
    for r in tr.get("not_evaluated") or []:
        click.echo(f"transition rule not evaluated: {r['rule_id']} - {r['reason']}")


def _unit(u: str) -> str:
    """A rule unit for the console (1 -> -, permille -> ‰)."""
    return {"1": "-", "permille": "‰", "m/s2": "m/s²"}.get(u, u)


@main.command()
@click.argument("directory", type=click.Path())
@click.option(
    "--sample",
    default="quick",
    show_default=True,
    help="sample project to copy: quick, quick_verified (with EXAMPLE verification records), acceptance (load "
    "cases for acceptance), wuhan-guangzhou, basis_spatial (spatial model), transition (support stacks), "
    "embankment (settled embankment at the abutments) or pier_lateral (lateral displacement and tilt of piers)",
)
def init(directory, sample):
    """Scaffold a project directory from a shipped sample project."""
    from settlecheck._resources import data_dir
    from settlecheck.config.project import parse_project, scaffold_text
    from settlecheck.errors import InputError

    samples = sample_projects(data_dir("samples"))
    if sample not in samples:
        raise InputError("<init>", "--sample", f"unknown sample {sample!r}; available: {', '.join(sorted(samples))}")
    d = Path(directory)
    target = d / "project.toml"
    if target.exists() or target.is_symlink():
        raise InputError("<command line>", "DIRECTORY", f"{target} exists already; not overwritten")
    text = samples[sample].read_text(encoding="utf-8")
    companion = parse_project(text, str(samples[sample])).rules.verification  # copied beside the project
    if companion is not None and (d / companion).exists():
        raise InputError("<command line>", "DIRECTORY", f"{d / companion} exists already; not overwritten")
    from settlecheck.report.outputs import check_output_dir

    check_output_dir(d, "DIRECTORY")
    target.write_text(scaffold_text(text, d.resolve().name), encoding="utf-8")
    if companion is not None:
        shutil.copyfile(samples[sample].parent / companion, d / companion)
        click.echo(f"wrote {d / companion} (EXAMPLE verification records of the sample, not a verification)")
    click.echo(f"wrote {target} (from sample '{sample}'); next: settlecheck validate {target}")


def sample_projects(folder: Path) -> dict[str, Path]:
    """The shipped sample projects {name: file}: the TOML files of ``folder`` except the example data files
    (``*.example.toml``) that samples reference."""
    return {p.stem: p for p in folder.glob("*.toml") if not p.name.endswith(".example.toml")}


_VERIFICATION_HELP = "verification file of the limits: show which rules its records verify"
_PROJECT_HELP = "project file: its rule sets, overrides and [rules] verification file"


def _verification_source(verification, project):
    """(verification file or None, overrides, project rule sets or None) from the ``rules`` options."""
    from settlecheck.config.verification import load_verification
    from settlecheck.errors import InputError

    if verification and project:
        raise InputError("<command line>", "--verification", "give either --verification or --project, not both")
    if project:
        rp = _load(project)
        return rp.verification, rp.project.rules.overrides, rp
    return (load_verification(verification) if verification else None), None, None


def _project_file(rp) -> str:
    return "the project" if rp is None else rp.file


def _record_line(rec) -> str:
    if rec is None:
        return "no verification record (not verified)"
    note = f"; note: {rec.note}" if rec.note else ""
    return f"{rec.statement}; value read {rec.value_text}{note}"


@main.group(invoke_without_command=True)
@click.option("--verification", type=click.Path(), default=None, help=_VERIFICATION_HELP)
@click.option("--project", type=click.Path(), default=None, help=_PROJECT_HELP)
@click.pass_context
def rules(ctx, verification, project):
    """List shipped and installed rule sets (with --verification or --project: how many rules are verified)."""
    ctx.obj = (verification, project)
    if ctx.invoked_subcommand is not None:
        return
    from settlecheck.rules.registry import RuleRegistry
    from settlecheck.rules.verification import verified_records

    ver, overrides, rp = _verification_source(verification, project)
    reg = RuleRegistry.discover()
    names = sorted(reg.rulesets.items())
    if rp is not None:
        names = [
            (n, reg.path_of(n, rp.base_dir, rp.file, f"rules.sets[{i}]")) for i, n in enumerate(rp.project.rules.sets)
        ]
    known = set()
    for name, path in names:
        rs = reg.load(str(path))
        known |= {r.id for r in rs.rule}
        state = ""
        if ver is not None:
            n = len(verified_records(rs, str(path), ver, overrides, _project_file(rp)))
            state = f"  {n} of {len(rs.rule)} verified"
        click.echo(f"{name:16s} {rs.ruleset.name}  ({len(rs.rule)} rules){state}  [{path}]")
    for p in reg.plugins:
        click.echo(f"plugin: {p}")
    if ver is not None:
        head = ver.data.verification
        mark = " -- EXAMPLE file, not a verification" if head.example else ""
        click.echo(f"verification file: {ver.path} ({head.title}; {len(ver.data.record)} records){mark}")
        other = [r.rule_id for r in ver.data.record if r.rule_id not in known]
        if other:
            click.echo(f"records of rules in none of these rule sets: {', '.join(other)}")


@rules.command("show")
@click.argument("name")
@click.option("--verification", type=click.Path(), default=None, help=_VERIFICATION_HELP)
@click.option("--project", type=click.Path(), default=None, help=_PROJECT_HELP)
@click.pass_context
def rules_show(ctx, name, verification, project):
    """Print every rule of a rule set with limit, clause, evidence (and verification state)."""
    from settlecheck.rules.registry import RuleRegistry
    from settlecheck.rules.verification import verified_records

    outer = ctx.obj or (None, None)
    ver, overrides, rp = _verification_source(verification or outer[0], project or outer[1])
    reg = RuleRegistry.discover()
    base = None if rp is None else rp.base_dir
    path = reg.path_of(name, base, "<command line>", "rules show NAME")
    rs = reg.load(str(path), file="<command line>", key="rules show NAME")
    records = {} if ver is None else verified_records(rs, str(path), ver, overrides, _project_file(rp))
    click.echo(f"{rs.ruleset.name} ({rs.ruleset.code} {rs.ruleset.edition})\nsource: {rs.ruleset.source}\n")
    for r in rs.rule:
        _echo_rule(r, (overrides or {}).get(r.id), records.get(r.id), ver is not None)


def _rule_flag(e) -> str:
    """The ``rules show`` note of how a study treats an index (catalogue entry ``e``; None: a plugin's own index,
    no flag)."""
    from settlecheck.analysis.catalogue import BEAM_END, EMBANKMENT, LINE_SURVEY, NO_MODEL, TWIST

    if e is None:
        return ""
    if e.lateral:
        return '  [not evaluated: needs the spatial model, [analysis] model = "spatial"]'
    if e.evaluation == NO_MODEL:
        return f"  [not evaluated: needs {e.unmodelled}]"
    if e.evaluation == TWIST and e.needs_spatial:
        return '  [static check on the deformed and irregular track of the spatial model, [analysis] model = "spatial"]'
    if e.evaluation == TWIST:
        return "  [static check: cross level of the support settlements and tilts over the base length]"
    return {
        BEAM_END: "  [static check: settlement pattern + ZK live load on the girders' EI]",
        LINE_SURVEY: "  [checked by settlecheck monitor on surveyed settlements; not evaluated by a study]",
        EMBANKMENT: "  [static check of the embankment-abutment transition: [track.embankment] settlement]",
    }.get(e.evaluation, "")


def _echo_rule(r, ov, rec, show_verification: bool) -> None:
    """Print one rule of ``rules show``: limit in force (``ov`` an override or None), evidence, verification."""
    from settlecheck.analysis.catalogue import CATALOGUE
    from settlecheck.results import NOT_ON_A_RECORD, practice_text

    flag = _rule_flag(CATALOGUE.get(r.index))
    click.echo(f"{r.id}: {r.title}{flag}")
    unit = "" if r.unit == "1" else f" {r.unit}"  # a dimensionless limit is printed without "1"
    limit = f"{r.limit:g}{unit}" if ov is None else f"{ov:g}{unit} (override; rule file {r.limit:g}{unit})"
    click.echo(f"    limit {r.comparison} {limit}; index {r.index}; {r.definition}")
    if r.limit_constant is not None:
        click.echo(f"    limit as the code writes it: H {r.comparison} {r.limit_form} (the index is H over it)")
    if r.disputed:
        click.echo(f"    sources disagree: {r.disputed}")
    unverified = "" if r.normative or rec is not None else " (not normative: unverified)"
    click.echo(f"    clause: {r.clause}; evidence {r.evidence}{unverified}")
    if show_verification:
        click.echo(f"    verification: {_record_line(rec)}")
    if r.speed_range_kmh or r.track_type != "any":
        rng = r.speed_range_kmh
        speeds = "all" if not rng else f"{rng[0]:g}-{rng[1]:g}"
        click.echo(f"    applies to: speeds {speeds} km/h, track {r.track_type}")
    if r.limit_known_kmh:
        click.echo(
            f"    limit known for {r.limit_known_kmh[0]:g}-{r.limit_known_kmh[1]:g} km/h only (else not evaluated)"
        )
    if r.index not in NOT_ON_A_RECORD:
        click.echo(f"    practice: {practice_text(r)}")
    if r.grade:
        accept = " (the code's acceptance grade)" if r.acceptance_grade else ""
        click.echo(f"    grade {r.grade!r} of {r.classification}{accept}")
    if r.notes:
        click.echo(f"    notes: {r.notes}")


@main.command()
@click.argument("project", type=click.Path())
@click.option("-o", "--output", "outdir", type=click.Path(), default=None, help=OUTPUT_HELP)
def excitation(project, outdir):
    """Rail deformation from the pier settlement, deformation length, excitation frequency, irregularity."""
    from settlecheck.analysis.context import build_context
    from settlecheck.report.files import write_excitation
    from settlecheck.units import to_mm

    outdir = _output_dir(project, outdir)
    rp = _load(project)
    _check_outputs(project, "excitation", outdir)
    out = Path(outdir)
    data = write_excitation(build_context(rp), out)
    click.echo(f"threshold |z_r| >= {to_mm(rp.project.analysis.deformation_threshold):g} mm")
    speeds = sorted({k for ln in data["lines"] for r in ln["deformation"] for k in r["frequency_hz"]}, key=float)
    click.echo(
        f"{'line':>8s} {'d [mm]':>7s} {'peak [mm]':>9s} {'L [m]':>7s} "
        + " ".join(f"{'f@' + s:>9s}" for s in speeds)
        + "   (f in Hz, speeds in km/h)"
    )
    for ln in data["lines"]:
        for r in ln["deformation"]:
            fs = " ".join(f"{r['frequency_hz'][s]:9.3f}" if r["frequency_hz"][s] else f"{'-':>9s}" for s in speeds)
            click.echo(f"{ln['line']:>8s} {r['settlement_mm']:7.1f} {r['peak_mm']:9.3f} {r['length_m']:7.2f} {fs}")
    for irr in data["irregularity"]:
        click.echo(
            f"irregularity realization {irr['realization']}: sample RMS {irr['sample_rms_mm']:.3f} mm, "
            f"target RMS {irr['target_rms_mm']:.3f} mm over the band"
        )
    click.echo(f"wrote {out}/excitation.json and CSV/SVG files")


_SIMULATE_OPTIONS = {
    "speed_kmh": "--speed",
    "settlement_mm": "--settlement",
    "realization": "--realization",
    "line": "--line",
}


@main.command()
@click.argument("project", type=click.Path())
@click.option("--train", required=True, help="fleet label, e.g. CRH2C")
@click.option("--speed", "speed_kmh", type=float, required=True, help="speed [km/h]")
@click.option("--settlement", "settlement_mm", type=float, default=0.0, show_default=True, help="[mm]")
@click.option("--realization", type=int, default=0, show_default=True, help="-1 for a smooth track")
@click.option("--line", "line_name", default=None, help="line name (default: the first line)")
@click.option("-o", "--output", "outdir", type=click.Path(), default=None, help=OUTPUT_HELP)
def simulate(project, train, speed_kmh, settlement_mm, realization, line_name, outdir):
    """Simulate one train at one speed over a line and write its time histories."""
    from settlecheck import api
    from settlecheck.analysis.preflight import preflight
    from settlecheck.errors import InputError
    from settlecheck.report.files import write_simulation
    from settlecheck.units import to_g, to_kn

    outdir = _output_dir(project, outdir)
    rp = _load(project)
    _step_note(preflight(rp, force=True))  # data files, profile coverage, numerics; one run: no study-size limit
    _check_outputs(project, "simulate", outdir)
    figure = _FigureProcess.start()  # matplotlib loads on the other core while the kernel loads and runs
    try:
        case = api.simulation_case(rp, train, speed_kmh, settlement_mm, realization, line_name)
    except InputError as exc:  # name the command-line option instead of the API argument
        raise InputError("<command line>", _SIMULATE_OPTIONS.get(exc.key, exc.key), exc.message) from None
    res = api.simulate(rp, train, speed_kmh, settlement_mm, realization, case.line)
    svg = figure.render(res, case.label)  # drawn there while the NPZ and CSV are written here
    zone = api.evaluation_zone_of(rp, case.line)
    paths = write_simulation(res, case, Path(outdir), svg=svg)
    s = api.indices(rp, res, case.line)
    click.echo(f"case: {case.label}")
    click.echo(f"evaluation zone: {zone[0]:.1f} .. {zone[1]:.1f} m")
    click.echo(
        f"car-body vertical acceleration, over bogie: {s['carbody_acc_bogie_m_s2']:.4f} m/s^2 "
        f"({to_g(s['carbody_acc_bogie_m_s2']):.4f} g)"
    )
    click.echo(
        f"car-body vertical acceleration, centre:     {s['carbody_acc_centre_m_s2']:.4f} m/s^2 "
        f"({to_g(s['carbody_acc_centre_m_s2']):.4f} g)"
    )
    click.echo(f"wheel unloading rate:                       {s['wheel_unloading_rate']:.4f}")
    click.echo(
        f"max wheel-rail force:                       {s['wheel_force_max_kN']:.2f} kN "
        f"(P0 = {to_kn(res.static_load[0]):.2f} kN)"
    )
    click.echo(f"deck (girder mid-span) acceleration:        {s['deck_acc_m_s2']:.4f} m/s^2")
    click.echo(f"girder mid-span displacement:               {s['girder_disp_mm']:.3f} mm")
    click.echo(f"rail displacement under wheel 1:            {s['rail_disp_mm']:.3f} mm")
    if "derailment_coefficient" in s:  # the spatial model
        click.echo(f"derailment coefficient Y/Q:                 {s['derailment_coefficient']:.4f}")
        click.echo(f"wheelset lateral force:                     {s['wheelset_lateral_force_kN']:.2f} kN")
        click.echo(
            f"car-body lateral acceleration, over bogie at CG height (yaw, no roll): "
            f"{s['carbody_lat_acc_bogie_m_s2']:.4f} m/s^2 ({to_g(s['carbody_lat_acc_bogie_m_s2']):.4f} g)"
        )
    click.echo(f"wrote {paths[0].with_suffix('')}.csv, .npz, .svg")


@main.command()
@click.option("--quick", is_flag=True, help="fewer repetitions")
def bench(quick):
    """Benchmark of the coupled model (8 cars, 10 x 32 m, 350 km/h, 5 s, dt = 1e-4 s)."""
    from settlecheck.bench import run_benchmark

    run_benchmark(repeats=1 if quick else 3, echo=click.echo)


class _FigureProcess:
    """The time-history figure of ``simulate`` drawn in a forked process (docs/performance.md, 'Start-up').

    Started before the simulation, the child imports matplotlib and the figure code (about 0.4 s of CPU) on the
    other core while this process loads the compiled kernel and runs it; it then draws the figure from the
    result (pickled through a pipe) while this process writes the NPZ and CSV files. The figure is the one
    :func:`settlecheck.report.figures.time_histories` draws here (same code, same matplotlib state); where
    the platform cannot fork, or the child fails to start, it is drawn here, with matplotlib imported in a
    background thread while the kernel runs. A failure in the child is raised here with its traceback."""

    def __init__(self, conn=None, proc=None, thread=None):
        self._conn, self._proc, self._thread = conn, proc, thread

    @classmethod
    def start(cls) -> _FigureProcess:
        import multiprocessing

        if "fork" not in multiprocessing.get_all_start_methods():
            return cls(thread=_preload("settlecheck.report.figures"))
        ctx = multiprocessing.get_context("fork")
        try:
            conn, child = ctx.Pipe()
            proc = ctx.Process(target=_figure_child, args=(child,), name="settlecheck figure", daemon=True)
            proc.start()
        except OSError:  # no process to spare: draw it here
            return cls(thread=_preload("settlecheck.report.figures"))
        child.close()
        return cls(conn=conn, proc=proc)

    def render(self, res, label: str):
        """Hand the result to the child (returns at once); returns a function that gives the SVG text."""
        if self._conn is None:
            from settlecheck.report import figures

            self._thread.join()
            return lambda: figures.time_histories(res, label)
        self._conn.send((res, label))
        return self._result

    def _result(self) -> str:
        try:
            ok, payload = self._conn.recv()
        except EOFError:
            raise RuntimeError(f"the figure process ended without a figure (exit code {self._proc.exitcode})") from None
        finally:
            self._proc.join()
        if not ok:
            raise RuntimeError(f"drawing the time-history figure failed in its process:\n{payload}")
        return payload


def _figure_child(conn) -> None:
    """The figure process of :class:`_FigureProcess`: import, receive (result, label), send the SVG text."""
    import traceback

    try:
        from settlecheck.report import figures

        res, label = conn.recv()
        conn.send((True, figures.time_histories(res, label)))
    except EOFError:  # the command stopped before its simulation ended
        pass
    except BaseException:  # noqa: BLE001 - sent to the parent, which raises it
        conn.send((False, traceback.format_exc()))
    finally:
        conn.close()


def _preload(module: str):
    """Import ``module`` in a background thread (joined before use): the kernel runs without the GIL, so a
    slow import overlaps it; an import error surfaces where the module is imported again."""
    import importlib
    import threading

    def load():
        try:
            importlib.import_module(module)
        except Exception:  # noqa: BLE001 - raised again, with its traceback, at the real import
            pass

    thread = threading.Thread(target=load, name=f"preload {module}", daemon=True)
    thread.start()
    return thread


def _step_note(size) -> None:
    """Say on stdout when a project without ``dt_s`` runs below the default step (and why)."""
    if size.time_step is not None and size.time_step.note:
        click.echo(size.time_step.note)


def _finite_option(ctx, param, value):
    """click's FloatRange lets nan and inf through; an option value must be a finite number."""
    import math

    if value is not None and not math.isfinite(value):
        raise click.BadParameter(f"{value!r} is not a finite number", ctx=ctx, param=param)
    return value


def _study_options(f):
    f = click.option(
        "--jobs", type=int, default=None, help="worker processes (default: [compute] jobs, 0 = all cores)"
    )(f)
    f = click.option("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786")(f)
    f = click.option(
        "--connect-timeout",
        type=click.FloatRange(min=0, min_open=True),
        default=None,
        callback=_finite_option,
        help="[s] to connect to the Dask scheduler (default: [compute] connect_timeout_s, 10 s)",
    )(f)
    f = click.option("--force", is_flag=True, help="accept a study above the size limits (memory, number of runs)")(f)
    f = click.option("--no-cache", is_flag=True, help="recompute everything, do not read or write the cache")(f)
    f = click.option(
        "--method", type=click.Choice(["superposition", "brute-force"]), default=None, help="override [analysis] method"
    )(f)
    return f


MAX_JOBS = 1024
"""Largest accepted ``--jobs`` [-] (worker processes of this machine)."""


def _check_jobs(jobs: int | None) -> None:
    """``--jobs`` must be 0 (all cores) .. :data:`MAX_JOBS`."""
    from settlecheck.errors import InputError

    if jobs is not None and not 0 <= jobs <= MAX_JOBS:
        shown = str(jobs) if len(str(jobs)) <= 20 else f"{str(jobs)[:12]}... ({len(str(jobs))} digits)"
        raise InputError(
            "<command line>", "--jobs", f"value {shown} out of range; allowed: 0 (all cores) .. {MAX_JOBS}"
        )


LONG_STUDY_SECONDS = 600.0
"""Estimated CPU time [s] above which a study's run time is announced."""


def _run_study(rp, jobs, scheduler, no_cache, method, force=False, connect_timeout=None):
    from settlecheck import api
    from settlecheck.analysis.execution import scheduler_session
    from settlecheck.analysis.preflight import preflight
    from settlecheck.errors import InputError

    _check_jobs(jobs)
    size = preflight(rp, method=method, force=force)  # before connecting to a scheduler
    _step_note(size)
    _print_notes(rp)
    if size.cpu_seconds > LONG_STUDY_SECONDS:
        click.echo(f"note: the study needs an estimated {_duration(size.cpu_seconds)} of CPU time", err=True)
    try:
        with scheduler_session(rp, scheduler, connect_timeout) as client:
            return api.run_study(rp, jobs=jobs, scheduler=client, use_cache=not no_cache, method=method, force=force)
    except InputError as exc:
        if exc.file != "<arguments>":
            raise
        raise InputError("<command line>", f"--{exc.key}", exc.message) from None


def _held_governs(res) -> str | None:
    """The held-deformation failure that governs the admissible settlement of 0 (None: none governs)."""
    from settlecheck.report.deformation_text import held_governs

    return held_governs(res)


def _print_governing(res):
    """The admissible settlement and the check that governs it (as on page 1 of the report), then the dynamic
    threshold beside it."""
    vd = res.get("verdict") or {}
    if "admissible_settlement_mm" in vd:
        if vd["admissible_settlement_mm"] is None:
            click.echo(
                "admissible settlement: not bounded within the settlement range "
                "(no static limit, no dynamic rule reached)"
            )
        elif _held_governs(res):
            click.echo(f"admissible settlement: none - {_held_governs(res)}")
        else:
            click.echo(
                f"admissible settlement: {vd['admissible_settlement_mm']:.2f} mm, governed by the {vd['governed_by']} "
                f"check {vd['governing_rule']} (girder line {vd['governing_girder']})"
            )
        st = vd.get("static") or {}
        if st.get("critical_settlement_mm") is not None:
            click.echo(
                f"static settlement limit: {st['critical_settlement_mm']:.2f} mm  "
                f"({st['rule_id']}, girder {st['girder']})"
            )
    g = res["governing"]
    if g["status"] == "reached":
        click.echo(
            f"dynamic threshold: {g['critical_settlement_mm']:.2f} mm  ({g['train']}, "
            f"{g['speed_kmh']:g} km/h, girder {g['girder']}, {g['rule_id']}, realization {g['realization']})"
        )
    elif g["status"] == "not-reached":
        click.echo("dynamic threshold: not reached within the settlement range (no dynamic rule fails)")
    else:
        click.echo(
            f"dynamic threshold: 0 mm - fails without settlement ({g['train']}, {g['speed_kmh']:g} km/h, "
            f"girder {g['girder']}, {g['rule_id']})"
        )


def _print_deformation(res):
    """The critical value of each deformation component and of the interaction, with rule and case, and the held
    design deformation (as on page 1 of the report)."""
    from settlecheck.report.deformation_text import deformation_lines

    for text in deformation_lines(res):
        click.echo(text)


def _print_deformation_gate(res):
    """Rows of the check table: the held design value of each deformation component against its critical one."""
    from settlecheck.report.junit import deformation_gate

    for g in deformation_gate(res):
        crit = 0.0 if g["critical"] is None else g["critical"]
        util = g["held"] / crit if crit else float("inf")
        what = f"held {g['search']}"
        click.echo(
            f"{what:>10s} {'':5s} {g['girder']:>7s} {g['rule_id'] or '-':>26s} {g['held']:9.4f} "
            f"{crit:9.4g} {g['unit']:>5s} {util:6.3f}  {g['status'].upper()}"
        )


def _print_verdict(res):
    """The verdict with its qualifier and every note of page 1 (what is missing for a compliance verdict, validity)."""
    vd = res.get("verdict") or {}
    if not vd:
        return
    click.echo(f"verdict: {vd['statement']}")
    for n in vd.get("notes", []):
        label = "not a compliance verdict" if n["blocks_compliance"] else "note"
        click.echo(f"  {'embankment' if n['kind'].startswith('embankment') else label}: {n['text']}")


def _print_margins(res):
    """The design settlement with the margin factors lambda* = critical / design of the admissible settlement,
    the static limit and the dynamic threshold (the three of Table "summary" on page 1)."""
    dc = res["design_check"]
    d = dc["design_settlement_mm"]
    vd = res.get("verdict") or {}
    parts = []
    adm = vd.get("admissible_settlement_mm")
    if d and adm is not None:
        parts.append(f"margin factor lambda* = admissible / design = {adm / d:.2f}")
    st = (vd.get("static") or {}).get("margin_factor")
    dy = (vd.get("dynamic") or {}).get("margin_factor", dc["margin_factor"])
    side = [f"{k} {v:.2f}" for k, v in (("static", st), ("dynamic", dy)) if v]
    if side:
        parts.append("(" + ", ".join(side) + ")")
    click.echo(f"design settlement {d:.2f} mm" + (", " + " ".join(parts) if parts else ""))
    source = dc.get("design_settlement_source")
    if source and source != "project.design_settlement_mm":
        click.echo(f"design settlement = {source}")


@main.command("run")
@click.argument("project", type=click.Path())
@click.option("-o", "--output", "outdir", type=click.Path(), default=None, help=OUTPUT_HELP)
@_study_options
def run_cmd(project, outdir, jobs, scheduler, connect_timeout, force, no_cache, method):
    """Run the sweep: every critical settlement and the governing threshold -> results.json."""
    from settlecheck import api

    outdir = _output_dir(project, outdir)
    rp = _load(project)
    _check_outputs(project, "run", outdir)
    study = _run_study(rp, jobs, scheduler, no_cache, method, force, connect_timeout)
    path = api.write_results(study, outdir)
    res = study.to_json()
    _print_governing(res)
    _print_table(res)
    _print_verdict(res)
    click.echo(f"wrote {path}")


REPRODUCE_SHOWN = 100
"""Differences printed by ``settlecheck reproduce`` (all of them go to ``-o DIR/reproduction.json``)."""


@main.command()
@click.argument("results", type=click.Path())
@click.option("-o", "--output", "outdir", type=click.Path(), default=None, help="write the new results.json here")
@click.option("--jobs", type=int, default=None, help="worker processes (default: [compute] jobs, 0 = all cores)")
def reproduce(results, outdir, jobs):
    """Re-run an archived results.json against this installation: exit 0 if every value is identical, 1 if not."""
    from settlecheck import api
    from settlecheck.report.files import write_json
    from settlecheck.report.outputs import check_output_paths

    if outdir is not None:
        check_output_paths(outdir)

    def run(project_path):
        rp = _load(project_path)
        click.echo(f"{results}: project {project_path} (SHA-256 as archived); re-running without the result cache")
        return _run_study(rp, jobs, None, True, api.archived_method(results), force=True)

    rep = api.reproduce(results, run)
    for c in rep.input_changes:
        now = "missing" if c.current_sha256 is None else f"{c.current_sha256[:16]}…"
        click.echo(f"input changed since the archive: {c.role} {c.name} ({c.path}): {c.archived_sha256[:16]}… -> {now}")
    for key, a, b in rep.environment_changes:
        click.echo(f"environment changed: {key}: archived {a}, now {b}")
    if outdir is not None:
        write_json(rep.current, Path(outdir) / "results.json")
        diffs = [{"path": d.path, "archived": d.archived, "current": d.current} for d in rep.differences]
        summary = {"archive": str(results), "compared": rep.compared, "identical": rep.identical, "differences": diffs}
        write_json(summary, Path(outdir) / "reproduction.json")
        click.echo(f"wrote {Path(outdir) / 'results.json'} and {Path(outdir) / 'reproduction.json'}")
    if rep.identical:
        click.echo(f"identical: all {rep.compared} values of the archive are reproduced exactly")
        return
    click.echo(f"DIFFERENT: {len(rep.differences)} of {rep.compared} values differ (JSON path: archived, now)")
    for d in rep.differences[:REPRODUCE_SHOWN]:
        click.echo(f"  {d.path}: {d.archived!r}, {d.current!r}")
    if len(rep.differences) > REPRODUCE_SHOWN:
        more = f"; all in {Path(outdir) / 'reproduction.json'}" if outdir else "; give -o DIR to write them all"
        click.echo(f"  ... and {len(rep.differences) - REPRODUCE_SHOWN} more{more}")
    sys.exit(EXIT_RULE_FAILS)


def _cell(c: dict | None) -> str:
    if c is None:
        return "n/a"
    if c["status"] == "reached":
        return f"{c['critical_settlement_mm']:.2f}"
    return "-" if c["status"] == "not-reached" else "fails at 0"


def _print_table(res):
    """The characteristic critical settlements of results.json as a train x girder x speed table."""
    rows = res["characteristic"]
    if not rows:
        return
    rules = sorted({c["rule_id"] for c in rows})
    by_key = {(c["train"], c["girder"], c["speed_kmh"], c["rule_id"]): c for c in rows}
    click.echo(f"critical settlement [mm] ({rows[0]['realization']}; '-' = not reached within the range):")
    click.echo(f"{'train':>10s} {'girder':>7s} {'km/h':>6s} " + " ".join(f"{r[-14:]:>15s}" for r in rules))
    for k in sorted({(c["train"], c["girder"], c["speed_kmh"]) for c in rows}):
        vals = [_cell(by_key.get((*k, r))) for r in rules]
        click.echo(f"{k[0]:>10s} {k[1]:>7s} {k[2]:6g} " + " ".join(f"{v:>15s}" for v in vals))


@main.group("cache")
def cache_group():
    """Manage the result cache."""


@cache_group.command("clear")
@click.argument("project", type=click.Path())
def cache_clear(project):
    """Remove the cached results of a project."""
    from settlecheck.analysis.cache import ResultCache
    from settlecheck.study import cache_dir_of

    rp = _load(project)
    cache = ResultCache(cache_dir_of(rp), owner=rp.file)
    removed, kept = cache.clear()
    shared = f"; kept {kept} used by other projects" if kept else ""
    click.echo(f"removed {removed} cached result(s) of {project} from {cache.dir}{shared}")


@main.command()
@click.argument("project", type=click.Path())
@click.option("-o", "--output", "outdir", type=click.Path(), default=None, help=OUTPUT_HELP)
@click.option("--pdf/--no-pdf", default=None, help="write report.pdf (default: [report] pdf)")
@_study_options
def report(project, outdir, pdf, jobs, scheduler, connect_timeout, force, no_cache, method):
    """Run the study (or reuse the cache) and write report.html, report.pdf and results.json."""
    from settlecheck import api

    outdir = _output_dir(project, outdir)
    rp = _load(project)
    _check_outputs(project, "report", outdir)
    study = _run_study(rp, jobs, scheduler, no_cache, method, force, connect_timeout)
    written = api.write_report(study, outdir, pdf=pdf)
    res = study.to_json()
    _print_governing(res)
    _print_transition(res.get("transition"), res["design_check"]["design_settlement_mm"])
    _print_deformation(res)
    _print_verdict(res)
    click.echo(f"wrote {written.html} and {written.results}")
    if written.pdf_note:
        click.echo(written.pdf_note, err=True)
    elif written.pdf is not None:
        click.echo(f"wrote {written.pdf}")


@main.command()
@click.argument("project", type=click.Path())
@click.option("--junit", "junit_path", type=click.Path(), default=None, help="write JUnit XML here")
@click.option("--json", "json_path", type=click.Path(), default=None, help="write results.json here")
@_study_options
def check(project, junit_path, json_path, jobs, scheduler, connect_timeout, force, no_cache, method):
    """CI gate: exit 0 if every rule passes at the design settlement (and the threshold meets the target),
    1 if any fails, 2 for usage or project-file errors, 3 for internal or numerical errors."""
    from settlecheck import api
    from settlecheck.errors import EXIT_PASS, EXIT_RULE_FAILS
    from settlecheck.report.files import write_junit, write_results_json

    rp = _load(project)
    api.require_check_inputs(rp)
    _check_outputs(project, "check", files={"--junit": junit_path, "--json": json_path})
    study = _run_study(rp, jobs, scheduler, no_cache, method, force, connect_timeout)
    verdict = api.check(study)
    res = study.to_json()
    dc = res["design_check"]
    if json_path:
        write_results_json(study, Path(json_path))
    if junit_path:
        write_junit(study, Path(junit_path))
    click.echo(f"{res['project']['name']}")
    _print_governing(res)
    _print_deformation(res)
    if dc["design_settlement_mm"] is not None:
        _print_margins(res)
        if (res.get("transition") or {}).get("embankment"):
            click.echo(
                f"pier rules at the pier's design settlement {dc['design_settlement_mm']:.2f} mm, without the "
                "embankment settlement:"
            )
        click.echo(
            f"{'train':>10s} {'km/h':>5s} {'girder':>7s} {'rule':>26s} {'value':>9s} {'limit':>9s} {'unit':>5s} "
            f"{'util':>6s}  status"
        )
        for o in dc["outcomes"]:
            val = "" if o["value"] is None else f"{o['value']:9.4f}"
            util = "" if o["utilisation"] is None else f"{o['utilisation']:6.3f}"
            click.echo(
                f"{o['train']:>10s} {o['speed_kmh']:5g} {o['girder']:>7s} {o['rule_id']:>26s} {val:>9s} "
                f"{o['limit']:9.4g} {_unit(o.get('unit', '')):>5s} {util:>6s}  {o['status'].upper()}"
            )
        for s in res["static_checks"]:
            if "status" in s:
                click.echo(
                    f"{'static':>10s} {'':5s} {s['girder']:>7s} {s['rule_id']:>26s} {s['value']:9.4f} "
                    f"{s['limit']:9.4g} {_unit(s.get('unit', '')):>5s} {s['utilisation']:6.3f}  {s['status'].upper()}"
                )
        _print_deformation_gate(res)
    _print_transition(res.get("transition"), dc["design_settlement_mm"])
    if dc["target_threshold_mm"] is not None:
        click.echo(f"target threshold {dc['target_threshold_mm']:.2f} mm: {'PASS' if dc['target_pass'] else 'FAIL'}")
    for v in res["validity"]:
        if v["fails"]:
            click.echo(f"FAIL: {v['case']}: {v['detail']}")
    _print_verdict(res)
    statement = (res.get("verdict") or {}).get("statement") or ("PASS" if verdict.passed else "FAIL")
    if (res.get("transition") or {}).get("design_failures"):
        piers = (res.get("verdict") or {}).get("pier_status")
        statement += " — the embankment at the abutments" + (f" (the piers {piers} on their own)" if piers else "")
    click.echo("RESULT: " + statement)
    sys.exit(EXIT_PASS if verdict.passed else EXIT_RULE_FAILS)


def _monitor_output(line: str, outdir: str | None, out_deprecated: str | None) -> str:
    """The monitor's output folder: -o/--output, or the deprecated --out (with a note), else out/ beside the line
    file."""
    from settlecheck.errors import InputError

    if out_deprecated is not None:
        if outdir is not None:
            raise InputError("<command line>", "--out", "give -o/--output only (--out is its deprecated alias)")
        click.echo("note: --out is deprecated; use -o/--output", err=True)
        outdir = out_deprecated
    return _output_dir(line, outdir)


@main.command()
@click.argument("line", type=click.Path())
@click.option(
    "--surveys", "surveys_path", type=click.Path(), default=None, help="survey table (default: [line] surveys_csv)"
)
@click.option("--survey", default=None, help="gate survey, by label or date (default: the latest)")
@click.option(
    "-o",
    "--output",
    "outdir",
    type=click.Path(),
    default=None,
    help="output folder [default: out/ beside the line file]",
)
@click.option("--out", "out_deprecated", type=click.Path(), default=None, hidden=True, help="deprecated: -o/--output")
@click.option(
    "--junit", "junit_path", type=click.Path(), default=None, help="write JUnit XML here (one case per location)"
)
@click.option("--pdf/--no-pdf", default=True, show_default=True, help="write monitor.pdf beside monitor.html")
@click.option("--jobs", type=int, default=None, help="worker processes (default: [compute] jobs, 0 = all cores)")
@click.option("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786")
@click.option("--no-cache", is_flag=True, help="recompute everything, do not read or write the cache")
def monitor(line, surveys_path, survey, outdir, out_deprecated, junit_path, pdf, jobs, scheduler, no_cache):
    """Monitoring gate of a line: static and dynamic screening of every survey, verification, forecasts and speed
    restrictions -> results.json, monitor.html/.pdf; exit 0 if every location passes in the gate survey, 1 if one
    fails, 2 for bad input, 130 interrupted (finished runs stay in the cache)."""
    from settlecheck import api
    from settlecheck.errors import EXIT_PASS, EXIT_RULE_FAILS

    outdir = _monitor_output(line, outdir, out_deprecated)
    _check_jobs(jobs)
    _check_outputs(line, "monitor", outdir, {"--junit": junit_path}, "-o/--output", extra=(surveys_path,))
    result = api.run_monitoring(
        line, surveys_path, survey=survey, jobs=jobs, scheduler=scheduler, use_cache=not no_cache, progress=None
    )
    written = api.write_monitoring(result, outdir, pdf=pdf, junit=junit_path)
    js = result.to_json()
    click.echo(f"{js['line']}{' (SYNTHETIC data)' if js['synthetic'] and 'SYNTHETIC' not in js['line'] else ''}")
    click.echo(f"gate survey {js['gate_survey']}: {len(result.verdicts)} locations, {len(result.failing)} failing")
    err = js["screening_error"]
    if err["max_abs_relative_error"] is not None:
        click.echo(
            f"dynamic screening verified by full runs at {err['verified_cases']} case(s): largest relative error "
            f"{err['max_abs_relative_error']:.2e}"
        )
    for v in result.failing[:50]:
        click.echo(f"FAIL {v.pier} @ {v.chainage:.1f} m: {'; '.join(v.failures)}")
    if len(result.failing) > 50:
        click.echo(f"... and {len(result.failing) - 50} more (results.json)")
    for r in js["speed_restrictions"]:
        what = {"restricted": f"restrict to {r['restricted_speed_kmh']:g} km/h", "static": "static limit: repair"}
        click.echo(
            f"speed restriction {r['pier']} {r['train']} (operating {r['operating_speed_kmh']:g} km/h): "
            + what.get(r["status"], "no speed >= the search minimum passes")
        )
    for p in (written.results, written.html, written.pdf, written.junit):
        if p is not None:
            click.echo(f"wrote {p}")
    if written.pdf_note:
        click.echo(written.pdf_note, err=True)
    click.echo("RESULT: " + ("PASS" if result.passed else "FAIL"))
    sys.exit(EXIT_PASS if result.passed else EXIT_RULE_FAILS)
