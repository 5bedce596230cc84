"""Linear-in-parameters models: a user's parameter vector mapped into a base model's."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ModelError
from .base import WrappedModel


class LinearParameterModel(WrappedModel):
    """A model whose parameters ``p`` enter the base model's through an affine map.

    The base model's parameter vector is ``pi = matrix @ p + offset``. Because the base
    dynamics are linear in ``pi``, this model's are affine in ``p``::

        tau = Y_p(q, qd, qdd) p + tau_0,   Y_p = Y_pi matrix,   tau_0 = Y_pi offset

    This is how a controller's model with a few lumped, identifiable parameters (the
    thesis's eq 3.28) is stated once and gets ``M(q; p)``, ``V(q, qd; p)``, ``G(q; p)`` and
    the regressor ``Y_p`` automatically.

    Parameters
    ----------
    base : AbstractModel
        The model whose parameters are mapped, e.g. a :class:`~robotadapt.Chain`.
    names : sequence of str
        One name per entry of ``p``.
    values : array_like, shape (k,)
        The nominal ``p``; :attr:`parameters`.
    matrix : array_like, shape (n_base_params, k)
    offset : array_like, shape (n_base_params,)

    See Also
    --------
    LinearParameterModel.from_function : build ``matrix`` and ``offset`` from a function.
    """

    values: jax.Array
    matrix: jax.Array
    offset: jax.Array
    names: tuple[str, ...] = eqx.field(static=True)

    def __init__(self, base, names: Sequence[str], values, matrix, offset):
        self.base = base
        self.names = tuple(names)
        self.values = jnp.asarray(values, dtype=float)
        self.matrix = jnp.asarray(matrix, dtype=float)
        self.offset = jnp.asarray(offset, dtype=float)
        n_base, k = base.parameters.shape[0], len(self.names)
        if len(set(self.names)) != k:
            raise ModelError(f"parameter names must be unique, got {self.names}")
        if self.values.shape != (k,):
            raise ModelError(f"values must have shape ({k},) for names {self.names}, got {self.values.shape}")
        if self.matrix.shape != (n_base, k):
            raise ModelError(f"matrix must have shape ({n_base}, {k}), got {self.matrix.shape}")
        if self.offset.shape != (n_base,):
            raise ModelError(f"offset must have shape ({n_base},), got {self.offset.shape}")

    @classmethod
    def from_function(cls, base, names: Sequence[str], values, to_base: Callable):
        """Build the affine map from a function ``p -> base parameters``.

        ``to_base`` must be affine in ``p`` (it is checked at two random points). Its
        Jacobian gives ``matrix`` and ``to_base(0)`` gives ``offset``.

        Examples
        --------
        >>> import robotadapt as ra
        >>> model = ra.sam.simple_parameter_model(ra.sam.TABLE_4_1_ESTIMATED)
        >>> model.parameter_names
        ('Izz1+Iyy2', 'm1*Lc1^2', 'm2', 'm3')
        """
        values = jnp.asarray(values, dtype=float)
        matrix = jax.jacfwd(to_base)(values)
        offset = to_base(jnp.zeros_like(values))
        rng = np.random.default_rng(0)
        for _ in range(2):
            probe = jnp.asarray(rng.normal(size=values.shape) * (1.0 + np.abs(values)))
            if not np.allclose(to_base(probe), matrix @ probe + offset, rtol=1e-9, atol=1e-9):
                raise ModelError(
                    "to_base is not affine in the parameters: to_base(p) differs from "
                    "J p + to_base(0) at a probe point; a linear-in-parameters model needs an affine map"
                )
        return cls(base, names, values, matrix, offset)

    @property
    def parameters(self):
        return self.values

    @property
    def parameter_names(self):
        return self.names

    def base_parameters(self, params=None):
        """The base model's parameters ``matrix @ p + offset`` for ``p`` (default :attr:`parameters`)."""
        params = self.values if params is None else jnp.asarray(params, dtype=float)
        return self.matrix @ params + self.offset

    def with_values(self, values):
        """A copy with other nominal values ``p``."""
        return eqx.tree_at(lambda m: m.values, self, jnp.asarray(values, dtype=float))

    def inverse_dynamics_with(self, params, q, qd, qdd, *, gravity: bool = True):
        return self.base.inverse_dynamics_with(self.base_parameters(params), q, qd, qdd, gravity=gravity)
