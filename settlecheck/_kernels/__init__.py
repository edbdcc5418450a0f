"""Compiled kernels (private). One JIT policy for all: :data:`JIT_OPTIONS`; every kernel function (stages and
drivers) is compiled with :func:`jit_noalias`: the policy plus the no-alias promise, cached to disk with
:data:`SOURCES_STAMP`. :data:`jit` is the policy alone, with numba's own per-file cache stamp; no kernel of the
package uses it.

Modules by concept: :mod:`~settlecheck._kernels.rail`, :mod:`~settlecheck._kernels.contact`,
:mod:`~settlecheck._kernels.contact_spatial`, :mod:`~settlecheck._kernels.girder`,
:mod:`~settlecheck._kernels.vehicle`, :mod:`~settlecheck._kernels.record`, and the two drivers
:mod:`~settlecheck._kernels.vertical` and :mod:`~settlecheck._kernels.spatial` that sequence the stages
(docs/kernels.md).

Kernels take named records of arrays and scalars (:mod:`settlecheck.model.kernel_records`), write into the
preallocated state and outputs and return status codes; they never raise, allocate results for the caller or
hold state between calls (their work arrays are allocated per call).
"""

import contextlib
import hashlib
from pathlib import Path

import numba
import numba.core.config

JIT_OPTIONS = dict(nogil=True, error_model="numpy", boundscheck=False, fastmath={"contract"})
"""The JIT policy: no GIL, numpy error model, bounds checks off, and only the ``contract`` fast-math flag (fused
multiply-add; no reassociation, so results stay deterministic)."""

jit = numba.njit(cache=True, **JIT_OPTIONS)
"""Compile a kernel with :data:`JIT_OPTIONS`."""

STATUS_OK = 0
STATUS_NON_FINITE = 1
STATUS_CONTACT_FORCE = 2
STATUS_WINDOW = 3


def _noalias_dispatcher():
    """A numba dispatcher class that compiles with the ``noalias`` flag: every pointer argument of the compiled
    function (so every array's data) is marked ``noalias`` in LLVM. It tells the vectoriser that the arrays a
    kernel stage reads and writes do not overlap, so the lanes of one row can be packed into one vector
    instruction. Built from numba internals; returns None where they are not as expected (then
    :data:`jit_noalias` is plain :data:`jit`)."""
    try:
        from numba.core import compiler, cpu
        from numba.core.registry import CPUDispatcher, CPUTarget, cpu_target

        if "noalias" not in compiler.Flags.options:
            return None

        class NoAliasOptions(cpu.CPUTargetOptions):
            def finalize(self, flags, options):
                super().finalize(flags, options)
                flags.noalias = True

        class NoAliasTarget(CPUTarget):
            options = NoAliasOptions

            @property
            def target_context(self):
                return cpu_target.target_context

            @property
            def typing_context(self):
                return cpu_target.typing_context

        class NoAliasDispatcher(CPUDispatcher):
            targetdescr = NoAliasTarget("cpu")

        return NoAliasDispatcher
    except (ImportError, AttributeError, TypeError):
        return None


_NOALIAS_DISPATCHER = _noalias_dispatcher()
NOALIAS = _NOALIAS_DISPATCHER is not None
"""Whether this numba version compiles :data:`jit_noalias` kernels with the no-alias flag."""


def _sources_stamp() -> bytes:
    """Digest of every kernel source file and of the kernel records: the cache stamp of every kernel.

    numba checks a cached function against its own file only, while a driver's cached machine code holds the
    stages it calls from the other kernel modules; with this stamp an edit of any stage recompiles them all."""
    here = Path(__file__).parent
    digest = hashlib.sha256()
    for path in sorted(here.glob("*.py")) + [here.parent / "model" / "kernel_records.py"]:
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.digest()


SOURCES_STAMP = _sources_stamp()
"""The cache stamp of every kernel (:func:`_sources_stamp`)."""


