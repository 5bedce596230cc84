"""The SAM lift-assist manipulator (Olson 2003): the simple RP model and the complex 3R model.

* :func:`simple_chain` -- the controller's model, a revolute-prismatic arm (first Table 2.2),
  coordinates ``(theta1, d2)``.
* :func:`complex_chain` -- the "true" plant, a 3R arm (second Table 2.2, really Table 2.3),
  coordinates ``(theta1, theta2, theta3)``.
* :func:`complex_model` -- the 3R arm constrained to horizontal end-effector motion at a
  fixed depth ``Z`` below the shoulder, in the simple model's coordinates ``(theta1, x)``.

Conventions follow ``docs/thesis-notes.md``: z0 up, gravity ``(0, 0, -g)``; bodies are
attached to DH frames with diagonal inertias about their COM; the 3R COM offsets lie along
the links (erratum 6). Parameter mappings use the Table 4.1 names ``m1, m2, m3, Lc1, Lc2,
Iyy1, Izz1, Iyy2, Izz2`` and optionally ``Ixx1, Ixx2`` and the payload inertia ``Ixx3, Iyy3,
Izz3`` (default 0).

**Assumption.** The thesis never gives the 3R link length. We use ``R = L1 = L2 = 1.5 m``
(the reasoning is in ``docs/thesis-notes.md`` §3) and the thesis's ``Z = 1.372 m``; both are
parameters of every function.
"""

from __future__ import annotations

import functools

import math
from collections.abc import Mapping

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)
from ..dynamics.terms import mvg, regressor
from ..errors import ModelError
from ..model.chain import Chain, Link
from ..model.constrained import AbstractConstraint, ConstrainedModel
from ..model.linear import LinearParameterModel
from ._data import BRANCHES, G_DEFAULT, R_DEFAULT, SIMPLE_PARAMETER_NAMES, TABLE_4_1_ESTIMATED, Z_DEFAULT, resolve_parameters

# Eager (op-by-op) evaluation of the constrained model is slow; the public functions compile once.
_mvg = eqx.filter_jit(mvg)
_regressor = eqx.filter_jit(regressor)

def _diag(a, b, c):
    return jnp.diag(jnp.stack([jnp.asarray(a, dtype=float), jnp.asarray(b, dtype=float), jnp.asarray(c, dtype=float)]))


def simple_chain(params: Mapping[str, float], L2: float = Z_DEFAULT, g: float = G_DEFAULT) -> Chain:
    """The simple RP model of the SAM (first Table 2.2), coordinates ``(theta1, d2)``.

    Parameters
    ----------
    params : mapping
        SAM parameters (Table 4.1 names); link 1 carries ``m1, Lc1, I*1``, link 2 ``m2, Lc2,
        I*2`` and the payload frame {3} the point mass ``m3`` (plus ``I*3`` if given).
    L2 : float
        Vertical drop of the payload frame below frame {2} (m); it does not enter the dynamics.
    g : float
        Gravitational acceleration (m/s^2), acting along ``-z0``.

    Returns
    -------
    Chain
        Link 1: revolute about the vertical, ``theta_1 + 90 deg``; link 2: prismatic, radial;
        link 3: fixed payload frame. The dynamics are eq 2.8/2.9.
    """
    p = resolve_parameters(params)
    return Chain(
        [
            Link(theta=np.pi / 2, joint="revolute", mass=p["m1"], com=[0.0, -p["Lc1"], 0.0],
                 inertia=_diag(p["Ixx1"], p["Iyy1"], p["Izz1"]), name="1"),
            Link(alpha=np.pi / 2, joint="prismatic", mass=p["m2"], com=[0.0, -p["Lc2"], 0.0],
                 inertia=_diag(p["Ixx2"], p["Iyy2"], p["Izz2"]), name="2"),
            Link(alpha=-np.pi / 2, d=-L2, joint="fixed", mass=p["m3"],
                 inertia=_diag(p["Ixx3"], p["Iyy3"], p["Izz3"]), name="payload"),
        ],
        gravity=(0.0, 0.0, -g),
    )


