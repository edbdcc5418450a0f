"""Architecture counts of a settlecheck source tree, by AST (issue #25; docs/architecture.md, "Counts").

Usage: ``python scripts/architecture_counts.py [ROOT] [--list]``, ROOT the repository (default: this one). It reads
the files only (nothing is imported or executed), so it also counts an old checkout, e.g.
``git archive 371fc10 | tar -x -C /tmp/before && python scripts/architecture_counts.py /tmp/before``.

Printed, one ``name: value`` per line:

* ``kernel_integer_lookups``: subscripts by an integer constant of a function's own parameter in ``_kernels/``
  (``girders[0]``: a kernel input read by position; arrays indexed by a constant count too);
* ``longest_function``: the longest function of the package (lines from ``def`` to its last line) and its name;
* ``kernel_max_arity``: the largest number of parameters of a function in ``_kernels/``, and its name;
* ``index_key_places``: the modules that write an index key (an ``index`` of a rule file in ``rules/``) as a string
  constant;
* ``report_string_key_lookups``: ``x["key"]`` and ``x.get("key")`` in ``report/``;
* ``private_cross_module_imports``: imports of an underscore name from another settlecheck module, and
  ``module._name`` accesses of an imported settlecheck module;
* ``bare_unit_factor_candidates``: numeric literals that are common unit factors (3.6, 1e3, 1e-3, 1e6, 1e-6, 9.81)
  as an operand of ``*`` or ``/`` outside ``units.py`` (candidates: a tolerance or a physics constant may match).
"""

from __future__ import annotations

import argparse
import ast
import tomllib
from pathlib import Path

UNIT_FACTORS = {3.6, 1e3, 1e-3, 1e6, 1e-6, 9.81}


def functions(tree: ast.AST):
    """Every function definition of a module."""
    return [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]


def params(fn) -> list[str]:
    a = fn.args
    names = [p.arg for p in a.posonlyargs + a.args + a.kwonlyargs]
    return names + [p.arg for p in (a.vararg, a.kwarg) if p is not None]


def integer_lookups(tree: ast.AST) -> list[str]:
    """``p[k]`` with ``p`` a parameter of the enclosing function and ``k`` an integer constant."""
    out = []
    for fn in functions(tree):
        own = set(params(fn))
        for n in ast.walk(fn):
            if (
                isinstance(n, ast.Subscript)
                and isinstance(n.value, ast.Name)
                and n.value.id in own
                and isinstance(n.slice, ast.Constant)
                and isinstance(n.slice.value, int)
            ):
                out.append(f"{fn.name}:{n.lineno} {n.value.id}[{n.slice.value}]")
    return sorted(set(out))


def index_keys(root: Path) -> set[str]:
    """The ``index`` of every rule of the rule files of the tree."""
    keys = set()
    for p in sorted((root / "rules").glob("*.toml")):
        keys |= {r["index"] for r in tomllib.loads(p.read_text(encoding="utf-8")).get("rule", [])}
    return keys


def names_a_key(tree: ast.AST, keys: set[str]) -> bool:
    return any(isinstance(n, ast.Constant) and n.value in keys for n in ast.walk(tree))


def string_key_lookups(tree: ast.AST) -> int:
    count = 0
    for n in ast.walk(tree):
        if isinstance(n, ast.Subscript) and isinstance(n.slice, ast.Constant) and isinstance(n.slice.value, str):
            count += 1
        elif (
            isinstance(n, ast.Call)
            and isinstance(n.func, ast.Attribute)
            and n.func.attr == "get"
            and n.args
            and isinstance(n.args[0], ast.Constant)
            and isinstance(n.args[0].value, str)
        ):
            count += 1
    return count


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _is_module(root: Path, dotted: str) -> bool:
    p = root.joinpath(*dotted.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def private_imports(tree: ast.AST, module: str, root: Path) -> list[str]:
    """Underscore names taken from another settlecheck module (imported, or read as an attribute of a module)."""
    out, aliases = [], set()
    for n in ast.walk(tree):
        if isinstance(n, ast.ImportFrom) and (n.module or "").split(".")[0] == "settlecheck" and n.module != module:
            out += [f"from {n.module} import {a.name}" for a in n.names if _private(a.name)]
            aliases |= {a.asname or a.name for a in n.names if _is_module(root, f"{n.module}.{a.name}")}
        elif isinstance(n, ast.Import):
            aliases |= {a.asname or a.name for a in n.names if a.name.split(".")[0] == "settlecheck"}
    for n in ast.walk(tree):
        if (
            isinstance(n, ast.Attribute)
            and _private(n.attr)
            and isinstance(n.value, ast.Name)
            and n.value.id in aliases
        ):
            out.append(f"{n.value.id}.{n.attr}")
    return out


def unit_factor_candidates(tree: ast.AST) -> list[int]:
    lines = []
    for n in ast.walk(tree):
        if isinstance(n, ast.BinOp) and isinstance(n.op, (ast.Mult, ast.Div)):
            for side in (n.left, n.right):
                if isinstance(side, ast.Constant) and type(side.value) in (int, float) and side.value in UNIT_FACTORS:
                    lines.append(n.lineno)
    return lines


def counts(root: Path) -> dict[str, object]:
    """The counts of the tree at ``root`` (see the module docstring)."""
    pkg = root / "settlecheck"
    keys = index_keys(root)
    lookups, longest, arity, places, report_keys, private, factors = [], (0, ""), (0, ""), [], 0, [], []
    for path in sorted(pkg.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        module = ".".join(path.relative_to(root).with_suffix("").parts).removesuffix(".__init__")
        tree = ast.parse(path.read_text(encoding="utf-8"))
        in_kernels = "/_kernels/" in f"/{rel}"
        for fn in functions(tree):
            longest = max(longest, (fn.end_lineno - fn.lineno + 1, f"{rel}:{fn.name}"))
            if in_kernels:
                arity = max(arity, (len(params(fn)), f"{rel}:{fn.name}"))
        if in_kernels:
            lookups += [f"{rel}:{x}" for x in integer_lookups(tree)]
        if names_a_key(tree, keys):
            places.append(rel)
        if rel.startswith("settlecheck/report/"):
            report_keys += string_key_lookups(tree)
        private += [f"{rel}: {x}" for x in private_imports(tree, module, root)]
        if path.name != "units.py":
            factors += [f"{rel}:{line}" for line in unit_factor_candidates(tree)]
    return {
        "kernel_integer_lookups": lookups,
        "longest_function": longest,
        "kernel_max_arity": arity,
        "index_key_places": places,
        "report_string_key_lookups": report_keys,
        "private_cross_module_imports": private,
        "bare_unit_factor_candidates": factors,
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", default=str(Path(__file__).resolve().parents[1]))
    ap.add_argument("--list", action="store_true", help="also list the places counted")
    args = ap.parse_args(argv)
    for name, value in counts(Path(args.root)).items():
        if isinstance(value, list):
            print(f"{name}: {len(value)}")
            if args.list:
                print("".join(f"    {v}\n" for v in value), end="")
        elif isinstance(value, tuple):
            print(f"{name}: {value[0]} ({value[1]})")
        else:
            print(f"{name}: {value}")


if __name__ == "__main__":
    main()
