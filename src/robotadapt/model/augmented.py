"""Augmented models: a base model plus user basis terms adapted with its parameters.

A simple model can absorb dynamics it lacks by adding generalized-force terms that are
linear in new parameters::

    tau = tau_base(q, qd, qdd; p) + sum_k theta_k b_k(q, qd)

Each :class:`BasisTerm` says where its force belongs, so that ``M``, ``V`` and ``G`` stay
meaningful: ``"gravity"`` terms depend on ``q`` only and are part of ``G`` (a bias force, a
gravity force), ``"velocity"`` terms vanish at rest and are part of ``V`` (friction).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp

from ..errors import ModelError
from .base import AbstractModel, WrappedModel

TERM_KINDS = ("gravity", "velocity")


class BasisTerm(eqx.Module):
    """One adaptive force term ``theta * b(q, qd)`` acting on one coordinate.

    Parameters
    ----------
    name : str
        Parameter name of ``theta`` (unique within the model).
    coordinate : int
        Index of the coordinate the force acts on.
    function : callable
        ``b(q, qd) -> (...)`` for ``q, qd`` of shape ``(..., n_dof)``; must be jax-traceable
        and act elementwise over leading dimensions.
    kind : {"gravity", "velocity"}
        ``"gravity"``: depends on ``q`` only, enters ``G``. ``"velocity"``: zero at rest, enters ``V``.
    """

    name: str = eqx.field(static=True)
    coordinate: int = eqx.field(static=True)
    function: Callable = eqx.field(static=True)
    kind: str = eqx.field(static=True, default="gravity")

    def __check_init__(self):
        if self.kind not in TERM_KINDS:
            raise ModelError(f"basis term {self.name!r}: kind must be one of {TERM_KINDS}, got {self.kind!r}")


def constant_force(coordinate: int, name: str | None = None) -> BasisTerm:
    """A constant bias force (N or N m) on one coordinate, part of ``G``."""
    return BasisTerm(name or f"bias_{coordinate + 1}", coordinate,
                     lambda q, qd: jnp.ones(jnp.shape(q)[:-1]), "gravity")


def viscous_friction(coordinate: int, name: str | None = None) -> BasisTerm:
    """Viscous friction ``b qd_j`` (coefficient in N s/m or N m s/rad), part of ``V``."""
    return BasisTerm(name or f"viscous_{coordinate + 1}", coordinate, lambda q, qd: qd[..., coordinate], "velocity")


def coulomb_friction(coordinate: int, smoothing: float = 1e-2, name: str | None = None) -> BasisTerm:
    """Coulomb friction ``f_c tanh(qd_j / smoothing)``, part of ``V``.

    ``smoothing`` (units of ``qd_j``) replaces the sign function by a smooth one so the
    dynamics stay differentiable and integrable with a fixed step.
    """
    return BasisTerm(name or f"coulomb_{coordinate + 1}", coordinate,
                     lambda q, qd: jnp.tanh(qd[..., coordinate] / smoothing), "velocity")


class AugmentedModel(WrappedModel):
    """``base`` plus adaptive basis terms; parameters are ``base.parameters`` then the terms'.

    Parameters
    ----------
    base : AbstractModel
    terms : sequence of BasisTerm
    values : array_like, shape (len(terms),)
        Nominal coefficients of the terms.

    Examples
    --------
    >>> import robotadapt as ra
    >>> from robotadapt.model.augmented import AugmentedModel, constant_force
    >>> model = AugmentedModel(ra.sam.simple_parameter_model(), [constant_force(1, "Fx_bias")], [0.0])
    >>> model.parameter_names[-1]
    'Fx_bias'
    """

    terms: tuple[BasisTerm, ...]
    values: jax.Array

    def __init__(self, base: AbstractModel, terms: Sequence[BasisTerm], values):
        self.base = base
        self.terms = tuple(terms)
        self.values = jnp.asarray(values, dtype=float)
        if self.values.shape != (len(self.terms),):
            raise ModelError(f"values must have shape ({len(self.terms)},), one per basis term, got {self.values.shape}")
        names = base.parameter_names + tuple(term.name for term in self.terms)
        if len(set(names)) != len(names):
            raise ModelError(f"parameter names must be unique, got {names}")
        for term in self.terms:
            if not 0 <= term.coordinate < base.n_dof:
                raise ModelError(f"basis term {term.name!r} acts on coordinate {term.coordinate}, "
                                 f"but the model has coordinates 0..{base.n_dof - 1}")

    @property
    def parameters(self):
        return jnp.concatenate([self.base.parameters, self.values])

    @property
    def parameter_names(self):
        return self.base.parameter_names + tuple(term.name for term in self.terms)

    def inverse_dynamics_with(self, params, q, qd, qdd, *, gravity: bool = True):
        n_base = self.base.parameters.shape[0]
        tau = self.base.inverse_dynamics_with(params[:n_base], q, qd, qdd, gravity=gravity)
        q = jnp.asarray(q, dtype=float)
        qd = jnp.broadcast_to(jnp.asarray(qd, dtype=float), jnp.broadcast_shapes(jnp.shape(q), jnp.shape(qd)))
        q = jnp.broadcast_to(q, qd.shape)
        for index, term in enumerate(self.terms):
            if term.kind == "gravity" and not gravity:
                continue
            force = params[n_base + index] * term.function(q, qd)
            tau = tau.at[..., term.coordinate].add(jnp.broadcast_to(force, tau.shape[:-1]))
        return tau