def complex_chain(params: Mapping[str, float], R: float = R_DEFAULT, g: float = G_DEFAULT,
                  L1: float | None = None, L2: float | None = None) -> Chain:
    """The complex 3R model of the SAM (Table 2.3), coordinates ``(theta1, theta2, theta3)``.

    Frame {1} (the turntable) is massless; frame {2} carries arm link 1 (``m1``, COM
    ``[Lc1, 0, 0]``), frame {3} arm link 2 (``m2``, COM ``[Lc2, 0, 0]``) and the fixed frame
    {4} at the end of link 2 the payload ``m3``. ``theta2`` is the elevation of link 1 above
    the horizontal. ``L1`` and ``L2`` default to ``R``.
    """
    p = resolve_parameters(params)
    L1 = R if L1 is None else L1
    L2 = R if L2 is None else L2
    return Chain(
        [
            Link(joint="revolute", name="turntable"),
            Link(alpha=np.pi / 2, joint="revolute", mass=p["m1"], com=[p["Lc1"], 0.0, 0.0],
                 inertia=_diag(p["Ixx1"], p["Iyy1"], p["Izz1"]), name="1"),
            Link(a=L1, joint="revolute", mass=p["m2"], com=[p["Lc2"], 0.0, 0.0],
                 inertia=_diag(p["Ixx2"], p["Iyy2"], p["Izz2"]), name="2"),
            Link(a=L2, joint="fixed", mass=p["m3"], inertia=_diag(p["Ixx3"], p["Iyy3"], p["Izz3"]),
                 name="payload"),
        ],
        gravity=(0.0, 0.0, -g),
    )


