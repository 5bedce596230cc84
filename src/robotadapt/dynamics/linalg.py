"""Small dense linear algebra that stays elementwise under batching."""

from __future__ import annotations

import jax.numpy as jnp

_UNROLL_LIMIT = 8


def solve_spd(matrix, rhs):
    """Solve ``matrix @ x = rhs`` for a symmetric positive definite ``matrix``.

    For up to 8 unknowns the Cholesky factorisation is unrolled into scalar operations, which
    stay elementwise (and fuse) over any batch dimensions; XLA's batched LAPACK calls on tiny
    matrices are many times slower on the CPU. Larger systems use ``jnp.linalg.solve``.

    Parameters
    ----------
    matrix : jax.Array, shape (..., n, n)
    rhs : jax.Array, shape (..., n)

    Returns
    -------
    jax.Array, shape (..., n)
        A non-positive-definite matrix gives non-finite entries, which the simulator reports.

    Examples
    --------
    >>> import numpy as np
    >>> x = solve_spd(np.array([[4.0, 2.0], [2.0, 3.0]]), np.array([2.0, 1.0]))
    >>> np.allclose(x, [0.5, 0.0])
    True
    """
    matrix = jnp.asarray(matrix)
    rhs = jnp.asarray(rhs)
    n = matrix.shape[-1]
    if n > _UNROLL_LIMIT:
        return jnp.linalg.solve(matrix, rhs[..., None])[..., 0]
    entry = [[matrix[..., i, j] for j in range(n)] for i in range(n)]
    lower = [[None] * n for _ in range(n)]
    for j in range(n):
        diagonal = entry[j][j] - sum(lower[j][k] ** 2 for k in range(j))
        lower[j][j] = jnp.sqrt(diagonal)
        for i in range(j + 1, n):
            lower[i][j] = (entry[i][j] - sum(lower[i][k] * lower[j][k] for k in range(j))) / lower[j][j]
    b = [rhs[..., i] for i in range(n)]
    y = [None] * n
    for i in range(n):
        y[i] = (b[i] - sum(lower[i][k] * y[k] for k in range(i))) / lower[i][i]
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum(lower[k][i] * x[k] for k in range(i + 1, n))) / lower[i][i]
    return jnp.stack(jnp.broadcast_arrays(*x), axis=-1)