def _lean_cache_class():
    """numba's function cache, loading a cached kernel without first refreshing the target context.

    numba's ``Cache.load_overload`` refreshes the whole target context before it reads a cached function: it
    imports and installs every typing and lowering registry of numba (its numpy, linalg, random, unicode, ...
    implementations), about 0.4 s of CPU per process, which a cached kernel does not use: its machine code only
    needs the runtime's symbols (``rtsys.initialize``, done here) and the C helpers every context installs.
    Compiling (a cache miss) refreshes the context itself (numba's ``CompilerBase``), so nothing changes there.
    Built from numba internals; None where they are not as expected (numba's own loading is then kept)."""
    try:
        from numba.core.caching import FunctionCache
        from numba.core.runtime import rtsys
    except ImportError:
        return None
    if not (hasattr(FunctionCache, "_load_overload") and hasattr(FunctionCache, "_guard_against_spurious_io_errors")):
        return None

    class LeanFunctionCache(FunctionCache):
        def load_overload(self, sig, target_context):
            rtsys.initialize(target_context)
            with self._guard_against_spurious_io_errors():
                return self._load_overload(sig, target_context)

    return LeanFunctionCache


_LEAN_CACHE = _lean_cache_class()


def _lean_loading(disp):
    """Give a caching dispatcher the cache of :func:`_lean_cache_class` (same files, same index; where numba's
    internals are not as expected the dispatcher keeps its own cache)."""
    cache = getattr(disp, "_cache", None)
    if _LEAN_CACHE is not None and type(cache).__name__ == "FunctionCache":
        disp._cache = _LEAN_CACHE(disp.py_func)
    return disp


def _stamp_cache(disp):
    """Give a caching dispatcher :data:`SOURCES_STAMP` as its source stamp (numba internals; where they are not
    as expected the dispatcher keeps numba's own per-file stamp)."""
    cache_file = getattr(getattr(disp, "_cache", None), "_cache_file", None)
    if cache_file is not None and hasattr(cache_file, "_source_stamp"):
        cache_file._source_stamp = SOURCES_STAMP
    return disp


def jit_noalias(fn, cache: bool = True):
    """Compile ``fn`` with :data:`JIT_OPTIONS` and the promise that no two of its array arguments overlap in
    memory while one of them is written (every caller must keep it: the kernel's work arrays are separate
    allocations). Falls back to :data:`jit` where numba offers no such flag (:data:`NOALIAS` is False).
    Cached with :data:`SOURCES_STAMP`, so that a cached driver never holds a stage older than its source.
    ``cache=False`` only for inspecting the compiled code (tests)."""
    if _NOALIAS_DISPATCHER is None:
        disp = numba.njit(cache=cache, **JIT_OPTIONS)(fn)
        return _stamp_cache(_lean_loading(disp)) if cache else disp
    disp = _NOALIAS_DISPATCHER(py_func=fn, locals={}, targetoptions=dict(nopython=True, **JIT_OPTIONS))
    if cache:
        disp.enable_caching()
        _stamp_cache(_lean_loading(disp))
    return disp


@contextlib.contextmanager
def slp_vectorize(n_lanes: int = 1):
    """Compile the kernels called inside this block with LLVM's SLP (superword-level parallelism) vectoriser
    on: it packs the unrolled lane loops of the lane kernels into vector instructions. Off by default in numba
    (``NUMBA_SLP_VECTORIZE``).

    With ``n_lanes`` > 1 the loop vectoriser is off as well: it would vectorise the row loops of the lane
    stages across rows, with shuffles or gathers that cost two to eight times the SLP code (measured on the
    8-lane contact correction and mass product); every lane-kernel loop is written as rows x lanes, so the SLP
    vectoriser covers them all. Every stage specialises on the lane tuple, so the code of one lane count does
    not depend on which lane count was compiled first. Only how code is compiled changes, not what it
    computes. Falls back to a no-op where numba has no such settings."""
    cfg = numba.core.config
    if not hasattr(cfg, "SLP_VECTORIZE") or not hasattr(cfg, "LOOP_VECTORIZE"):
        yield False
        return
    old = cfg.SLP_VECTORIZE, cfg.LOOP_VECTORIZE
    cfg.SLP_VECTORIZE = 1
    cfg.LOOP_VECTORIZE = 1 if n_lanes == 1 else 0
    try:
        yield True
    finally:
        cfg.SLP_VECTORIZE, cfg.LOOP_VECTORIZE = old
