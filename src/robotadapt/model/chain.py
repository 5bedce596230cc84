"""Serial manipulators described by modified (Craig) Denavit-Hartenberg tables."""

from __future__ import annotations

from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ModelError
from .base import AbstractModel
from .inertia import PARAMETER_NAMES, check_inertia, inertial_vector

JOINT_KINDS = ("revolute", "prismatic", "fixed")


def _is_concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


class Link(eqx.Module):
    """One row of a modified-DH table and the rigid body attached to its frame.

    The transform from frame {i-1} to frame {i} is
    ``RotX(alpha) TransX(a) RotZ(theta) TransZ(d)`` (Craig eq 3.6), so ``a`` and ``alpha``
    are Craig's ``a_{i-1}`` and ``alpha_{i-1}``. A revolute joint variable adds to
    ``theta``, a prismatic one to ``d``; a ``"fixed"`` row is a rigid frame (a tool or
    payload frame) with no joint variable.

    Parameters
    ----------
    a : float
        Link length ``a_{i-1}`` (m).
    alpha : float
        Link twist ``alpha_{i-1}`` (rad).
    d : float
        Link offset ``d_i`` (m); the joint variable is added for a prismatic joint.
    theta : float
        Joint angle offset ``theta_i`` (rad); the joint variable is added for a revolute joint.
    joint : {"revolute", "prismatic", "fixed"}
        Joint kind.
    mass : float
        Mass of the body attached to frame {i} (kg), ``>= 0``.
    com : array_like, shape (3,)
        Its centre of mass in frame {i} (m).
    inertia : array_like, shape (3, 3)
        Its inertia about the COM in frame {i}'s axes (kg m^2): symmetric, positive
        semidefinite, principal moments obeying the triangle inequality.
    name : str
        Label used in messages and symbolic output.

    Examples
    --------
    >>> import numpy as np
    >>> Link(a=0.5, alpha=0.0, joint="revolute", mass=2.0, com=[0.25, 0, 0],
    ...      inertia=np.diag([0.0, 0.04, 0.04])).joint
    'revolute'
    """

    a: jax.Array
    alpha: jax.Array
    d: jax.Array
    theta: jax.Array
    mass: jax.Array
    com: jax.Array
    inertia: jax.Array
    joint: str = eqx.field(static=True)
    name: str = eqx.field(static=True)

    def __init__(
        self,
        a=0.0,
        alpha=0.0,
        d=0.0,
        theta=0.0,
        joint: str = "revolute",
        mass=0.0,
        com=(0.0, 0.0, 0.0),
        inertia=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
        name: str = "",
    ):
        what = f"link {name!r}" if name else "link"
        if joint not in JOINT_KINDS:
            raise ModelError(f"{what}: joint must be one of {JOINT_KINDS}, got {joint!r}")
        self.joint = joint
        self.name = name
        for field, value in (("a", a), ("alpha", alpha), ("d", d), ("theta", theta), ("mass", mass)):
            array = jnp.asarray(value, dtype=float)
            if array.shape != ():
                raise ModelError(f"{what}: {field} must be a scalar, got shape {array.shape}")
            if _is_concrete(array) and not np.isfinite(array):
                raise ModelError(f"{what}: {field} must be finite, got {value!r}")
            setattr(self, field, array)
        if _is_concrete(self.mass) and float(self.mass) < 0.0:
            raise ModelError(f"{what}: mass must be >= 0 kg, got {float(self.mass)!r}")
        self.com = jnp.asarray(com, dtype=float)
        if self.com.shape != (3,):
            raise ModelError(f"{what}: com must have shape (3,), got {self.com.shape}")
        self.inertia = jnp.asarray(inertia, dtype=float)
        if _is_concrete(self.inertia):
            check_inertia(self.inertia, what=what)
        elif self.inertia.shape != (3, 3):
            raise ModelError(f"{what}: inertia must have shape (3, 3), got {self.inertia.shape}")

    @property
    def inertial_parameters(self) -> jax.Array:
        """The body's standard 10-vector, see :func:`robotadapt.model.inertia.inertial_vector`."""
        return inertial_vector(self.mass, self.com, self.inertia)


class Chain(AbstractModel):
    """A serial chain of modified-DH links with a uniform gravity field.

    Parameters
    ----------
    links : sequence of Link
        From the base outwards; link ``i`` carries frame {i+1} (frame {0} is the base).
    gravity : array_like, shape (3,)
        Gravitational acceleration in the base frame (m/s^2). The default points along
        ``-z0``, the thesis's convention (z0 up).

    Notes
    -----
    The coordinates are the joint variables of the non-fixed links, in order. The model's
    :attr:`parameters` are the links' standard inertial parameters, 10 per link (fixed
    links included), see :func:`inertial_parameters`.

    Examples
    --------
    A planar two-link arm in the horizontal plane (gravity along -z does no work):

    >>> import numpy as np
    >>> rod = dict(joint="revolute", mass=1.0, com=[0.5, 0, 0], inertia=np.diag([0, 1/12, 1/12]))
    >>> arm = Chain([Link(**rod), Link(a=1.0, **rod)])
    >>> arm.n_dof, arm.coordinate_names
    (2, ('q1', 'q2'))
    """

    links: tuple[Link, ...]
    gravity: jax.Array

    def __init__(self, links: Sequence[Link], gravity=(0.0, 0.0, -9.81)):
        links = tuple(links)
        if not links:
            raise ModelError("a Chain needs at least one link, got none")
        for index, link in enumerate(links):
            if not isinstance(link, Link):
                raise ModelError(f"links[{index}] must be a robotadapt.Link, got {type(link).__name__}")
        if all(link.joint == "fixed" for link in links):
            raise ModelError("a Chain needs at least one revolute or prismatic joint; all links are fixed")
        self.links = links
        self.gravity = jnp.asarray(gravity, dtype=float)
        if self.gravity.shape != (3,):
            raise ModelError(f"gravity must have shape (3,), got {self.gravity.shape}")

    @property
    def n_links(self) -> int:
        return len(self.links)

    @property
    def joint_kinds(self) -> tuple[str, ...]:
        """Joint kind of every link, fixed ones included."""
        return tuple(link.joint for link in self.links)

    @property
    def n_dof(self) -> int:
        return sum(kind != "fixed" for kind in self.joint_kinds)

    @property
    def coordinate_kinds(self) -> tuple[str, ...]:
        return tuple(kind for kind in self.joint_kinds if kind != "fixed")

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return tuple(f"q{k + 1}" for k in range(self.n_dof))

    @property
    def parameters(self) -> jax.Array:
        return inertial_parameters(self)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(
            f"{name}_{link.name or index + 1}"
            for index, link in enumerate(self.links)
            for name in PARAMETER_NAMES
        )

    def inverse_dynamics_with(self, params, q, qd, qdd, *, gravity: bool = True):
        from ..dynamics.rnea import rnea_with_parameters

        return rnea_with_parameters(self, params, q, qd, qdd, gravity=gravity)


def inertial_parameters(chain: Chain) -> jax.Array:
    """Standard inertial parameters of every link, link by link.

    Returns
    -------
    jax.Array, shape (10 * n_links,)
        Per link ``(m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)``, inertia about the
        link frame's origin (kg, kg m, kg m^2). ``regressor(chain, ...) @ inertial_parameters(chain)``
        equals ``rnea(chain, ...)``.
    """
    return jnp.concatenate([link.inertial_parameters for link in chain.links])
