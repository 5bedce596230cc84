"""Recursive Newton-Euler inverse dynamics for serial chains.

Craig's outward/inward recursion (Introduction to Robotics, eqs 6.45-6.53), which is what
the thesis's eqs 2.2-2.4 intend once their index typos are fixed (see
``docs/thesis-notes.md`` errata 1-3): velocities use frame {i+1}'s own angular velocity,
a prismatic joint's generalized force is ``f . axis`` rather than ``n . axis``, and gravity
enters as a base acceleration ``dv_0 = -g``.

Each link is placed on its parent by one of two geometries, both handled by the same
recursion:

* a modified-DH row ``(a, alpha, d, theta)``: ``RotX(alpha) TransX(a) RotZ(theta) TransZ(d)``,
  the joint moving about / along the new frame's ``z`` axis (Craig eq 3.6);
* a :class:`Placement` ``(rotation, translation, axis)``: a fixed transform (URDF's
  ``<origin xyz rpy>``) followed by a rotation about, or a translation along, the unit
  ``axis`` given in the link's own frame (URDF's ``<axis>``).

The body terms are written in the standard inertial parameters ``pi`` (mass, first moment
``h = m c`` and inertia ``I_o`` about the frame origin), in which they are linear::

    f = m dv + dw x h + w x (w x h)
    n = I_o dw + w x (I_o w) + h x dv

so the regressor is the exact Jacobian of this same function with respect to ``pi``.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from . import _scalar3 as v3
from ..model._coordinates import as_coordinates, stack_last

_JOINT_AXIS = (0.0, 0.0, 1.0)


class Placement(NamedTuple):
    """A link's placement on its parent by a fixed transform, then a joint motion about an axis.

    The link frame is ``T = [rotation, translation] Motion(q)``, with ``Motion(q)`` a rotation
    by ``q`` about ``axis`` (revolute), a translation by ``q`` along it (prismatic) or the
    identity (fixed), so ``axis`` has the same coordinates in the parent's joint frame and in
    the link frame.

    Attributes
    ----------
    rotation : 3x3 tuple of scalars
        The fixed rotation, the new frame's axes as columns in the parent frame.
    translation : 3-tuple of scalars
        The new frame's origin in the parent frame (m).
    axis : 3-tuple of scalars or None
        Unit joint axis in the link frame; ``None`` for a fixed link.
    """

    rotation: tuple
    translation: tuple
    axis: tuple | None


def joint_axis(geometry):
    """The joint axis in the link frame: ``z`` for a DH row, the placement's axis otherwise."""
    if isinstance(geometry, Placement):
        return geometry.axis
    return _JOINT_AXIS


def link_transforms(joint_kinds, geometries, q, sin, cos):
    """Rotation and origin of every frame {i} in frame {i-1}, for joint values ``q``.

    Parameters
    ----------
    joint_kinds : sequence of str
        Kind of each link.
    geometries : sequence of (a, alpha, d, theta) or Placement
        Each link's DH constants (scalars) or its :class:`Placement`.
    q : sequence of scalars
        One value per non-fixed link.
    sin, cos : callable
        Trigonometric functions of the scalar type (``jnp`` or ``sympy``).

    Returns
    -------
    list of (3x3 tuple, 3-tuple)
    """
    transforms = []
    coordinate = iter(q)
    for kind, geometry in zip(joint_kinds, geometries):
        if isinstance(geometry, Placement):
            rotation, origin = geometry.rotation, tuple(geometry.translation)
            if kind == "revolute":
                rotation = v3.matmul(rotation, v3.axis_rotation(geometry.axis, next(coordinate), sin, cos))
            elif kind == "prismatic":
                origin = v3.add(origin, v3.matvec(rotation, v3.scale(next(coordinate), geometry.axis)))
            transforms.append((rotation, origin))
            continue
        a, alpha, d, theta = geometry
        if kind == "revolute":
            theta = theta + next(coordinate)
        elif kind == "prismatic":
            d = d + next(coordinate)
        transforms.append(v3.dh_rotation_translation(alpha, a, theta, d, sin, cos))
    return transforms


def _along(vector, axis):
    """``vector . axis``; the ``z`` component itself for the DH axis (no arithmetic on constants)."""
    return vector[2] if axis is _JOINT_AXIS else v3.dot(vector, axis)


