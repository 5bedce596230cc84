"""Mass matrix, Coriolis and gravity vectors, forward dynamics and regressor of any model.

All of them derive from the model's one inverse-dynamics function
(:meth:`robotadapt.model.base.AbstractModel.inverse_dynamics_with`), thesis eq 2.1::

    tau = M(q) qdd + V(q, qd) + G(q)

* ``M`` column ``j`` is the inverse dynamics at ``qd = 0``, ``qdd = e_j`` without gravity;
* ``V`` is the inverse dynamics at ``qdd = 0`` without gravity;
* ``G`` is the inverse dynamics at ``qd = qdd = 0`` with gravity;
* the regressor is the Jacobian of the inverse dynamics with respect to the parameters,
  exact because the dynamics are affine in them.

Every function takes an optional ``params`` (the model's parameter vector) so that an
estimate can be evaluated without building a new model.

These are the *unchecked fast path*, for use under ``jit``, ``vmap`` and ``grad`` (the
simulator's): they check array shapes only, so NaN or ``inf`` in ``q``/``qd``, a pose outside a
constrained model's valid region (e.g. the SAM plant at an unreachable reach ``x``) and a
singular mass matrix in :func:`forward_dynamics` give NaN results, not errors. For eager calls on
user input use :mod:`robotadapt.dynamics.checked`: the same functions, which raise
:class:`~robotadapt.errors.ModelError` naming the argument, index and value.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..model._coordinates import as_coordinates
from .linalg import solve_spd


def _params(model, params):
    return model.parameters if params is None else jnp.asarray(params, dtype=float)


def inverse_dynamics(model, q, qd, qdd, params=None):
    """``M(q) qdd + V(q, qd) + G(q)`` for any model.

    Parameters
    ----------
    model : AbstractModel
        A :class:`~robotadapt.Chain`, constrained or linear-in-parameters model.
    q, qd, qdd : array_like, shape (..., n_dof)
    params : array_like, shape (n_params,), optional
        Parameters to use instead of ``model.parameters``.

    Returns
    -------
    jax.Array, shape (..., n_dof)
    """
    return model.inverse_dynamics_with(_params(model, params), q, qd, qdd)


def mass_matrix(model, q, params=None):
    """Joint-space inertia matrix ``M(q)``, shape ``(..., n_dof, n_dof)``, symmetric positive definite.

    Examples
    --------
    >>> import robotadapt as ra
    >>> M = ra.mass_matrix(ra.robots.planar_2r(), [0.0, 1.0])
    >>> round(float(M[1, 1]), 6)  # I2 + m2 lc2^2 of a uniform 1 m, 1 kg rod: 1/12 + 1/4
    0.333333
    """
    n = model.n_dof
    q = as_coordinates(q, n, "q")
    params = _params(model, params)
    unit = jnp.eye(n)
    if q.ndim > 1:
        # A batch: one pass per column on the batch's own shape. Broadcasting q against the
        # unit accelerations inside the program (below) makes XLA's CPU fusion recompute the
        # broadcast recursion in every kernel: 0.75 ms (6-link chain) to 53 ms (UR5) per state
        # under jax.jit, against 2 us this way (docs/performance.md, "Algorithms").
        zeros = jnp.zeros_like(q)
        columns = [model.inverse_dynamics_with(params, q, zeros, jnp.broadcast_to(unit[j], q.shape), gravity=False)
                   for j in range(n)]
        return jnp.stack(columns, axis=-1)
    # One state: every column in one pass over (n, n) arrays, fewer and larger kernels.
    q_columns = jnp.broadcast_to(q[..., None, :], q.shape[:-1] + (n, n))
    # Row j of `columns` is M e_j; M is symmetric, the transpose keeps the convention explicit.
    columns = model.inverse_dynamics_with(params, q_columns, jnp.zeros_like(q_columns), unit, gravity=False)
    return jnp.swapaxes(columns, -1, -2)


def coriolis_vector(model, q, qd, params=None):
    """Coriolis and centrifugal vector ``V(q, qd) = C(q, qd) qd``, shape ``(..., n_dof)``."""
    q = as_coordinates(q, model.n_dof, "q")
    return model.inverse_dynamics_with(_params(model, params), q, qd, jnp.zeros_like(q), gravity=False)


def gravity_vector(model, q, params=None):
    """Gravity vector ``G(q) = dU/dq``, shape ``(..., n_dof)``."""
    q = as_coordinates(q, model.n_dof, "q")
    zeros = jnp.zeros_like(q)
    return model.inverse_dynamics_with(_params(model, params), q, zeros, zeros, gravity=True)


def bias_vector(model, q, qd, params=None):
    """``V(q, qd) + G(q)``: the generalized force at zero acceleration, shape ``(..., n_dof)``."""
    q = as_coordinates(q, model.n_dof, "q")
    return model.inverse_dynamics_with(_params(model, params), q, qd, jnp.zeros_like(q), gravity=True)


def mvg(model, q, qd, params=None):
    """``(M, V, G)`` of eq 2.1 at ``(q, qd)``: shapes ``(..., n, n)``, ``(..., n)``, ``(..., n)``.

    Unchecked (NaN for non-finite input or a pose outside the model's region);
    :func:`robotadapt.dynamics.checked.mvg` raises instead.
    """
    return (
        mass_matrix(model, q, params),
        coriolis_vector(model, q, qd, params),
        gravity_vector(model, q, params),
    )


def forward_dynamics(model, q, qd, tau, params=None):
    """Accelerations ``qdd = M^-1 (tau - V - G)`` produced by the generalized forces ``tau``.

    Parameters
    ----------
    model : AbstractModel
    q, qd, tau : array_like, shape (..., n_dof)
    params : array_like, optional

    Returns
    -------
    jax.Array, shape (..., n_dof)
        Unchecked: a singular ``M(q)`` (e.g. a massless chain) gives non-finite entries;
        :func:`robotadapt.dynamics.checked.forward_dynamics` raises instead.
    """
    tau = as_coordinates(tau, model.n_dof, "tau")
    return solve_spd(mass_matrix(model, q, params), tau - bias_vector(model, q, qd, params))


def regressor(model, q, qd, qdd):
    """Regressor ``Y(q, qd, qdd)`` with ``inverse_dynamics(model, q, qd, qdd, p) = Y p + tau_0``.

    For a :class:`~robotadapt.Chain` the parameters are the standard inertial parameters
    and ``tau_0 = 0``, so ``Y @ inertial_parameters(chain) == rnea(chain, ...)``. For a
    :class:`~robotadapt.LinearParameterModel` ``tau_0`` is the share of the dynamics held
    fixed outside its parameters (see :func:`regressor_offset`).

    Returns
    -------
    jax.Array, shape (..., n_dof, n_params)
        Exact: the dynamics are affine in the parameters, so their Jacobian is constant in them.

    Examples
    --------
    >>> import numpy as np, robotadapt as ra
    >>> chain = ra.robots.planar_2r()
    >>> q, qd, qdd = [0.3, 1.2], [0.5, -0.2], [1.0, 2.0]
    >>> Y = ra.regressor(chain, q, qd, qdd)
    >>> bool(np.allclose(Y @ ra.inertial_parameters(chain), ra.rnea(chain, q, qd, qdd)))
    True
    """

    def forces(params):
        return model.inverse_dynamics_with(params, q, qd, qdd)

    return jax.jacfwd(forces)(model.parameters)


def regressor_offset(model, q, qd, qdd):
    """``tau_0 = inverse_dynamics(model, q, qd, qdd, 0)``: the part of the dynamics outside the parameters."""
    return model.inverse_dynamics_with(jnp.zeros_like(model.parameters), q, qd, qdd)


def kinetic_energy(model, q, qd, params=None):
    """``T = qd^T M(q) qd / 2`` (J)."""
    qd = as_coordinates(qd, model.n_dof, "qd")
    return 0.5 * jnp.einsum("...i,...ij,...j->...", qd, mass_matrix(model, q, params), qd)


def coriolis_matrix_product(model, q, qd, v, params=None):
    """``C(q, qd) v`` with ``C`` built from the Christoffel symbols of ``M(q)``.

    This is the factorisation with ``Mdot - 2C`` skew-symmetric (the one passivity-based
    controllers need)::

        [C v]_i = 1/2 [ (D_qd M) v + (D_v M) qd - grad_q (qd^T M v) ]_i

    computed with forward- and reverse-mode differentiation of :func:`mass_matrix`. For a
    rigid-body model ``C(q, qd) qd == coriolis_vector(model, q, qd)``.

    Parameters
    ----------
    model : AbstractModel
    q, qd, v : array_like, shape (..., n_dof)

    Returns
    -------
    jax.Array, shape (..., n_dof)
    """
    n = model.n_dof
    q = as_coordinates(q, n, "q")
    qd = as_coordinates(qd, n, "qd")
    v = as_coordinates(v, n, "v")
    q, qd, v = jnp.broadcast_arrays(q, qd, v)

    def inertia(position):
        return mass_matrix(model, position, params)

    def directional(direction):
        return jax.jvp(inertia, (q,), (direction,))[1]

    def power(position):
        return jnp.einsum("...i,...ij,...j->...", qd, inertia(position), v)

    _, pull_back = jax.vjp(power, q)
    gradient = pull_back(jnp.ones(q.shape[:-1]))[0]
    return 0.5 * (
        jnp.einsum("...ij,...j->...i", directional(qd), v)
        + jnp.einsum("...ij,...j->...i", directional(v), qd)
        - gradient
    )


def passivity_forces(model, q, qd, qd_ref, qdd_ref, params=None):
    """``M(q) qdd_r + C(q, qd) qd_r + G(q) + (V(q, qd) - C(q, qd) qd)`` (Slotine-Li).

    The last bracket is the part of ``V`` that is not Coriolis/centrifugal (e.g. friction
    terms of an augmented model); it is zero for a rigid-body model. The result is affine in
    the parameters, so its Jacobian is the Slotine-Li regressor.

    Returns
    -------
    jax.Array, shape (..., n_dof)
    """
    params = _params(model, params)
    coriolis = coriolis_matrix_product(model, q, qd, qd_ref, params)
    non_christoffel = coriolis_vector(model, q, qd, params) - coriolis_matrix_product(model, q, qd, qd, params)
    inertial = model.inverse_dynamics_with(params, q, jnp.zeros_like(jnp.asarray(qd, dtype=float)), qdd_ref,
                                           gravity=True)
    return inertial + coriolis + non_christoffel
