"""numpy's own float64 arithmetic, callable from numba kernels, for bit-identical results.

numpy's results depend on the machine: ``np.exp`` and ``np.arctan`` run numpy's SIMD
loops (AVX-512 or SVML where the CPU has them, libm otherwise), ``np.dot`` and ``@``
run the BLAS numpy is linked with, whose kernels and summation order also follow the
CPU. A kernel that must give numpy's bits calls those very routines: the float64
inner loops of the ufuncs (read from numpy's ufunc objects) and ``cblas_ddot`` /
``cblas_dgemv`` of numpy's bundled OpenBLAS, through their addresses (:data:`ADDRESSES`).

:func:`available` says whether they were found and agree with numpy on a probe (a
numpy built against another BLAS may not be reachable; callers then use numpy).
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

_BLAS_SYMBOLS = (("scipy_cblas_ddot64_", "scipy_cblas_dgemv64_"),)
"""(ddot, dgemv) symbol names of the ILP64 BLAS numpy's wheels bundle."""

COL_MAJOR, NO_TRANS = 102, 111
"""CBLAS enums."""


def _ufunc_loop(ufunc: np.ufunc) -> int:
    """Address of the float64 -> float64 inner loop of a unary ufunc (the public
    PyUFuncObject layout: functions at byte 32, ntypes at 48, types at 64)."""
    base = id(ufunc)
    functions = ctypes.c_void_p.from_address(base + 32).value
    ntypes = ctypes.c_int.from_address(base + 48).value
    signatures = ctypes.string_at(ctypes.c_void_p.from_address(base + 64).value, 2 * ntypes)
    double = np.dtype(np.float64).num
    for k in range(ntypes):
        if signatures[2 * k] == signatures[2 * k + 1] == double:
            return ctypes.c_void_p.from_address(functions + 8 * k).value
    raise LookupError(f"np.{ufunc.__name__} has no float64 loop")


def _blas() -> tuple[int, int]:
    """Addresses of numpy's cblas_ddot and cblas_dgemv (ILP64)."""
    folder = os.path.dirname(np.__file__)
    libraries = sorted(glob.glob(folder + ".libs/*openblas*")
                       + glob.glob(os.path.join(folder, ".dylibs", "*openblas*")))
    for path in libraries:
        lib = ctypes.CDLL(path)
        for ddot, dgemv in _BLAS_SYMBOLS:
            if hasattr(lib, ddot) and hasattr(lib, dgemv):
                return (ctypes.cast(getattr(lib, ddot), ctypes.c_void_p).value,
                        ctypes.cast(getattr(lib, dgemv), ctypes.c_void_p).value)
    raise LookupError("numpy's BLAS (an ILP64 OpenBLAS) not found")


def _addresses() -> np.ndarray:
    """(4,) int64: np.exp's loop, np.arctan's loop, cblas_ddot, cblas_dgemv (0: not found)."""
    try:
        return np.array([_ufunc_loop(np.exp), _ufunc_loop(np.arctan), *_blas()], dtype=np.int64)
    except (LookupError, OSError, ValueError):
        return np.zeros(4, dtype=np.int64)


ADDRESSES = _addresses()
EXP, ARCTAN, DDOT, DGEMV = range(4)
"""Positions in ADDRESSES."""

_I8P = ir.IntType(8).as_pointer()
_F64 = ir.DoubleType()
_I64 = ir.IntType(64)
_I32 = ir.IntType(32)


def _pointer(builder, value):
    return builder.inttoptr(value, _I8P)


@intrinsic
def _call_loop(typingctx, address, args, dims):
    """numpy's inner loop at ``address``: loop(args, dims, dims + 1, NULL), the steps
    being the two int64 after the count (all arguments are addresses)."""
    def codegen(context, builder, signature, llargs):
        fnty = ir.FunctionType(ir.VoidType(), [_I8P] * 4)
        fn = builder.inttoptr(llargs[0], fnty.as_pointer())
        dims_ptr = builder.inttoptr(llargs[2], _I64.as_pointer())
        steps = builder.bitcast(builder.gep(dims_ptr, [ir.Constant(_I64, 1)]), _I8P)
        builder.call(fn, [_pointer(builder, llargs[1]), _pointer(builder, llargs[2]), steps,
                          ir.Constant(_I8P, None)])
        return context.get_dummy_value()
    return types.void(address, args, dims), codegen