def newton_euler(joint_kinds, geometries, link_parameters, q, qd, qdd, base_acceleration, sin, cos, keep=None):
    """Generalized forces of a serial chain by recursive Newton-Euler, on scalars.

    This is the single implementation behind :func:`rnea`, the mass matrix, the Coriolis
    and gravity vectors, the regressor and the symbolic equations: scalars may be floats,
    JAX arrays (broadcast elementwise) or sympy expressions.

    Parameters
    ----------
    joint_kinds : sequence of {"revolute", "prismatic", "fixed"}
        Kind of each link.
    geometries : sequence of (a, alpha, d, theta) or Placement
        Each link's modified-DH constants, or its general :class:`Placement`.
    link_parameters : sequence of 10-tuples
        Each link's standard inertial parameters ``(m, hx, hy, hz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)``.
    q, qd, qdd : sequence of scalars
        Joint positions, velocities, accelerations (one per non-fixed link).
    base_acceleration : 3-tuple
        Linear acceleration of frame {0}; ``-gravity`` folds gravity into the recursion.
    sin, cos : callable
        Trigonometric functions of the scalar type.
    keep : callable, optional
        Applied to every link's transform, motion and wrench (a tuple of scalars) as the
        recursion produces it, and must return equal values: the JAX path passes
        :func:`stored` so that XLA keeps them instead of recomputing them in every output.

    Returns
    -------
    list of scalars
        One generalized force per non-fixed link: ``n . axis`` (N m) for a revolute joint,
        ``f . axis`` (N) for a prismatic one.
    """
    if keep is None:
        keep = tuple
    transforms = [(tuple(keep(row) for row in rotation), keep(origin))
                  for rotation, origin in link_transforms(joint_kinds, geometries, q, sin, cos)]
    axes = [joint_axis(geometry) for geometry in geometries]
    rates = iter(zip(qd, qdd))
    omega, omega_dot, accel = v3.ZERO3, v3.ZERO3, tuple(base_acceleration)
    link_wrenches = []
    for kind, (rotation, origin), axis, pi in zip(joint_kinds, transforms, axes, link_parameters):
        # Outward: frame {i+1}'s motion from frame {i}'s (Craig 6.45-6.47, 6.49-6.51).
        accel = v3.matTvec(
            rotation,
            v3.add(v3.add(v3.cross(omega_dot, origin), v3.cross(omega, v3.cross(omega, origin))), accel),
        )
        omega = v3.matTvec(rotation, omega)
        omega_dot = v3.matTvec(rotation, omega_dot)
        if kind == "revolute":
            rate, rate_dot = next(rates)
            omega_dot = v3.add(v3.add(omega_dot, v3.cross(omega, v3.scale(rate, axis))),
                               v3.scale(rate_dot, axis))
            omega = v3.add(omega, v3.scale(rate, axis))
        elif kind == "prismatic":
            rate, rate_dot = next(rates)
            accel = v3.add(v3.add(accel, v3.cross(v3.scale(2.0, omega), v3.scale(rate, axis))),
                           v3.scale(rate_dot, axis))
        omega, omega_dot, accel = keep(omega), keep(omega_dot), keep(accel)
        mass, first_moment = pi[0], (pi[1], pi[2], pi[3])
        xx, xy, yy, xz, yz, zz = pi[4:10]
        inertia = ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))
        force = v3.add(
            v3.add(v3.scale(mass, accel), v3.cross(omega_dot, first_moment)),
            v3.cross(omega, v3.cross(omega, first_moment)),
        )
        moment = v3.add(
            v3.add(v3.matvec(inertia, omega_dot), v3.cross(omega, v3.matvec(inertia, omega))),
            v3.cross(first_moment, accel),
        )
        link_wrenches.append((force, moment))

    # Inward: wrench each link receives from its predecessor, in its own frame (Craig 6.52-6.53).
    forces = []
    f_next, n_next = v3.ZERO3, v3.ZERO3
    for index in reversed(range(len(joint_kinds))):
        force, moment = link_wrenches[index]
        if index + 1 < len(joint_kinds):
            rotation, origin = transforms[index + 1]
            f_child = v3.matvec(rotation, f_next)
            n_child = v3.add(v3.matvec(rotation, n_next), v3.cross(origin, f_child))
        else:
            f_child, n_child = v3.ZERO3, v3.ZERO3
        f_next = keep(v3.add(force, f_child))
        n_next = keep(v3.add(moment, n_child))
        if joint_kinds[index] == "revolute":
            forces.append(_along(n_next, axes[index]))
        elif joint_kinds[index] == "prismatic":
            forces.append(_along(f_next, axes[index]))
    return forces[::-1]


