"""Three-vector and 3x3-matrix algebra on tuples of scalars.

The rigid-body recursions are written on tuples of scalars rather than on stacked
arrays. A "scalar" may be a Python float, a JAX array of any batch shape (the operations
broadcast elementwise) or a sympy expression, so the *same* recursion serves numeric
evaluation, batched evaluation without ``vmap`` and symbolic derivation. On the CPU this
layout also avoids XLA's slow batched tiny-matrix products: every operation is an
elementwise one that fuses.

A vector is ``(x, y, z)``; a matrix is a tuple of three row tuples.
"""

from __future__ import annotations

ZERO3 = (0.0, 0.0, 0.0)


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(s, a):
    return (s * a[0], s * a[1], s * a[2])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def matvec(m, v):
    """``m @ v``."""
    return tuple(row[0] * v[0] + row[1] * v[1] + row[2] * v[2] for row in m)


def matTvec(m, v):
    """``m.T @ v``."""
    return tuple(m[0][j] * v[0] + m[1][j] * v[1] + m[2][j] * v[2] for j in range(3))


def matmul(a, b):
    return tuple(
        tuple(a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j] for j in range(3))
        for i in range(3)
    )


def dh_rotation_translation(alpha, a, theta, d, sin, cos):
    """Rotation and origin of frame {i} in frame {i-1}, modified (Craig) DH.

    ``T = RotX(alpha) TransX(a) RotZ(theta) TransZ(d)`` (Craig eq 3.6).

    Returns
    -------
    rotation : 3x3 tuple
        ``R`` with frame {i}'s axes as columns, expressed in frame {i-1}.
    origin : 3-tuple
        Position of frame {i}'s origin in frame {i-1} (m).
    """
    ca, sa = cos(alpha), sin(alpha)
    ct, st = cos(theta), sin(theta)
    rotation = (
        (ct, -st, 0.0),
        (st * ca, ct * ca, -sa),
        (st * sa, ct * sa, ca),
    )
    origin = (a, -sa * d, ca * d)
    return rotation, origin


def axis_rotation(axis, angle, sin, cos):
    """Rotation by ``angle`` about the unit vector ``axis`` (Rodrigues' formula).

    ``R = cos(angle) E + sin(angle) [axis]x + (1 - cos(angle)) axis axis^T``; ``axis`` is a
    3-tuple of scalars of unit length, ``angle`` a scalar (rad).
    """
    c, s = cos(angle), sin(angle)
    versine = 1.0 - c
    x, y, z = axis
    return (
        (c + versine * x * x, versine * x * y - s * z, versine * x * z + s * y),
        (versine * y * x + s * z, c + versine * y * y, versine * y * z - s * x),
        (versine * z * x - s * y, versine * z * y + s * x, c + versine * z * z),
    )
