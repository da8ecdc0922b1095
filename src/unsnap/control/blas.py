"""numpy's BLAS and scipy's LAPACK, called from compiled kernels: the very routines the float
IK step calls through `ndarray.dot` and `scipy.linalg.lapack.dposv`, with the same
arguments, so the compiled step gives their results to the bit.

All arrays C-ordered and contiguous (the kernels' own).

- `gemv_rows(A, x, y)`: y = A x for a C-ordered A (m, n), as `A.dot(x)` (row-major gemv);
- `gemv_cols(A, x, y)`: y = A^T x for the same A, as `A.T.dot(x)` (column-major gemv);
- `syrk(A, C)`: C = A A^T (m, m), upper triangle by BLAS and mirrored, as `A.dot(A.T)`;
- `posv(A, b)`: LAPACK dposv on A (m, m) (factor left in place, upper in column-major
  terms) and b (m,) (the solution left in place); returns LAPACK's info.

Where numpy's own BLAS cannot be found (a numpy linked to another BLAS), plain-loop
stand-ins with the same C signature take its place: the results then agree to rounding
only (`NUMPY_BLAS` says which is in use).
"""

from __future__ import annotations

import ctypes
from typing import Any

import llvmlite.binding as llvm
from llvmlite import ir
from numba import cfunc, types
from numba.core import cgutils
from numba.extending import get_cython_function_address, intrinsic

from unsnap.control.compiled import compiled

_ROW_MAJOR, _COL_MAJOR, _NO_TRANS, _UPPER = 101, 102, 111, 121
_GEMV, _SYRK, _POSV = "unsnap_numpy_dgemv", "unsnap_numpy_dsyrk", "unsnap_scipy_dposv"


def _numpy_blas(name: str) -> int | None:
    """Address of numpy's cblas_<name> (the ILP64 OpenBLAS of numpy's wheels), or None."""
    try:
        from numpy.core import _multiarray_umath as mu
    except ImportError:  # pragma: no cover - numpy 2 layout
        from numpy._core import _multiarray_umath as mu
    lib = ctypes.CDLL(mu.__file__)
    for sym in (f"cblas_{name}64_", f"scipy_cblas_{name}64_"):
        fn = getattr(lib, sym, None)
        if fn is not None:
            return ctypes.cast(fn, ctypes.c_void_p).value
    return None


def _loops() -> tuple[int, int]:
    """Addresses of plain-loop stand-ins for cblas_dgemv and cblas_dsyrk (the cases used:
    no transpose, unit strides, alpha 1, beta 0; syrk row-major upper), compiled only
    where numpy's own cannot be found."""
    i32, i64, f64, ptr = types.int32, types.int64, types.float64, types.CPointer(types.float64)

    @cfunc(types.void(i32, i32, i64, i64, f64, ptr, i64, ptr, i64, f64, ptr, i64))
    def gemv(order, trans, m, n, alpha, a, lda, x, incx, beta, y, incy):
        if order == _ROW_MAJOR:
            for i in range(m):
                s = 0.0
                for k in range(n):
                    s += a[i * lda + k] * x[k]
                y[i] = s
        else:
            for i in range(m):
                y[i] = 0.0
            for k in range(n):
                for i in range(m):
                    y[i] += a[k * lda + i] * x[k]

    @cfunc(types.void(i32, i32, i32, i64, i64, f64, ptr, i64, f64, ptr, i64))
    def syrk(order, uplo, trans, n, k, alpha, a, lda, beta, c, ldc):
        for i in range(n):
            for j in range(i, n):
                s = 0.0
                for t in range(k):
                    s += a[i * lda + t] * a[j * lda + t]
                c[i * ldc + j] = s

    _keep.extend((gemv, syrk))  # the machine code lives as long as its cfunc object
    return gemv.address, syrk.address


_keep: list[Any] = []


_gemv_addr, _syrk_addr = _numpy_blas("dgemv"), _numpy_blas("dsyrk")
NUMPY_BLAS = _gemv_addr is not None and _syrk_addr is not None
if _gemv_addr is None or _syrk_addr is None:
    _gemv_addr, _syrk_addr = _loops()
llvm.add_symbol(_GEMV, _gemv_addr)
llvm.add_symbol(_SYRK, _syrk_addr)
llvm.add_symbol(_POSV, get_cython_function_address("scipy.linalg.cython_lapack", "dposv"))


def _data(context: Any, builder: Any, aryty: Any, value: Any) -> Any:
    return context.make_array(aryty)(context, builder, value).data


_D = ir.DoubleType()
_PD = _D.as_pointer()
_I32 = ir.IntType(32)
_I64 = ir.IntType(64)