def stored(reference):
    """A ``keep`` for :func:`newton_euler` on JAX arrays: each value divided by a run-time 1.0.

    XLA's CPU fusion treats additions, products, sines and cosines as cheap and recomputes
    them inside every kernel that uses them; through a recursion whose values feed every
    later link, the copies compound (``jax.jit(rnea)`` of a 6-link chain: about 10 ms per call,
    docs/performance.md). A division is not cheap, so XLA stores a divided value once. The
    divisor is ``reference * 0 + 1``, a value XLA does not fold (``x * 0`` is not 0 for every
    float), exactly 1.0 for finite ``reference``; ``x / 1.0 == x`` exactly, and the
    scalar evaluation (:mod:`robotadapt.sim.scalarize`) folds it all away. For an infinite
    ``reference`` the divisor is NaN, so every stored value is NaN where the recursion alone
    might have kept an infinity (a pose at infinity has no finite dynamics either way).

    Parameters
    ----------
    reference : jax.Array
        A run-time input (a joint coordinate), any shape that broadcasts with the values.

    Returns
    -------
    callable
        ``tuple of arrays -> tuple of arrays``, the same values.

    Examples
    --------
    >>> import jax.numpy as jnp
    >>> keep = stored(jnp.asarray(0.3))
    >>> [float(v) for v in keep((jnp.asarray(2.0), jnp.asarray(-0.5)))]
    [2.0, -0.5]
    """
    one = reference * 0.0 + 1.0
    # Constants (a structural 0.0 of the first links) stay Python numbers: nothing to store.
    return lambda values: tuple(value / one if isinstance(value, jax.Array) else value for value in values)


def chain_geometries(chain):
    """Every link's geometry for :func:`newton_euler`: its DH row or its :class:`Placement`."""
    return [link.geometry for link in chain.links]


def rnea_with_parameters(chain, params, q, qd, qdd, *, gravity: bool = True):
    """:func:`rnea` with the inertial parameters given explicitly (the regressor's entry point).

    Parameters
    ----------
    chain : Chain
        Supplies the structure, link geometry and gravity.
    params : array_like, shape (10 * n_links,)
        Standard inertial parameters, link by link (see :func:`robotadapt.inertial_parameters`).
    q, qd, qdd : array_like, shape (..., n_dof)
    gravity : bool
        Include the chain's gravity field.
    """
    n = chain.n_dof
    q = as_coordinates(q, n, "q")
    qd = as_coordinates(qd, n, "qd")
    qdd = as_coordinates(qdd, n, "qdd")
    params = jnp.asarray(params, dtype=float)
    expected = 10 * chain.n_links
    if params.shape[-1:] != (expected,):
        from ..errors import ModelError

        raise ModelError(
            f"inertial parameters must have shape ({expected},) for a {chain.n_links}-link chain, "
            f"got {params.shape}"
        )
    link_parameters = [
        tuple(params[..., 10 * i + k] for k in range(10)) for i in range(chain.n_links)
    ]
    base_acceleration = tuple(-chain.gravity[k] for k in range(3)) if gravity else v3.ZERO3
    forces = newton_euler(
        chain.joint_kinds,
        chain_geometries(chain),
        link_parameters,
        [q[..., i] for i in range(n)],
        [qd[..., i] for i in range(n)],
        [qdd[..., i] for i in range(n)],
        base_acceleration,
        jnp.sin,
        jnp.cos,
        keep=stored(q[..., 0]) if n else None,
    )
    return stack_last(forces, jnp.broadcast_shapes(q.shape, qd.shape, qdd.shape))


def rnea(chain, q, qd, qdd):
    """Inverse dynamics of a chain by recursive Newton-Euler: ``tau = M qdd + V + G``.

    Parameters
    ----------
    chain : Chain
        The manipulator.
    q, qd, qdd : array_like, shape (..., n_dof)
        Joint positions (rad or m), velocities and accelerations; leading dimensions broadcast.

    Returns
    -------
    jax.Array, shape (..., n_dof)
        Generalized forces: N m for revolute joints, N for prismatic ones.

    Examples
    --------
    >>> import numpy as np, robotadapt as ra
    >>> pendulum = ra.Chain([ra.Link(alpha=np.pi / 2, mass=1.0, com=[1.0, 0, 0])])
    >>> float(ra.rnea(pendulum, [0.0], [0.0], [0.0])[0])  # holding a 1 kg mass 1 m out
    9.81
    """
    return rnea_with_parameters(chain, chain.parameters, q, qd, qdd)
