"""Compiled kernels (private). One JIT policy for all: :data:`jit`.

Kernels take arrays and scalars, write into preallocated outputs and return status codes; they never
raise, allocate results for the caller or hold state between calls.
"""

import numba

jit = numba.njit(cache=True, nogil=True, error_model="numpy", boundscheck=False, fastmath={"contract"})
"""The JIT policy: cached to disk, no GIL, numpy error model, bounds checks off, and only the
``contract`` fast-math flag (fused multiply-add; no reassociation, so results stay deterministic)."""

STATUS_OK = 0
STATUS_NON_FINITE = 1
STATUS_CONTACT_FORCE = 2
STATUS_WINDOW = 3