@intrinsic
def _gemv(typingctx: Any, order: Any, A: Any, x: Any, y: Any) -> Any:
    sig = types.void(types.int64, A, x, y)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> None:
        o, a, xv, yv = args
        _, aty, xty, yty = signature.args
        shape = cgutils.unpack_tuple(builder, context.make_array(aty)(context, builder, a).shape)
        m, n = shape
        row = builder.icmp_signed("==", o, ir.Constant(_I64, _ROW_MAJOR))
        # row-major: (m, n) with lda n; column-major view of A^T: (n, m) with lda n
        rows = builder.select(row, m, n)
        cols = builder.select(row, n, m)
        fnty = ir.FunctionType(
            ir.VoidType(), [_I32, _I32, _I64, _I64, _D, _PD, _I64, _PD, _I64, _D, _PD, _I64]
        )
        fn = cgutils.get_or_insert_function(builder.module, fnty, _GEMV)
        one = ir.Constant(_I64, 1)
        builder.call(
            fn,
            [
                builder.trunc(o, _I32),
                ir.Constant(_I32, _NO_TRANS),
                rows,
                cols,
                ir.Constant(_D, 1.0),
                _data(context, builder, aty, a),
                n,
                _data(context, builder, xty, xv),
                one,
                ir.Constant(_D, 0.0),
                _data(context, builder, yty, yv),
                one,
            ],
        )

    return sig, codegen


@intrinsic
def _syrk(typingctx: Any, A: Any, C: Any) -> Any:
    sig = types.void(A, C)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> None:
        a, c = args
        aty, cty = signature.args
        m, n = cgutils.unpack_tuple(builder, context.make_array(aty)(context, builder, a).shape)
        fnty = ir.FunctionType(
            ir.VoidType(), [_I32, _I32, _I32, _I64, _I64, _D, _PD, _I64, _D, _PD, _I64]
        )
        fn = cgutils.get_or_insert_function(builder.module, fnty, _SYRK)
        builder.call(
            fn,
            [
                ir.Constant(_I32, _ROW_MAJOR),
                ir.Constant(_I32, _UPPER),
                ir.Constant(_I32, _NO_TRANS),
                m,
                n,
                ir.Constant(_D, 1.0),
                _data(context, builder, aty, a),
                n,
                ir.Constant(_D, 0.0),
                _data(context, builder, cty, c),
                m,
            ],
        )

    return sig, codegen


@intrinsic
def _posv(typingctx: Any, A: Any, b: Any) -> Any:
    sig = types.int32(A, b)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        a, bv = args
        aty, bty = signature.args
        m, _ = cgutils.unpack_tuple(builder, context.make_array(aty)(context, builder, a).shape)
        i8 = ir.IntType(8)
        pi = _I32.as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [i8.as_pointer(), pi, pi, _PD, pi, _PD, pi, pi])
        fn = cgutils.get_or_insert_function(builder.module, fnty, _POSV)
        uplo = cgutils.alloca_once_value(builder, ir.Constant(i8, ord("U")))
        n = cgutils.alloca_once_value(builder, builder.trunc(m, _I32))
        nrhs = cgutils.alloca_once_value(builder, ir.Constant(_I32, 1))
        info = cgutils.alloca_once_value(builder, ir.Constant(_I32, 0))
        a_ptr = _data(context, builder, aty, a)
        b_ptr = _data(context, builder, bty, bv)
        builder.call(fn, [uplo, n, nrhs, a_ptr, n, b_ptr, n, info])
        return builder.load(info)

    return sig, codegen


@compiled
def gemv_rows(A: Any, x: Any, y: Any) -> None:
    """y (m,) = A (m, n) x (n,), A C-ordered: numpy's `A.dot(x)`."""
    _gemv(_ROW_MAJOR, A, x, y)


@compiled
def gemv_cols(A: Any, x: Any, y: Any) -> None:
    """y (n,) = A^T x (m,), A (m, n) C-ordered: numpy's `A.T.dot(x)`."""
    _gemv(_COL_MAJOR, A, x, y)


@compiled
def syrk(A: Any, C: Any) -> None:
    """C (m, m) = A A^T, A (m, n) C-ordered: numpy's `A.dot(A.T)` (BLAS's upper
    triangle, mirrored as numpy mirrors it)."""
    _syrk(A, C)
    m = C.shape[0]
    for i in range(m):
        for j in range(i + 1, m):
            C[j, i] = C[i, j]


@compiled
def posv(A: Any, b: Any) -> int:
    """LAPACK dposv (upper) on the symmetric A (m, m), C-ordered (its own transpose), and
    b (m,): as `scipy.linalg.lapack.dposv(A.T, b, overwrite_a=1)`; returns info."""
    return _posv(A, b)
