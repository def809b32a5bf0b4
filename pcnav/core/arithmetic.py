"""float64 sums in a fixed order, for the compiled online step (:mod:`pcnav.core.online`).

Plain loops, compiled by numba; run as Python (``NUMBA_DISABLE_JIT=1``) they give the
same bits. Each sum is taken in the order of the BLAS kernel numpy runs on x86-64 CPUs
with AVX2 and without AVX-512 (OpenBLAS's Haswell kernels, bundled with numpy's
wheels), the order pcnav's results were first computed in:

- :func:`dot_at` as ``ddot``: 16 fused multiply-add accumulators over whole blocks of 16,
  reduced lane-pair by lane-pair, then the rest added one product at a time;
- :func:`matvec_at` as ``dgemv``: rows taken 4 at a time as two fused chains, then 2,
  then 1;
- :func:`pairwise_sum` as numpy's ``sum``: pairwise, in unrolled blocks of 8.

On such a CPU the compiled step reproduces the numpy step bit for bit; elsewhere (another
BLAS, another CPU) the two agree to rounding, about 1e-15 relative. Nothing here reads
numpy's or the BLAS's internals.
"""

from __future__ import annotations

from fractions import Fraction

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic, overload


def fma(a: float, b: float, c: float) -> float:
    """a * b + c rounded once (IEEE 754 fusedMultiplyAdd), for finite arguments."""
    return float(Fraction(a) * Fraction(b) + Fraction(c))


@intrinsic
def _llvm_fma(typingctx, a, b, c):
    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        fn = cgutils.get_or_insert_function(builder.module,
                                            ir.FunctionType(double, [double] * 3), "llvm.fma.f64")
        return builder.call(fn, args)
    return types.float64(types.float64, types.float64, types.float64), codegen


@overload(fma)
def _fma_compiled(a, b, c):
    """In compiled code, LLVM's fma: the CPU's fused instruction, or libm's fma."""
    return lambda a, b, c: _llvm_fma(float(a), float(b), float(c))


@numba.njit(cache=True)
def dot_at(x, values, at, n):
    """sum_k x[k] * values[at[k]] over k < n (numpy's ``x[:n] @ values[at[:n]]``)."""
    s = 0.0
    blocks = n - n % 16
    if blocks > 0:
        acc = np.zeros(16)
        for k in range(0, blocks, 16):
            for lane in range(16):
                acc[lane] = fma(x[k + lane], values[at[k + lane]], acc[lane])
        half = np.empty(8)  # each 4-lane register's halves added
        for r in range(4):
            half[2 * r] = acc[4 * r] + acc[4 * r + 2]
            half[2 * r + 1] = acc[4 * r + 1] + acc[4 * r + 3]
        s = ((half[0] + half[2]) + (half[4] + half[6])) + ((half[1] + half[3])
                                                           + (half[5] + half[7]))
    for k in range(blocks, n):
        s += values[at[k]] * x[k]
    return s


@numba.njit(cache=True)
def matvec_at(x, matrix, at, n, out):
    """out (8,) = x[:n] @ matrix[at[:n]] for a (N, 8) ``matrix`` (0 for n == 0)."""
    for c in range(8):
        out[c] = 0.0
    k = 0
    while k + 4 <= n:
        r0, r1, r2, r3 = at[k], at[k + 1], at[k + 2], at[k + 3]
        for c in range(8):
            out[c] += (fma(matrix[r2, c], x[k + 2], matrix[r0, c] * x[k])
                       + fma(matrix[r3, c], x[k + 3], matrix[r1, c] * x[k + 1]))
        k += 4
    if n - k >= 2:
        r0, r1 = at[k], at[k + 1]
        for c in range(8):
            out[c] += matrix[r0, c] * x[k] + matrix[r1, c] * x[k + 1]
        k += 2
    if n - k == 1:
        for c in range(8):
            out[c] += matrix[at[k], c] * x[k]


@numba.njit(cache=True)
def pairwise_sum(a, n):
    """a[:n].sum() as numpy sums a contiguous float64 vector (pairwise, blocks of 8)."""
    if n < 8:
        s = -0.0
        for i in range(n):
            s += a[i]
        return s
    if n > 128:
        half = n // 2
        half -= half % 8
        return pairwise_sum(a, half) + pairwise_sum(a[half:], n - half)
    r = a[:8].copy()
    i = 8
    while i < n - n % 8:
        for j in range(8):
            r[j] += a[i + j]
        i += 8
    s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        s += a[i]
        i += 1
    return s
