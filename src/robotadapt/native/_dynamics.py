"""The dynamics of one model as compiled C functions on NumPy arrays (:func:`compile`)."""

from __future__ import annotations

import functools

import jax.numpy as jnp

from ..dynamics.terms import forward_dynamics, inverse_dynamics, mass_matrix, mvg, regressor
from ..model.base import AbstractModel
from ._function import NativeFunction


class NativeDynamics:
    """Compiled ``rnea``, ``mass_matrix``, ``mvg``, ``forward_dynamics`` and ``regressor`` of one model.

    Built by :func:`compile`. Each function is generated from the model's JAX function
    (:mod:`robotadapt.dynamics.terms`, the one implementation of the physics) through its
    scalar graph, with the model's geometry and parameters compiled in as constants, and is
    compiled on first use (a cached library loads in milliseconds). Arguments are array-likes
    of shape ``(n,)`` or with leading batch axes ``(..., n)``; a batch is one call into C
    that loops over it. Results are NumPy float64 arrays. Unchecked, like the JAX functions:
    non-finite input or a pose outside a constrained model's region gives NaN.

    Attributes
    ----------
    model : AbstractModel
    n_dof : int
    """

    def __init__(self, model: AbstractModel):
        self.model = model
        self.n_dof = model.n_dof

    def _zeros(self, count):
        return (jnp.zeros(self.n_dof),) * count

    @functools.cached_property
    def _rnea(self):
        return NativeFunction(lambda q, qd, qdd: inverse_dynamics(self.model, q, qd, qdd), *self._zeros(3))

    @functools.cached_property
    def _mass_matrix(self):
        return NativeFunction(lambda q: mass_matrix(self.model, q), *self._zeros(1))

    @functools.cached_property
    def _mvg(self):
        return NativeFunction(lambda q, qd: mvg(self.model, q, qd), *self._zeros(2))

    @functools.cached_property
    def _forward_dynamics(self):
        return NativeFunction(lambda q, qd, tau: forward_dynamics(self.model, q, qd, tau), *self._zeros(3))

    @functools.cached_property
    def _regressor(self):
        return NativeFunction(lambda q, qd, qdd: regressor(self.model, q, qd, qdd), *self._zeros(3))

    def rnea(self, q, qd, qdd):
        """Inverse dynamics ``M qdd + V + G`` (:func:`robotadapt.inverse_dynamics`), shape ``(..., n)``, N m or N."""
        return self._rnea(q, qd, qdd)

    def mass_matrix(self, q):
        """``M(q)`` (:func:`robotadapt.mass_matrix`), shape ``(..., n, n)``."""
        return self._mass_matrix(q)

    def mvg(self, q, qd):
        """``(M, V, G)`` (:func:`robotadapt.mvg`), shapes ``(..., n, n)``, ``(..., n)``, ``(..., n)``."""
        return self._mvg(q, qd)

    def forward_dynamics(self, q, qd, tau):
        """``qdd = M^-1 (tau - V - G)`` (:func:`robotadapt.forward_dynamics`), shape ``(..., n)``."""
        return self._forward_dynamics(q, qd, tau)

    def regressor(self, q, qd, qdd):
        """``Y(q, qd, qdd)`` (:func:`robotadapt.regressor`), shape ``(..., n, n_params)``."""
        return self._regressor(q, qd, qdd)


def compile(model: AbstractModel) -> NativeDynamics:  # noqa: A001 - the public name the API asks for
    """The dynamics of ``model`` as native C functions for calls from Python on NumPy arrays.

    Parameters
    ----------
    model : AbstractModel
        A :class:`~robotadapt.Chain`, constrained or linear-in-parameters model; its current
        parameters are compiled in (build another object for other parameters).

    Returns
    -------
    NativeDynamics
        ``rnea``, ``mass_matrix``, ``mvg``, ``forward_dynamics``, ``regressor``: equal to the
        JAX functions to rounding (``tests/test_native.py``: <= 1e-12 relative).

    Raises
    ------
    CompilerNotFound
        On the first call of a function, without a C compiler (use the JAX functions).

    Examples
    --------
    >>> import numpy as np, robotadapt as ra
    >>> chain = ra.robot("planar_2r")
    >>> native = compile(chain)
    >>> q, qd, qdd = np.array([0.3, -0.2]), np.array([0.1, 0.5]), np.array([1.0, 2.0])
    >>> bool(np.allclose(native.rnea(q, qd, qdd), ra.rnea(chain, q, qd, qdd), rtol=1e-12, atol=0))
    True
    >>> native.mass_matrix(np.zeros((10, 2))).shape
    (10, 2, 2)
    """
    return NativeDynamics(model)
