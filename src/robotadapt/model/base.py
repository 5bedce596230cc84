"""The model interface every dynamics algorithm and controller works with."""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp


class AbstractModel(eqx.Module):
    """A rigid-body model ``tau = M(q) qdd + V(q, qd) + G(q)`` that is linear in its parameters.

    A model is an immutable pytree: its structure (number of coordinates, joint kinds,
    names) is static and its numbers are array leaves, so a model can be passed through
    ``jit``, batched with ``vmap`` and differentiated. Algorithms never modify a model; a
    new parameter value is a new model (``eqx.tree_at``) or the ``params`` argument of the
    free functions in :mod:`robotadapt.dynamics`.

    Subclasses implement :meth:`inverse_dynamics_with`; every other quantity (mass matrix,
    Coriolis and gravity vectors, forward dynamics, regressor) is derived from it once, in
    :mod:`robotadapt.dynamics.terms`.
    """

    @property
    @abc.abstractmethod
    def n_dof(self) -> int:
        """Number of generalized coordinates."""

    @property
    @abc.abstractmethod
    def coordinate_names(self) -> tuple[str, ...]:
        """One name per coordinate, e.g. ``("theta1", "x")``."""

    @property
    @abc.abstractmethod
    def coordinate_kinds(self) -> tuple[str, ...]:
        """``"revolute"`` (rad, generalized force in N m) or ``"prismatic"`` (m, N) per coordinate."""

    @property
    @abc.abstractmethod
    def parameters(self) -> jax.Array:
        """The model's own parameter vector, shape ``(n_params,)``; dynamics are affine in it."""

    @property
    @abc.abstractmethod
    def parameter_names(self) -> tuple[str, ...]:
        """One name per entry of :attr:`parameters`."""

    def validity_margin(self, q) -> jax.Array:
        """Positive where ``q`` (shape ``(..., n_dof)``) lies in the model's valid region, shape ``(...)``.

        Unbounded models return ones; a constrained model reports its constraint's margin
        (e.g. distance from the stretched-arm singularity). The simulator stops a run where
        the plant's margin is not positive.
        """
        return jnp.ones(jnp.shape(q)[:-1])

    @abc.abstractmethod
    def inverse_dynamics_with(self, params, q, qd, qdd, *, gravity: bool = True) -> jax.Array:
        """Generalized forces for the motion ``(q, qd, qdd)`` with parameters ``params``.

        Parameters
        ----------
        params : jax.Array, shape (n_params,)
            Parameter vector in the order of :attr:`parameter_names`.
        q, qd, qdd : jax.Array, shape (..., n_dof)
            Coordinates, velocities and accelerations; leading dimensions broadcast.
        gravity : bool
            Include gravity. ``False`` gives ``M qdd + V``.

        Returns
        -------
        jax.Array, shape (..., n_dof)
            ``M(q) qdd + V(q, qd) [+ G(q)]`` (N m for revolute, N for prismatic coordinates).
        """


class WrappedModel(AbstractModel):
    """A model built on another one, ``base``, with the same coordinates and valid region.

    Subclasses (a reparameterisation, added basis terms) change only the parameters and the
    forces; coordinates, their names and kinds and the validity margin are ``base``'s.
    """

    base: AbstractModel

    @property
    def n_dof(self):
        return self.base.n_dof

    @property
    def coordinate_names(self):
        return self.base.coordinate_names

    @property
    def coordinate_kinds(self):
        return self.base.coordinate_kinds

    def validity_margin(self, q):
        return self.base.validity_margin(q)