class FixedHeightConstraint(AbstractConstraint):
    """The SAM's constraint: horizontal reach ``x`` at a fixed depth ``Z`` below the shoulder.

    Maps ``(theta1, x)`` to ``(theta1, theta2, theta3)`` by the two-link inverse kinematics
    of eq 2.26 (corrected, erratum 14), valid for any ``L1, L2``::

        S = sqrt(x^2 + Z^2),  cos theta3 = (S^2 - L1^2 - L2^2) / (2 L1 L2)
        theta3 = -b acos(.),  theta2 = atan2(-Z, x) - atan2(L2 s3, L1 + L2 c3)

    with ``b = +1`` for the elbow-up branch (``theta3 < 0``, the SAM's) and ``-1`` for elbow
    down. Velocities and accelerations (eqs 2.31 and 2.35, the latter corrected, erratum 16)
    follow by differentiation in :class:`~robotadapt.ConstrainedModel`.

    Parameters
    ----------
    L1, L2 : float
        Link lengths (m).
    Z : float
        Depth of the end effector below the joint-2 axis (m).
    branch : {"elbow_up", "elbow_down"}
    singularity_tolerance : float
        Smallest ``|sin theta3|`` accepted; nearer the stretched pose the reduced mass grows
        as ``1 / sin^2 theta3`` and the configuration is rejected.
    """

    L1: float
    L2: float
    Z: float
    branch: str = "elbow_up"
    singularity_tolerance: float = 0.05

    def __check_init__(self):
        if self.branch not in BRANCHES:
            raise ModelError(f"branch must be one of {tuple(BRANCHES)}, got {self.branch!r}")
        for name in ("L1", "L2"):
            if not float(getattr(self, name)) > 0:
                raise ModelError(f"{name} must be a positive length in m, got {getattr(self, name)!r}")
        if not 0.0 < self.singularity_tolerance < 1.0:
            raise ModelError(f"singularity_tolerance must lie in (0, 1), got {self.singularity_tolerance!r}")

    @property
    def coordinate_names(self):
        return ("theta1", "x")

    @property
    def coordinate_kinds(self):
        return ("revolute", "prismatic")

    def _cos_elbow(self, x):
        return (x**2 + self.Z**2 - self.L1**2 - self.L2**2) / (2.0 * self.L1 * self.L2)

    def full_coordinates(self, q):
        theta1, x = q[..., 0], q[..., 1]
        theta3 = -BRANCHES[self.branch] * jnp.arccos(self._cos_elbow(x))
        theta2 = jnp.arctan2(-self.Z, x) - jnp.arctan2(self.L2 * jnp.sin(theta3), self.L1 + self.L2 * jnp.cos(theta3))
        theta2 = jnp.arctan2(jnp.sin(theta2), jnp.cos(theta2))
        return jnp.stack([theta1, theta2, theta3], axis=-1)

    def validity_margin(self, q):
        cos_elbow = self._cos_elbow(q[..., 1])
        return jnp.sqrt(jnp.clip(1.0 - cos_elbow**2, 0.0, None)) - self.singularity_tolerance

    def x_range(self) -> tuple[float, float]:
        """``(x_min, x_max)`` (m): the ``|x|`` at depth ``Z`` where ``|sin theta3|`` is at least the tolerance.

        Examples
        --------
        >>> c = FixedHeightConstraint(L1=1.0, L2=1.0, Z=1.0)
        >>> [round(v, 4) for v in c.x_range()]
        [0.0, 1.7313]
        """
        cos_limit = math.sqrt(1.0 - self.singularity_tolerance**2)
        squares = [self.L1**2 + self.L2**2 + sign * 2.0 * self.L1 * self.L2 * cos_limit - self.Z**2
                   for sign in (-1.0, 1.0)]
        return math.sqrt(max(squares[0], 0.0)), math.sqrt(max(squares[1], 0.0))

    def check(self, q) -> None:
        x = np.asarray(q, dtype=float)[..., 1]
        reach = self.L1 + self.L2
        span = np.sqrt(x**2 + self.Z**2)
        cos_elbow = np.asarray(self._cos_elbow(x))
        low, high = self.x_range()
        usable = (f"keep {low:.4g} m <= |x| <= {high:.4g} m (the reachable range with |sin theta3| >= "
                  f"{self.singularity_tolerance})")
        if np.any(~np.isfinite(x)):
            bad = float(np.ravel(x)[np.argmax(~np.isfinite(np.ravel(x)))])
            raise ModelError(f"x = {bad!r} m is not a finite reach; {usable}")
        if np.any(np.abs(cos_elbow) >= 1.0):
            bad = float(np.ravel(x)[np.argmax(np.ravel(np.abs(cos_elbow)))])
            raise ModelError(
                f"x = {bad!r} m is unreachable: the hand would be S = {float(np.sqrt(bad**2 + self.Z**2)):.4f} m "
                f"from the shoulder, but the arm reaches only between |L1 - L2| = {abs(self.L1 - self.L2)} m "
                f"and L1 + L2 = {reach} m at depth Z = {self.Z} m; {usable}"
            )
        sin_elbow = np.sqrt(1.0 - cos_elbow**2)
        if np.any(sin_elbow < self.singularity_tolerance):
            index = int(np.argmin(np.ravel(sin_elbow)))
            raise ModelError(
                f"x = {float(np.ravel(x)[index])!r} m (S = {float(np.ravel(span)[index]):.4f} m) is within the "
                f"singularity tolerance of the stretched arm: |sin theta3| = {float(np.ravel(sin_elbow)[index]):.4f} "
                f"< {self.singularity_tolerance}; keep x where the elbow is bent, {low:.4g} m <= |x| <= "
                f"{high:.4g} m (or lower singularity_tolerance)"
            )


def complex_model(params: Mapping[str, float], R: float = R_DEFAULT, Z: float = Z_DEFAULT,
                  branch: str = "elbow_up", g: float = G_DEFAULT) -> ConstrainedModel:
    """The 3R SAM constrained to fixed height, in coordinates ``(theta1, x)`` (the "true" plant).

    Examples
    --------
    >>> import robotadapt as ra
    >>> plant = ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE)
    >>> plant.coordinate_names
    ('theta1', 'x')
    """
    return ConstrainedModel(complex_chain(params, R=R, g=g), FixedHeightConstraint(L1=R, L2=R, Z=Z, branch=branch))


def simple_parameters(params: Mapping[str, float]) -> np.ndarray:
    """The lumped parameters ``P = [Izz1 + Iyy2, m1 Lc1^2, m2, m3]`` of eq 3.28 from a SAM mapping."""
    p = resolve_parameters(params)
    return np.array([p["Izz1"] + p["Iyy2"], p["m1"] * p["Lc1"] ** 2, p["m2"], p["m3"]])


