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
