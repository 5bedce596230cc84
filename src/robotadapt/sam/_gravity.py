"""The SAM's gravity term: the exact gravity basis of the constrained plant and the augmented simple model.

With gravity along ``-z0`` the constrained complex SAM (``robotadapt.sam.complex_model``) has
no gravity torque on ``theta1`` and, in the ``x`` row, the horizontal force (thesis-notes §5)::

    G_r2(x) = theta_g * f_A(x),   f_A(x) = g d(sin theta2)/dx,   theta_g = m1 Lc1 + m2 (R - Lc2)

for ``L1 = L2 = R``: the fixed-height constraint ``R s2 + R s23 = -Z`` makes the link-2 and
payload terms collinear with ``f_A``, so the payload mass drops out. ``f_A`` needs only the
plant's kinematics (``R, Z`` and the elbow branch), not its masses, which is what lets an
adaptive law estimate ``theta_g`` with a single extra column
(:func:`sam_gravity_basis`, :func:`augmented_simple_model`).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping

import equinox as eqx
import jax
import jax.numpy as jnp

from ..dynamics.terms import gravity_vector
from ..model.augmented import AugmentedModel, BasisTerm
from .. import sam
from ._data import GRAVITY_PARAMETER_NAME


class _SinElevationRate(eqx.Module):
    """``g d(sin theta2)/dx`` of the fixed-height constraint, elementwise over ``q (..., 2)``."""

    constraint: sam.FixedHeightConstraint
    g: float

    def __call__(self, q, qd):
        q = jnp.asarray(q, dtype=float)

        def sin_elevation(position):
            return jnp.sin(self.constraint.full_coordinates(position)[..., 1])

        direction = jnp.zeros_like(q).at[..., 1].set(1.0)
        return self.g * jax.jvp(sin_elevation, (q,), (direction,))[1]


def sam_gravity_basis(R: float = sam.R_DEFAULT, Z: float = sam.Z_DEFAULT, branch: str = "elbow_up",
                      g: float = sam.G_DEFAULT, name: str = GRAVITY_PARAMETER_NAME) -> BasisTerm:
    """The exact gravity basis ``f_A(x) = g d(sin theta2)/dx`` on the ``x`` row (N per kg m).

    Parameters
    ----------
    R, Z : float
        Link length ``L1 = L2`` and depth of the hand below the shoulder (m) of the plant.
    branch : {"elbow_up", "elbow_down"}
    g : float
        Gravitational acceleration (m/s^2).
    name : str
        Name of the coefficient (the lumped parameter ``theta_g``, kg m).

    Returns
    -------
    BasisTerm
        ``kind="gravity"`` on coordinate 1 (``x``); ``theta_g * f_A(x)`` is the plant's ``G_r2``.

    Examples
    --------
    >>> import jax.numpy as jnp, robotadapt as ra
    >>> term = sam_gravity_basis()
    >>> plant = ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE)
    >>> q = jnp.array([0.0, 1.0])
    >>> G = ra.gravity_vector(plant, q)
    >>> theta_g = sam_gravity_parameter(ra.sam.TABLE_4_1_TRUE)
    >>> bool(jnp.allclose(theta_g * term.function(q, jnp.zeros(2)), G[1]))
    True
    """
    constraint = sam.FixedHeightConstraint(L1=R, L2=R, Z=Z, branch=branch)
    return BasisTerm(name, 1, _SinElevationRate(constraint, float(g)), "gravity")


@eqx.filter_jit
def _gravity_ratio(plant, term, q):
    return gravity_vector(plant, q)[..., 1] / term.function(q, jnp.zeros_like(q))


def sam_gravity_parameter(params: Mapping[str, float], R: float = sam.R_DEFAULT, Z: float = sam.Z_DEFAULT,
                          branch: str = "elbow_up", x: float = 0.5) -> float:
    """The lumped gravity parameter ``theta_g`` (kg m) of a SAM parameter set: ``G_r2(x) / f_A(x)``.

    Evaluated from the constrained plant's Newton-Euler gravity force at one reach ``x`` (m,
    where ``f_A`` is far from zero); it equals ``m1 Lc1 + m2 (R - Lc2)`` for every ``x``
    (thesis-notes §5): 104.355 kg m for Table 4.1 "True" and ``R = 1.5 m``. The payload
    ``m3`` does not enter.

    Examples
    --------
    >>> import robotadapt as ra
    >>> round(sam_gravity_parameter(ra.sam.TABLE_4_1_TRUE), 6)
    104.355
    """
    key = tuple(sorted((name, float(value)) for name, value in params.items()))
    return _gravity_parameter(key, float(R), float(Z), branch, float(x))


@functools.lru_cache(maxsize=256)
def _gravity_parameter(params: tuple, R: float, Z: float, branch: str, x: float) -> float:
    # Memoised: scenario validation asks for it once per augmented controller, a sweep per run.
    plant = sam.complex_model(dict(params), R=R, Z=Z, branch=branch)
    term = sam_gravity_basis(R, Z, branch)
    return float(_gravity_ratio(plant, term, jnp.array([0.0, x])))


def augmented_simple_model(params: Mapping[str, float] | None = None, *, gravity_nominal: float = 0.0,
                           R: float = sam.R_DEFAULT, Z: float = sam.Z_DEFAULT, branch: str = "elbow_up",
                           g: float = sam.G_DEFAULT) -> AugmentedModel:
    """The thesis's simple model (eq 3.28/3.29) plus the adaptive gravity column ``theta_g f_A(x)``.

    Parameters
    ----------
    params : mapping, optional
        SAM parameters giving the nominal ``P`` (default Table 4.1 "Estimated").
    gravity_nominal : float
        Nominal ``theta_g`` (kg m), e.g. :func:`sam_gravity_parameter` of ``params`` (the arm
        as derived), or 0 for a model that assumes a balanced arm.
    R, Z, branch, g
        The plant's geometry and gravity, as in :func:`sam_gravity_basis`.

    Returns
    -------
    AugmentedModel
        Parameters ``("Izz1+Iyy2", "m1*Lc1^2", "m2", "m3", "theta_g")``.

    Examples
    --------
    >>> import robotadapt as ra
    >>> model = augmented_simple_model(ra.sam.TABLE_4_2_ESTIMATED, gravity_nominal=84.0)
    >>> model.parameter_names
    ('Izz1+Iyy2', 'm1*Lc1^2', 'm2', 'm3', 'theta_g')
    """
    base = sam.simple_parameter_model(params, L2=Z, g=g)
    return AugmentedModel(base, [sam_gravity_basis(R, Z, branch, g)], [float(gravity_nominal)])


def plant_gravity_parameter(plant) -> float:
    """The ``theta_g`` (kg m) of a SAM plant spec's own parameters and geometry; 0 when it has no gravity.

    Parameters
    ----------
    plant : PlantSpec
        A ``sam-complex`` plant (``parameters``, ``R``, ``Z``, ``branch``, ``effective_g``): a balanced
        plant (``effective_g = 0``) has no gravity force to model.

    Examples
    --------
    >>> from robotadapt import config
    >>> round(plant_gravity_parameter(config.load("thesis-case3").plant), 3)
    104.355
    >>> plant_gravity_parameter(config.load("thesis-case3-balanced").plant)
    0.0
    """
    if plant.effective_g == 0.0:
        return 0.0
    return sam_gravity_parameter(dict(plant.parameters), plant.R, plant.Z, plant.branch)
