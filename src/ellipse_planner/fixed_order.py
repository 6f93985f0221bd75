"""Small linear algebra in a fixed order of operations: the same bits on every CPU.

Beyond the paper.  numpy's ``@``, ``dot`` and ``einsum`` and scipy's optimisers call BLAS and
LAPACK, and OpenBLAS picks its kernels by CPU (``OPENBLAS_CORETYPE``): they add the same
products in a different order, or fuse them, so their last bits differ from one machine to
the next.  Where those bits feed a local optimisation whose path they can steer (the smooth
families' refinement, :mod:`ellipse_planner.refine`), the products here are used instead.
Each is built only from numpy's element-wise ``*``, ``+``, ``/`` and ``sqrt``, which IEEE 754
rounds exactly (so SIMD width does not matter), and from reductions along the last,
contiguous axis, whose order numpy fixes (pairwise summation) whatever the CPU.

The cost is speed: these are meant for the small operands of a local step (tens of control
points, hundreds of samples), not for populations.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cholesky_solve", "dot", "matmul", "matvec"]


def dot(a, b):
    """``sum(a * b)`` of two 1-d arrays, summed in numpy's fixed pairwise order."""
    return float(np.add.reduce(np.ascontiguousarray(np.multiply(a, b)), axis=-1))


def matvec(a, v):
    """``a @ v`` for ``a`` ``(m, k)`` and ``v`` ``(k,)``: ``(m,)``."""
    return np.add.reduce(np.ascontiguousarray(np.multiply(a, v[None, :])), axis=-1)


def matmul(a, b):
    """``a @ b`` for ``a`` ``(..., m, k)`` and ``b`` ``(..., k, n)``: ``(..., m, n)``.

    Leading axes are a stack of matrices, broadcast as numpy's ``matmul`` does (the length's
    quadrature multiplies one small matrix per knot span at once).  When ``k n`` is small (a
    basis times a few control points) each output column is built by adding ``a``'s columns
    times ``b``'s entries one after the other; otherwise every entry is summed over the
    contiguous last axis of ``a[..., :, None, :] * b.T[..., None, :, :]`` (``m k n`` doubles
    of memory per matrix).  Either order is fixed, and a stack gives each of its matrices the
    same bits as a 2-d call on it would.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    m, k = a.shape[-2:]
    n = b.shape[-1]
    flat = a.ndim == 2 and b.ndim == 2  # (the common case, without the stack's bookkeeping)
    stack = () if flat else np.broadcast_shapes(a.shape[:-2], b.shape[:-2])
    if k == 0:
        return np.zeros(stack + (m, n))
    if k * n <= 64 and flat:
        # the same products and sums as below, with b's entries as Python floats (a scalar
        # times an array rounds each product as a one-element array does)
        cols = np.ascontiguousarray(a.T)  # (k, m)
        bb = b.tolist()
        out = np.empty((n, m))
        tmp = np.empty(m)
        for j in range(n):
            acc = out[j]
            np.multiply(cols[0], bb[0][j], out=acc)
            for i in range(1, k):
                np.multiply(cols[i], bb[i][j], out=tmp)
                acc += tmp
        return np.ascontiguousarray(out.T)
    if k * n <= 64:
        cols = np.ascontiguousarray(np.moveaxis(a, -1, 0))  # (k, ..., m)
        out = np.empty((n,) + stack + (m,))
        for j in range(n):
            acc = cols[0] * b[..., 0, j, None]
            for i in range(1, k):
                acc += cols[i] * b[..., i, j, None]
            out[j] = acc
        return np.ascontiguousarray(np.moveaxis(out, 0, -1))
    prod = np.multiply(a[..., :, None, :],
                       np.ascontiguousarray(np.swapaxes(b, -1, -2))[..., None, :, :])
    return np.add.reduce(prod, axis=-1)


def cholesky_solve(a, b):
    """Solve ``a x = b`` for a symmetric positive definite ``a`` ``(n, n)`` and ``b`` ``(n,)`` or
    ``(n, r)``, by the Cholesky factor computed column by column (``n`` up to a few tens).

    Each entry of the factor is ``(a_ij - sum_k<j l_ik l_jk) / l_jj``, the sum over the
    contiguous last axis in numpy's fixed order: a whole column at once gives each entry the
    bits that one entry at a time gives.

    Raises
    ------
    numpy.linalg.LinAlgError
        When ``a`` is not positive definite to working precision.
    """
    a = np.array(a, dtype=float)
    n = a.shape[0]
    low = np.zeros_like(a)
    for j in range(n):
        s = a[j, j] - dot(low[j, :j], low[j, :j])
        if not s > 0:
            raise np.linalg.LinAlgError("matrix is not positive definite")
        low[j, j] = np.sqrt(s)
        if j + 1 < n:
            below = a[j + 1:, j] - np.add.reduce(
                np.ascontiguousarray(low[j + 1:, :j] * low[j, :j]), axis=-1)
            low[j + 1:, j] = below / low[j, j]
    y = np.array(b, dtype=float)
    if y.ndim == 1:  # one right-hand side: each sum is the same contiguous row's as below
        for i in range(n):  # L y = b
            y[i] = (y[i] - np.add.reduce(y[:i] * low[i, :i])) / low[i, i]
        for i in range(n - 1, -1, -1):  # L^T x = y
            y[i] = (y[i] - np.add.reduce(y[i + 1:] * low[i + 1:, i])) / low[i, i]
        return y
    y = y.reshape(n, -1)
    for i in range(n):  # L y = b
        y[i] = (y[i] - matvec(np.ascontiguousarray(y[:i].T), low[i, :i])) / low[i, i]
    for i in range(n - 1, -1, -1):  # L^T x = y
        y[i] = (y[i] - matvec(np.ascontiguousarray(y[i + 1:].T), low[i + 1:, i])) / low[i, i]
    return y
