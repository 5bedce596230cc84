"""Conversions between a body's (mass, COM, inertia) and its 10 standard inertial parameters.

The standard parameter vector of one body, expressed in the frame the body is attached to,
is ordered as in Pinocchio's ``dynamicParameters``::

    pi = (m, m*cx, m*cy, m*cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)

where the inertia entries are about the *frame origin* (not the COM). The rigid-body
dynamics are linear in ``pi``, which is what makes regressors possible.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..errors import ModelError

PARAMETER_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
"""Names of the 10 standard inertial parameters of one body, in vector order."""

_TRIU = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))


def inertial_vector(mass, com, inertia):
    """Standard 10-vector of a body from its mass, COM and inertia about the COM.

    Parameters
    ----------
    mass : float
        Mass (kg).
    com : array_like, shape (3,)
        Centre of mass in the body's frame (m).
    inertia : array_like, shape (3, 3)
        Inertia tensor about the COM, in the body frame's axes (kg m^2).

    Returns
    -------
    jax.Array, shape (10,)
        ``(m, m c, I_origin)`` with ``I_origin = I_com + m (|c|^2 E - c c^T)`` (parallel axis).

    Examples
    --------
    >>> import numpy as np
    >>> pi = inertial_vector(2.0, [0.5, 0.0, 0.0], np.diag([0.1, 0.2, 0.2]))
    >>> [round(float(v), 3) for v in pi]
    [2.0, 1.0, 0.0, 0.0, 0.1, 0.0, 0.7, 0.0, 0.0, 0.7]
    """
    mass = jnp.asarray(mass, dtype=float)
    com = jnp.asarray(com, dtype=float)
    inertia = jnp.asarray(inertia, dtype=float)
    origin_inertia = inertia + mass * (jnp.dot(com, com) * jnp.eye(3) - jnp.outer(com, com))
    entries = [origin_inertia[i, j] for i, j in _TRIU]
    return jnp.stack([mass, *(mass * com), *entries])


def body_from_inertial_vector(pi):
    """Inverse of :func:`inertial_vector`: ``(mass, com, inertia about the COM)``.

    Raises
    ------
    ModelError
        If the mass is not positive, since a massless body has no defined COM.
    """
    pi = np.asarray(pi, dtype=float)
    if pi.shape != (10,):
        raise ModelError(f"an inertial parameter vector has shape (10,), got {pi.shape}")
    mass = pi[0]
    if mass <= 0.0:
        raise ModelError(
            f"the COM of a body with mass {mass!r} kg is undefined; give a positive mass"
        )
    com = pi[1:4] / mass
    origin_inertia = inertia_matrix(pi)
    inertia = origin_inertia - mass * (com @ com * np.eye(3) - np.outer(com, com))
    return float(mass), com, inertia


def inertia_matrix(pi):
    """The 3x3 inertia about the frame origin held in a 10-vector (or batch of them)."""
    xx, xy, yy, xz, yz, zz = (pi[..., k] for k in range(4, 10))
    rows = ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))
    return jnp.stack([jnp.stack(r, axis=-1) for r in rows], axis=-2)


def check_inertia(inertia, *, what, tolerance=1e-9):
    """Raise :class:`ModelError` unless ``inertia`` is a physical 3x3 inertia tensor.

    A physical tensor is symmetric, positive semidefinite and its principal moments obey
    the triangle inequality ``I1 + I2 >= I3``. ``what`` names the body in the message.
    """
    inertia = np.asarray(inertia, dtype=float)
    if inertia.shape != (3, 3):
        raise ModelError(f"{what}: inertia must have shape (3, 3), got {inertia.shape}")
    if not np.all(np.isfinite(inertia)):
        raise ModelError(f"{what}: inertia has non-finite entries:\n{inertia}")
    scale = max(1.0, float(np.max(np.abs(inertia))))
    if not np.allclose(inertia, inertia.T, rtol=0.0, atol=tolerance * scale):
        raise ModelError(f"{what}: inertia must be symmetric, got\n{inertia}")
    moments = np.linalg.eigvalsh(inertia)
    if moments[0] < -tolerance * scale:
        raise ModelError(
            f"{what}: inertia must be positive semidefinite, got principal moments "
            f"{moments.tolist()} kg m^2"
        )
    if moments[0] + moments[1] < moments[2] - tolerance * scale:
        raise ModelError(
            f"{what}: principal moments {moments.tolist()} kg m^2 break the triangle "
            f"inequality I1 + I2 >= I3, so no mass distribution has them"
        )