@intrinsic
def _call_ddot(typingctx, address, n, x, y):
    """cblas_ddot(n, x, 1, y, 1) at ``address``."""
    def codegen(context, builder, signature, llargs):
        fnty = ir.FunctionType(_F64, [_I64, _I8P, _I64, _I8P, _I64])
        fn = builder.inttoptr(llargs[0], fnty.as_pointer())
        one = ir.Constant(_I64, 1)
        return builder.call(fn, [llargs[1], _pointer(builder, llargs[2]), one,
                                 _pointer(builder, llargs[3]), one])
    return types.float64(address, types.int64, x, y), codegen


@intrinsic
def _call_dgemv(typingctx, address, m, n, a, x, y):
    """cblas_dgemv(ColMajor, NoTrans, m, n, 1, a, m, x, 1, 0, y, 1) at ``address``."""
    def codegen(context, builder, signature, llargs):
        fnty = ir.FunctionType(ir.VoidType(), [_I32, _I32, _I64, _I64, _F64, _I8P, _I64, _I8P,
                                               _I64, _F64, _I8P, _I64])
        fn = builder.inttoptr(llargs[0], fnty.as_pointer())
        one = ir.Constant(_I64, 1)
        builder.call(fn, [ir.Constant(_I32, COL_MAJOR), ir.Constant(_I32, NO_TRANS),
                          llargs[1], llargs[2], ir.Constant(_F64, 1.0),
                          _pointer(builder, llargs[3]), llargs[1],
                          _pointer(builder, llargs[4]), one, ir.Constant(_F64, 0.0),
                          _pointer(builder, llargs[5]), one])
        return context.get_dummy_value()
    return types.void(address, types.int64, types.int64, a, x, y), codegen


@numba.njit(cache=True)
def ufunc(addresses, which, x, out, n, scratch):
    """out[:n] = np.exp(x[:n]) (which = EXP) or np.arctan (ARCTAN), numpy's loop;
    x, out contiguous float64; scratch (5,) int64."""
    if n == 0:
        return
    scratch[0] = x.ctypes.data
    scratch[1] = out.ctypes.data
    scratch[2] = n
    scratch[3] = 8
    scratch[4] = 8
    _call_loop(addresses[which], scratch.ctypes.data, scratch[2:].ctypes.data)


@numba.njit(cache=True)
def dot(addresses, x, y, n):
    """np.dot(x[:n], y[:n]) of contiguous float64 vectors (numpy's ddot)."""
    return _call_ddot(addresses[DDOT], n, x.ctypes.data, y.ctypes.data)


@numba.njit(cache=True)
def vector_matrix(addresses, x, a, n, out):
    """out (8,) = x[:n] @ a[:n] for a contiguous (>= n, 8) float64 ``a``, as numpy's
    matmul computes it (dgemv); 0 for n == 0."""
    if n == 0:
        out[:] = 0.0
        return
    _call_dgemv(addresses[DGEMV], 8, n, a.ctypes.data, x.ctypes.data, out.ctypes.data)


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


def _agrees_with_numpy() -> bool:
    """Whether the routines reached give numpy's bits on a random probe."""
    rng = np.random.default_rng(0)
    scratch = np.zeros(5, dtype=np.int64)
    for n in (1, 3, 7, 8, 13, 40, 300):
        x = rng.uniform(-8.0, 2.0, n)
        out = np.empty(n)
        for which, reference in ((EXP, np.exp), (ARCTAN, np.arctan)):
            ufunc(ADDRESSES, which, x, out, n, scratch)
            if not np.array_equal(out, reference(x)):
                return False
        a = rng.standard_normal((n, 8))
        vector_matrix(ADDRESSES, x, a, n, out8 := np.empty(8))
        if (dot(ADDRESSES, x, a[:, 0].copy(), n) != np.dot(x, a[:, 0].copy())
                or not np.array_equal(out8, x @ a) or pairwise_sum(x, n) != x.sum()):
            return False
    return True


@functools.cache
def available() -> bool:
    """True when numpy's loops and BLAS were found and reproduce numpy (checked once)."""
    return bool(ADDRESSES.all()) and _agrees_with_numpy()