def simple_parameter_model(params: Mapping[str, float] | None = None, L2: float = Z_DEFAULT,
                           g: float = G_DEFAULT) -> LinearParameterModel:
    """The simple model with the thesis's lumped parameters ``P`` of eq 3.28.

    ``P[0] = Izz1 + Iyy2`` and ``P[1] = m1 Lc1^2`` both enter as the vertical inertia of link 1
    about its joint; ``P[2] = m2`` and ``P[3] = m3`` as point masses at frames {2} and {3}.
    Every other inertial parameter of the RP chain has no effect on its joint forces
    (the COM offsets are vertical), so they are fixed at zero. The regressor is eq 3.29 and
    ``M, V, G`` are eq 2.9.

    Parameters
    ----------
    params : mapping, optional
        SAM parameters giving the nominal ``P``; default Table 4.1 "Estimated".
    """
    params = TABLE_4_1_ESTIMATED if params is None else params
    nominal = tuple(float(v) for v in simple_parameters(params))
    return _simple_parameter_model(nominal, float(L2), float(g))


@functools.lru_cache(maxsize=64)
def _simple_parameter_model(nominal: tuple, L2: float, g: float) -> LinearParameterModel:
    """:func:`simple_parameter_model` of the nominal ``P`` (a tuple): built once per value, since the
    map's Jacobian costs ~20 ms of eager JAX and a sweep builds a controller per point (the
    model is immutable, so sharing it is safe)."""
    template = simple_chain(TABLE_4_1_ESTIMATED, L2=L2, g=g)

    def to_base(p):
        zeros = jnp.zeros(10)
        link1 = zeros.at[9].set(p[0] + p[1])          # Izz about frame {1}'s origin
        link2 = zeros.at[0].set(p[2])                 # mass of link 2
        payload = zeros.at[0].set(p[3])               # payload mass
        return jnp.concatenate([link1, link2, payload])

    return LinearParameterModel.from_function(template, SIMPLE_PARAMETER_NAMES, np.asarray(nominal), to_base)


def _concrete_vector(value, n, name):
    array = np.asarray(value, dtype=float)
    if array.shape != (n,):
        raise ModelError(f"{name} must have shape ({n},), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ModelError(f"{name} must be finite, got {array.tolist()}")
    return array


def simple_mvg(q, qd, params: Mapping[str, float]):
    """``(M, V, G)`` of the simple model, eq 2.9, with ``q = (theta1, d2)``.

    Returns
    -------
    tuple of jax.Array
        ``M`` (2, 2), ``V`` (2,) and ``G`` (2,), SI units.
    """
    q = _concrete_vector(q, 2, "q")
    qd = _concrete_vector(qd, 2, "qd")
    return _mvg(simple_chain(params), q, qd)


def complex_joint_mvg(theta, theta_d, params: Mapping[str, float], R: float = R_DEFAULT):
    """``(M, V, G)`` of the unconstrained 3R model (Appendix "Initial Results", corrected).

    ``theta = (theta1, theta2, theta3)``; returns shapes (3, 3), (3,), (3,).
    """
    theta = _concrete_vector(theta, 3, "theta")
    theta_d = _concrete_vector(theta_d, 3, "theta_d")
    return _mvg(complex_chain(params, R=R), theta, theta_d)


def complex_mvg(q, qd, params: Mapping[str, float], R: float = R_DEFAULT, Z: float = Z_DEFAULT,
                branch: str = "elbow_up"):
    """``(M, V, G)`` of the constrained 3R model in ``q = (theta1, x)`` (Appendix "Final Results").

    Raises
    ------
    ModelError
        If ``x`` is unreachable at depth ``Z`` or too near the stretched singularity.
    """
    q = _concrete_vector(q, 2, "q")
    qd = _concrete_vector(qd, 2, "qd")
    model = complex_model(params, R=R, Z=Z, branch=branch)
    model.constraint.check(q)
    return _mvg(model, q, qd)


def simple_regressor(q, qd, qdd):
    """The regressor ``Y`` (2 x 4) of eq 3.29 with ``Y P = tau`` for ``P`` of eq 3.28."""
    q = _concrete_vector(q, 2, "q")
    qd = _concrete_vector(qd, 2, "qd")
    qdd = _concrete_vector(qdd, 2, "qdd")
    return _regressor(simple_parameter_model(), q, qd, qdd)
