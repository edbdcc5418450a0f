"""The JIT policy's no-alias variant: the flag reaches LLVM, results are unchanged, and it falls back safely."""

from __future__ import annotations

import numba
import numpy as np
import pytest

import settlecheck._kernels as kernels


def _axpy(a, x, y, out):
    for i in range(x.shape[0]):
        out[i] = a * x[i] + y[i]


def test_noalias_kernel_equals_plain_kernel_and_marks_arguments():
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=37), rng.normal(size=37)
    out_plain, out_noalias = np.zeros(37), np.zeros(37)
    plain = numba.njit(**kernels.JIT_OPTIONS)(_axpy)  # uncached, so that its code can be inspected
    fast = kernels.jit_noalias(_axpy, cache=False)
    plain(1.5, x, y, out_plain)
    fast(1.5, x, y, out_noalias)
    np.testing.assert_array_equal(out_plain, out_noalias)
    if not kernels.NOALIAS:
        pytest.skip("this numba has no noalias flag: jit_noalias is plain jit")
    ir = next(iter(fast.inspect_llvm().values()))
    plain_ir = next(iter(plain.inspect_llvm().values()))
    define = next(line for line in ir.splitlines() if line.startswith("define") and "_axpy" in line)
    assert "noalias" in define.split("retptr", 1)[1]  # the arguments, not only the return pointer
    plain_define = next(line for line in plain_ir.splitlines() if line.startswith("define") and "_axpy" in line)
    assert "noalias" not in plain_define.split("excinfo", 1)[1]


def test_noalias_falls_back_to_plain_jit_without_the_flag(monkeypatch):
    from numba.core import compiler
    from numba.core.registry import CPUDispatcher

    options = {k: v for k, v in compiler.Flags.options.items() if k != "noalias"}
    monkeypatch.setattr(compiler.Flags, "options", options)
    assert kernels._noalias_dispatcher() is None
    monkeypatch.setattr(kernels, "_NOALIAS_DISPATCHER", None)
    disp = kernels.jit_noalias(_axpy)
    assert type(disp) is CPUDispatcher
    out = np.zeros(3)
    disp(2.0, np.ones(3), np.ones(3), out)
    np.testing.assert_array_equal(out, 3.0)


def test_every_cached_kernel_carries_the_stamp_of_all_kernel_sources():
    """A driver's cached code holds the stages of the other kernel modules, which numba's per-file stamp does not
    see: every kernel is stamped with the digest of all of them, and the digest changes with any of them."""
    import importlib
    import pkgutil

    stamped = 0
    for info in pkgutil.iter_modules(kernels.__path__):
        mod = importlib.import_module(f"settlecheck._kernels.{info.name}")
        for obj in vars(mod).values():
            cache_file = getattr(getattr(obj, "_cache", None), "_cache_file", None)
            if isinstance(obj, numba.core.dispatcher.Dispatcher) and cache_file is not None:
                assert cache_file._source_stamp == kernels.SOURCES_STAMP, obj
                assert kernels._LEAN_CACHE is None or type(obj._cache) is kernels._LEAN_CACHE, obj
                stamped += 1
    assert stamped > 30  # every stage of every kernel module
    assert kernels._sources_stamp() == kernels.SOURCES_STAMP  # deterministic


def test_the_sources_stamp_changes_with_any_kernel_source(tmp_path, monkeypatch):
    import shutil
    from pathlib import Path

    here = Path(kernels.__file__).parent
    fake = tmp_path / "settlecheck"
    shutil.copytree(here, fake / "_kernels", ignore=shutil.ignore_patterns("__pycache__"))
    (fake / "model").mkdir()
    shutil.copy(here.parent / "model" / "kernel_records.py", fake / "model" / "kernel_records.py")
    monkeypatch.setattr(kernels, "__file__", str(fake / "_kernels" / "__init__.py"))
    before = kernels._sources_stamp()
    assert before == kernels.SOURCES_STAMP
    record = fake / "_kernels" / "record.py"
    record.write_text(record.read_text() + "\n# an edit\n")
    assert kernels._sources_stamp() != before


def test_lean_cache_falls_back_to_numbas_cache_where_its_internals_differ(monkeypatch):
    from numba.core import caching

    monkeypatch.delattr(caching.Cache, "_guard_against_spurious_io_errors")
    assert kernels._lean_cache_class() is None
    monkeypatch.setattr(kernels, "_LEAN_CACHE", None)
    disp = numba.njit(cache=True)(_axpy)
    assert kernels._lean_loading(disp)._cache is disp._cache
