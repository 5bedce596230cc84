"""Recursive Newton-Euler inverse dynamics for modified-DH chains.

Craig's outward/inward recursion (Introduction to Robotics, eqs 6.45-6.53), which is what
the thesis's eqs 2.2-2.4 intend once their index typos are fixed (see
``docs/thesis-notes.md`` errata 1-3): velocities use frame {i+1}'s own angular velocity,
a prismatic joint's generalized force is ``f . z`` rather than ``n . z``, and gravity enters
as a base acceleration ``dv_0 = -g``.

The body terms are written in the standard inertial parameters ``pi`` (mass, first moment
``h = m c`` and inertia ``I_o`` about the frame origin), in which they are linear::

    f = m dv + dw x h + w x (w x h)
    n = I_o dw + w x (I_o w) + h x dv

so the regressor is the exact Jacobian of this same function with respect to ``pi``.
"""

from __future__ import annotations

import jax.numpy as jnp

from . import _scalar3 as v3
from ._coordinates import as_coordinates, stack_last

_JOINT_AXIS = (0.0, 0.0, 1.0)


def link_transforms(joint_kinds, dh_rows, q, sin, cos):
    """Rotation and origin of every frame {i} in frame {i-1}, for joint values ``q``.

    Parameters
    ----------
    joint_kinds : sequence of str
        Kind of each link.
    dh_rows : sequence of (a, alpha, d, theta)
        Each link's DH constants (scalars).
    q : sequence of scalars
        One value per non-fixed link.
    sin, cos : callable
        Trigonometric functions of the scalar type (``jnp`` or ``sympy``).
    """
    transforms = []
    coordinate = iter(q)
    for kind, (a, alpha, d, theta) in zip(joint_kinds, dh_rows):
        if kind == "revolute":
            theta = theta + next(coordinate)
        elif kind == "prismatic":
            d = d + next(coordinate)
        transforms.append(v3.dh_rotation_translation(alpha, a, theta, d, sin, cos))
    return transforms


def newton_euler(joint_kinds, dh_rows, link_parameters, q, qd, qdd, base_acceleration, sin, cos):
    """Generalized forces of a modified-DH chain by recursive Newton-Euler, on scalars.

    This is the single implementation behind :func:`rnea`, the mass matrix, the Coriolis
    and gravity vectors, the regressor and the symbolic equations: scalars may be floats,
    JAX arrays (broadcast elementwise) or sympy expressions.

    Parameters
    ----------
    joint_kinds : sequence of {"revolute", "prismatic", "fixed"}
        Kind of each link.
    dh_rows : sequence of (a, alpha, d, theta)
        Each link's DH constants.
    link_parameters : sequence of 10-tuples
        Each link's standard inertial parameters ``(m, hx, hy, hz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)``.
    q, qd, qdd : sequence of scalars
        Joint positions, velocities, accelerations (one per non-fixed link).
    base_acceleration : 3-tuple
        Linear acceleration of frame {0}; ``-gravity`` folds gravity into the recursion.
    sin, cos : callable
        Trigonometric functions of the scalar type.

    Returns
    -------
    list of scalars
        One generalized force per non-fixed link: ``n . z`` (N m) for a revolute joint,
        ``f . z`` (N) for a prismatic one.
    """
    transforms = link_transforms(joint_kinds, dh_rows, q, sin, cos)
    rates = iter(zip(qd, qdd))
    omega, omega_dot, accel = v3.ZERO3, v3.ZERO3, tuple(base_acceleration)
    link_wrenches = []
    for kind, (rotation, origin), pi in zip(joint_kinds, transforms, link_parameters):
        # Outward: frame {i+1}'s motion from frame {i}'s (Craig 6.45-6.47, 6.49-6.51).
        accel = v3.matTvec(
            rotation,
            v3.add(v3.add(v3.cross(omega_dot, origin), v3.cross(omega, v3.cross(omega, origin))), accel),
        )
        omega = v3.matTvec(rotation, omega)
        omega_dot = v3.matTvec(rotation, omega_dot)
        if kind == "revolute":
            rate, rate_dot = next(rates)
            omega_dot = v3.add(v3.add(omega_dot, v3.cross(omega, v3.scale(rate, _JOINT_AXIS))),
                               v3.scale(rate_dot, _JOINT_AXIS))
            omega = v3.add(omega, v3.scale(rate, _JOINT_AXIS))
        elif kind == "prismatic":
            rate, rate_dot = next(rates)
            accel = v3.add(v3.add(accel, v3.cross(v3.scale(2.0, omega), v3.scale(rate, _JOINT_AXIS))),
                           v3.scale(rate_dot, _JOINT_AXIS))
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
        f_next = v3.add(force, f_child)
        n_next = v3.add(moment, n_child)
        if joint_kinds[index] == "revolute":
            forces.append(n_next[2])
        elif joint_kinds[index] == "prismatic":
            forces.append(f_next[2])
    return forces[::-1]


def chain_dh_rows(chain):
    """The ``(a, alpha, d, theta)`` constants of every link of ``chain``."""
    return [(link.a, link.alpha, link.d, link.theta) for link in chain.links]


def rnea_with_parameters(chain, params, q, qd, qdd, *, gravity: bool = True):
    """:func:`rnea` with the inertial parameters given explicitly (the regressor's entry point).

    Parameters
    ----------
    chain : Chain
        Supplies the structure, DH constants and gravity.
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
        chain_dh_rows(chain),
        link_parameters,
        [q[..., i] for i in range(n)],
        [qd[..., i] for i in range(n)],
        [qdd[..., i] for i in range(n)],
        base_acceleration,
        jnp.sin,
        jnp.cos,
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
