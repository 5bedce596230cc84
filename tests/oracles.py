"""Independent oracles for the dynamics tests (test-only code).

Nothing here imports robotadapt's dynamics: every quantity is re-derived from the thesis
(Olson 2003) and from textbook mechanics by a different route from the library's
Newton-Euler recursion on scalar tuples.

* Kinematics: 4x4 homogeneous matrices, each DH row the product of four elementary
  transforms ``RotX(alpha) TransX(a) RotZ(theta) TransZ(d)`` (Craig eq 3.6).
* Dynamics: the Lagrangian ``L = T - U`` with ``T = sum 1/2 m v_c.v_c + 1/2 w.(R I R^T) w``
  (``w = vee(Rdot R^T)``, velocities by forward-mode autodiff of the FK) and
  ``U = -sum m g.p_c``; the equations of motion ``tau = d/dt dL/dqd - dL/dq`` by JAX autodiff,
  or exactly by sympy in a polynomial ring (:func:`sympy_lagrange`).
* The constrained 3R arm: its Lagrangian written directly in ``(theta1, x)`` through the IK
  of eq 2.26 (:func:`reduced_mvg`).
* Closed forms typed from the thesis (eqs 2.5, 2.8/2.9, 2.10, 2.26, 2.31, 2.35, 3.29, 4.6)
  and from ``docs/thesis-notes.md`` (3R closed form, errata).

A robot for the oracles is a :class:`Robot`: joint kinds (static) plus plain numpy arrays.
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import sympy as sp

jax.config.update("jax_enable_x64", True)

G0 = 9.81

DISAGREEMENTS: dict[str, tuple[float, float]] = {}
"""Largest disagreement per oracle seen in this session: (max abs, max abs / max |oracle|)."""


def compare(oracle, got, expected, rtol=1e-10, atol=0.0):
    """Assert ``got`` matches the oracle's ``expected`` and record the disagreement under ``oracle``.

    The test passes when ``max|got - expected| <= atol + rtol * max(1, max|expected|)``; the
    recorded relative figure is ``max|got - expected| / max|expected|``.
    """
    got, expected = np.asarray(got, dtype=float), np.asarray(expected, dtype=float)
    assert got.shape == expected.shape, f"{oracle}: shape {got.shape} != {expected.shape}"
    error = float(np.max(np.abs(got - expected))) if got.size else 0.0
    scale = float(np.max(np.abs(expected))) if expected.size else 0.0
    relative = error / scale if scale > 0 else error
    old_abs, old_rel = DISAGREEMENTS.get(oracle, (0.0, 0.0))
    DISAGREEMENTS[oracle] = (max(old_abs, error), max(old_rel, relative))
    bound = atol + rtol * max(1.0, scale)
    assert error <= bound, f"{oracle}: max abs disagreement {error:.3e} > {bound:.3e} (scale {scale:.3e})"
    return error, relative


# --------------------------------------------------------------------------------------
# Robot description (plain data)
# --------------------------------------------------------------------------------------


class Robot(NamedTuple):
    """A serial chain for the oracles.

    kinds : tuple of {"revolute", "prismatic", "fixed"}, one per link
    dh : (n, 4) rows ``(a_{i-1}, alpha_{i-1}, d_i, theta_i)`` (constants)
    mass : (n,)
    com : (n, 3) in frame {i}
    inertia : (n, 3, 3) about the COM, in frame {i}'s axes
    gravity : (3,) in the base frame
    """

    kinds: tuple
    dh: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray

    @property
    def n_dof(self):
        return sum(k != "fixed" for k in self.kinds)

    def to_chain(self):
        """The same robot as a library :class:`robotadapt.Chain` (data only)."""
        import robotadapt as ra

        links = [
            ra.Link(a=row[0], alpha=row[1], d=row[2], theta=row[3], joint=kind, mass=m, com=c, inertia=i,
                    name=str(k + 1))
            for k, (kind, row, m, c, i) in enumerate(zip(self.kinds, self.dh, self.mass, self.com, self.inertia))
        ]
        return ra.Chain(links, gravity=self.gravity)


def relative_error(got, expected):
    """Largest ``|got - expected|`` relative to the largest ``|expected|``; NaN and infinities must match exactly."""
    got, expected = np.asarray(got, dtype=float), np.asarray(expected, dtype=float)
    assert got.shape == expected.shape
    assert np.array_equal(np.isnan(got), np.isnan(expected))
    finite = np.isfinite(expected)
    assert np.array_equal(got[~finite], expected[~finite], equal_nan=True)
    scale = max(np.max(np.abs(expected[finite]), initial=0.0), 1e-300)
    return float(np.max(np.abs(got[finite] - expected[finite]), initial=0.0) / scale)


def random_inertia(rng, scale=1.0):
    """A physical inertia tensor: principal moments from a random mass distribution, rotated.

    ``I1 = b + c, I2 = a + c, I3 = a + b`` with second moments ``a, b, c > 0`` always obeys
    the triangle inequality; a random orthogonal matrix rotates the principal axes.
    """
    a, b, c = rng.uniform(0.01, 1.0, size=3) * scale
    moments = np.diag([b + c, a + c, a + b])
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    return q @ moments @ q.T


def random_robot(seed, n_links=None):
    """A random chain of ``n_links`` (default ``2 + seed % 5``) links, mixed joint kinds, >= 2 moving."""
    rng = np.random.default_rng(seed)
    n = 2 + seed % 5 if n_links is None else n_links
    while True:
        kinds = tuple(rng.choice(["revolute", "revolute", "prismatic", "fixed"], size=n))
        if sum(k != "fixed" for k in kinds) >= min(2, n):
            break
    dh = np.column_stack([
        rng.uniform(-1.0, 1.0, n),           # a
        rng.uniform(-np.pi, np.pi, n),       # alpha
        rng.uniform(-0.5, 0.5, n),           # d
        rng.uniform(-np.pi, np.pi, n),       # theta
    ])
    mass = rng.uniform(0.5, 5.0, n)
    com = rng.uniform(-0.5, 0.5, (n, 3))
    inertia = np.stack([random_inertia(rng) for _ in range(n)])
    direction = rng.normal(size=3)
    gravity = G0 * direction / np.linalg.norm(direction)
    return Robot(tuple(str(k) for k in kinds), dh, mass, com, inertia, gravity)


def random_state(robot, rng, batch=()):
    n = robot.n_dof
    q = rng.uniform(-np.pi, np.pi, batch + (n,))
    qd = rng.uniform(-2.0, 2.0, batch + (n,))
    qdd = rng.uniform(-3.0, 3.0, batch + (n,))
    return q, qd, qdd


# --------------------------------------------------------------------------------------
# SAM models typed from the thesis tables (independently of robotadapt.sam)
# --------------------------------------------------------------------------------------

TABLE_4_1_TRUE = dict(m1=89.3, m2=67.7, m3=10.0, Lc1=0.60, Lc2=0.75, Iyy1=45.0, Izz1=45.0, Iyy2=35.0, Izz2=35.0)
"""Table 4.1, "True" row, typed from the thesis."""
EXTRA_INERTIA = dict(Ixx1=3.0, Ixx2=2.0, Ixx3=0.4, Iyy3=0.7, Izz3=0.9)
"""Nonzero Ixx and a payload inertia (physical: triangle inequality holds) for harder tests."""


def _p(params, name):
    return params.get(name, 0.0)


def sam_simple_robot(params, L2=1.372, g=G0):
    """First Table 2.2 (RP), COMs eq 2.6, inertias eq 2.7; payload point mass at frame {3}."""
    P = lambda n: float(_p(params, n))  # noqa: E731
    dh = np.array([
        [0.0, 0.0, 0.0, np.pi / 2],
        [0.0, np.pi / 2, 0.0, 0.0],
        [0.0, -np.pi / 2, -L2, 0.0],
    ])
    mass = np.array([P("m1"), P("m2"), P("m3")])
    com = np.array([[0.0, -P("Lc1"), 0.0], [0.0, -P("Lc2"), 0.0], [0.0, 0.0, 0.0]])
    inertia = np.stack([np.diag([P("Ixx1"), P("Iyy1"), P("Izz1")]), np.diag([P("Ixx2"), P("Iyy2"), P("Izz2")]),
                        np.diag([P("Ixx3"), P("Iyy3"), P("Izz3")])])
    return Robot(("revolute", "prismatic", "fixed"), dh, mass, com, inertia, np.array([0.0, 0.0, -g]))


def sam_complex_robot(params, L1=1.5, L2=1.5, g=G0):
    """Table 2.3 (3R): massless turntable; COMs along the links (erratum 6); payload at {4}."""
    P = lambda n: float(_p(params, n))  # noqa: E731
    dh = np.array([
        [0.0, 0.0, 0.0, 0.0],
        [0.0, np.pi / 2, 0.0, 0.0],
        [L1, 0.0, 0.0, 0.0],
        [L2, 0.0, 0.0, 0.0],
    ])
    mass = np.array([0.0, P("m1"), P("m2"), P("m3")])
    com = np.array([[0.0, 0.0, 0.0], [P("Lc1"), 0.0, 0.0], [P("Lc2"), 0.0, 0.0], [0.0, 0.0, 0.0]])
    inertia = np.stack([np.zeros((3, 3)), np.diag([P("Ixx1"), P("Iyy1"), P("Izz1")]),
                        np.diag([P("Ixx2"), P("Iyy2"), P("Izz2")]), np.diag([P("Ixx3"), P("Iyy3"), P("Izz3")])])
    return Robot(("revolute", "revolute", "revolute", "fixed"), dh, mass, com, inertia, np.array([0.0, 0.0, -g]))


# --------------------------------------------------------------------------------------
# 4x4 kinematics (JAX)
# --------------------------------------------------------------------------------------


def rot_x(angle):
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.array([[1.0, 0.0, 0.0, 0.0], [0.0, c, -s, 0.0], [0.0, s, c, 0.0], [0.0, 0.0, 0.0, 1.0]])


def rot_z(angle):
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.array([[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def trans_x(length):
    return jnp.eye(4).at[0, 3].set(length)


def trans_z(length):
    return jnp.eye(4).at[2, 3].set(length)


def dh_transform(a, alpha, d, theta):
    """Craig eq 3.6 as the product of its four screw factors."""
    return rot_x(alpha) @ trans_x(a) @ rot_z(theta) @ trans_z(d)


N_LINKS_MAX = 6
"""The oracles pad every robot to this many links and coordinates, so one compilation serves all."""


class Padded(NamedTuple):
    """A :class:`Robot` as fixed-size arrays: joint value of link i is ``select[i] @ q``."""

    dh: np.ndarray        # (N, 4)
    revolute: np.ndarray  # (N,) 1.0 for a revolute link
    prismatic: np.ndarray  # (N,)
    select: np.ndarray    # (N, N)
    mass: np.ndarray      # (N,)
    com: np.ndarray       # (N, 3)
    inertia: np.ndarray   # (N, 3, 3)
    gravity: np.ndarray   # (3,)


def pad(robot, size=N_LINKS_MAX):
    n = len(robot.kinds)
    if n > size:
        raise ValueError(f"the oracles handle at most {size} links, got {n}")
    revolute, prismatic, select = np.zeros(size), np.zeros(size), np.zeros((size, size))
    k = 0
    for i, kind in enumerate(robot.kinds):
        if kind != "fixed":
            select[i, k] = 1.0
            k += 1
        revolute[i] = kind == "revolute"
        prismatic[i] = kind == "prismatic"

    def grow(array):
        out = np.zeros((size,) + array.shape[1:])
        out[:n] = array
        return out

    return Padded(grow(robot.dh), revolute, prismatic, select, grow(robot.mass), grow(robot.com),
                  grow(robot.inertia), np.asarray(robot.gravity, dtype=float))


def _pad_q(q, size=N_LINKS_MAX):
    q = jnp.asarray(q, dtype=float)
    return jnp.concatenate([q, jnp.zeros(q.shape[:-1] + (size - q.shape[-1],))], axis=-1)


def frame_transforms(padded, q):
    """``T_0_i`` (4x4) of every (padded) frame, shape (N, 4, 4), for ``q`` of shape (N,)."""
    values = padded.select @ q
    theta = padded.dh[:, 3] + padded.revolute * values
    d = padded.dh[:, 2] + padded.prismatic * values

    def step(transform, row):
        a, alpha, d_i, theta_i = row
        transform = transform @ dh_transform(a, alpha, d_i, theta_i)
        return transform, transform

    rows = jnp.stack([padded.dh[:, 0], padded.dh[:, 1], d, theta], axis=-1)
    return jax.lax.scan(step, jnp.eye(4), rows)[1]


def _vee(skew):
    return jnp.stack([skew[..., 2, 1], skew[..., 0, 2], skew[..., 1, 0]], axis=-1)


def _bodies(padded, q):
    transforms = frame_transforms(padded, q)
    rotations = transforms[:, :3, :3]
    centres = jnp.einsum("nij,nj->ni", rotations, padded.com) + transforms[:, :3, 3]
    return rotations, centres


def kinetic_energy(padded, q, qd):
    """``sum 1/2 m v_c.v_c + 1/2 w.(R I R^T) w`` with ``w = vee(Rdot R^T)`` (J)."""
    (rotations, _), (rotation_rates, velocities) = jax.jvp(partial(_bodies, padded), (q,), (qd,))
    omegas = _vee(jnp.einsum("nij,nkj->nik", rotation_rates, rotations))
    world_inertia = jnp.einsum("nij,njk,nlk->nil", rotations, padded.inertia, rotations)
    translational = 0.5 * padded.mass * jnp.einsum("ni,ni->n", velocities, velocities)
    rotational = 0.5 * jnp.einsum("ni,nij,nj->n", omegas, world_inertia, omegas)
    return jnp.sum(translational + rotational)


def potential_energy(padded, q):
    """``U = -sum m g.p_c`` (J)."""
    _, centres = _bodies(padded, q)
    return -jnp.sum(padded.mass * (centres @ padded.gravity))


def lagrangian(padded, q, qd):
    return kinetic_energy(padded, q, qd) - potential_energy(padded, q)


def euler_lagrange(lagrangian_fn, q, qd, qdd):
    """``tau = d/dt(dL/dqd) - dL/dq`` for ``L(q, qd)``, by autodiff.

    ``d/dt(dL/dqd) = d2L/dqd2 qdd + d2L/(dqd dq) qd`` is the directional derivative of the
    momentum ``dL/dqd`` along ``(qd, qdd)``.
    """
    momentum = jax.grad(lagrangian_fn, argnums=1)
    return jax.jvp(momentum, (q, qd), (qd, qdd))[1] - jax.grad(lagrangian_fn, argnums=0)(q, qd)


def _no_gravity(padded):
    return padded._replace(gravity=np.zeros(3))


# The oracles are compiled once; a fast compile matters more here than fast code.
_FAST_COMPILE = {"xla_backend_optimization_level": 0, "xla_llvm_disable_expensive_passes": True}
_BATCH = 32


@partial(jax.jit, compiler_options=_FAST_COMPILE)
def _lagrange(padded, q, qd, qdd):
    return jax.vmap(partial(euler_lagrange, partial(lagrangian, padded)))(q, qd, qdd)


def _batched(function, padded, q, qd, qdd, *extra):
    """``function(padded, q, qd, qdd, *extra)`` on chunks of a fixed size (one compilation)."""
    q, qd, qdd = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (q, qd, qdd)))
    batch, width = q.shape[:-1], q.shape[-1]
    q, qd, qdd = (x.reshape(-1, width) for x in (q, qd, qdd))
    out = []
    for start in range(0, q.shape[0], _BATCH):
        chunk = [x[start:start + _BATCH] for x in (q, qd, qdd)]
        short = _BATCH - chunk[0].shape[0]
        chunk = [np.concatenate([x, np.zeros((short, width))]) for x in chunk]
        out.append(np.asarray(function(padded, *chunk, *extra))[: _BATCH - short])
    return np.concatenate(out).reshape(batch + (width,))


def robot_lagrange_id(robot, q, qd, qdd, gravity=True):
    """Inverse dynamics ``tau`` of a :class:`Robot` by Euler-Lagrange; batched, shape (..., n_dof).

    ``gravity=False`` drops the potential energy (``M qdd + V``).
    """
    padded = pad(robot)
    padded = padded if gravity else _no_gravity(padded)
    q, qd, qdd = (_pad_q(x) for x in (q, qd, qdd))
    return _batched(_lagrange, padded, q, qd, qdd)[..., : robot.n_dof]


def robot_lagrange_mvg(robot, q, qd):
    """``(M, V, G)`` of eq 2.1 from the Lagrangian; batched.

    Column j of ``M`` is ``d2L/dqd2 e_j``: the Euler-Lagrange force at ``qd = 0``, ``qdd = e_j``
    without gravity; ``V`` is the force at ``qdd = 0`` without gravity and ``G = dU/dq`` the
    force at rest.
    """
    n = robot.n_dof
    q, qd = np.broadcast_arrays(np.asarray(q, dtype=float), np.asarray(qd, dtype=float))
    zero = np.zeros_like(q)
    unit = np.broadcast_to(np.eye(n), q.shape[:-1] + (n, n))
    columns = robot_lagrange_id(robot, np.broadcast_to(q[..., None, :], unit.shape), np.zeros(unit.shape), unit,
                                gravity=False)
    mass = np.swapaxes(columns, -1, -2)
    coriolis = robot_lagrange_id(robot, q, qd, zero, gravity=False)
    gravity = robot_lagrange_id(robot, q, zero, zero)
    return mass, coriolis, gravity


_frames = jax.jit(frame_transforms)


def robot_frames(robot, q):
    """``T_0_i`` for i = 1..n_links from the oracle's 4x4 products, shape (n_links, 4, 4)."""
    return np.asarray(_frames(pad(robot), _pad_q(q)))[: len(robot.kinds)]


@jax.jit
def _point_jacobian(padded, q, frame, point):
    def pose(x):
        transform = frame_transforms(padded, x)[frame]
        return transform[:3, :3] @ point + transform[:3, 3], transform[:3, :3]

    linear, rotation_rate = jax.jacfwd(pose)(q)  # (3, n), (3, 3, n)
    rotation = pose(q)[1]
    angular = _vee(jnp.einsum("ijn,kj->nik", rotation_rate, rotation)).T
    return jnp.concatenate([linear, angular])


def point_jacobian(robot, q, frame, point):
    """``d[p; w]/dqd`` of a point fixed in frame ``frame`` (1-based), by autodiff of the 4x4 FK.

    Linear rows: the Jacobian of the point's base-frame position; angular rows:
    ``vee(dR/dq_j R^T)``. Shape (6, n_dof).
    """
    jac = _point_jacobian(pad(robot), _pad_q(q), frame - 1, jnp.asarray(point, dtype=float))
    return np.asarray(jac)[:, : robot.n_dof]


@jax.jit
def _energy(padded, q, qd):
    def one(q, qd):
        kinetic = kinetic_energy(padded, q, qd)
        return kinetic, kinetic + potential_energy(padded, q)

    return jax.vmap(one)(q, qd)


def robot_energy(robot, q, qd):
    """Kinetic and total mechanical energy ``(T, T + U)`` (J) from the oracle's own kinematics.

    ``q, qd`` have shape (k, n_dof); each result has shape (k,).
    """
    kinetic, total = _energy(pad(robot), _pad_q(q), _pad_q(qd))
    return np.asarray(kinetic), np.asarray(total)


# --------------------------------------------------------------------------------------
# Christoffel symbols (an independent route to C from M alone)
# --------------------------------------------------------------------------------------


def christoffel_matrix(mass_fn, q, qd):
    """``C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) qd_k`` and ``Mdot``.

    ``mass_fn(q) -> (n, n)``; the derivative tensor ``dM[i, j, k] = dM_ij / dq_k`` is by jacfwd.
    """
    dm = jax.jacfwd(mass_fn)(q)
    c = 0.5 * (jnp.einsum("ijk,k->ij", dm, qd) + jnp.einsum("ikj,k->ij", dm, qd) - jnp.einsum("jki,k->ij", dm, qd))
    mdot = jnp.einsum("ijk,k->ij", dm, qd)
    return c, mdot


# --------------------------------------------------------------------------------------
# Sympy Lagrange (small symbolic derivations)
# --------------------------------------------------------------------------------------


class SymbolicChain(NamedTuple):
    """A chain's Euler-Lagrange equations, exact, as polynomials.

    ``sin q_i`` and ``cos q_i`` of a revolute joint are the generators ``s_<name>``,
    ``c_<name>``; a prismatic joint's ``q_i`` is a generator itself. Every kinematic quantity
    is then a polynomial, and reduction modulo ``s_i^2 + c_i^2 - 1`` (:meth:`normal`) decides
    equality exactly.
    """

    ring: object
    q: tuple      # sympy symbols of the coordinates
    qd: tuple
    qdd: tuple
    sines: dict   # coordinate index -> sympy symbol, revolute joints only
    cosines: dict
    tau: list     # sympy expressions (in s, c, prismatic q, qd, qdd and the parameters)

    def normal(self, expr):
        """Canonical form of a sympy polynomial modulo ``s_i^2 + c_i^2 = 1``."""
        identities = [self.ring(self.cosines[i] ** 2 + self.sines[i] ** 2 - 1) for i in self.sines]
        return self.ring(sp.expand(expr)).rem(identities).as_expr() if identities else sp.expand(expr)

    def substitute_angles(self, expr):
        """``expr`` with ``s_i -> sin q_i`` and ``c_i -> cos q_i``."""
        return expr.subs({**{self.sines[i]: sp.sin(self.q[i]) for i in self.sines},
                          **{self.cosines[i]: sp.cos(self.q[i]) for i in self.cosines}})


def sympy_lagrange(kinds, dh_rows, masses, coms, inertias, gravity, names=None):
    """Exact symbolic Euler-Lagrange equations of a DH chain.

    Parameters are sympy objects: ``dh_rows`` ``(a, alpha, d, theta)`` constants whose trig
    functions evaluate exactly (0, +-pi/2, ...); ``coms`` 3-sequences in frame {i};
    ``inertias`` 3x3 nested sequences about the COM; ``gravity`` a 3-sequence.

    ``T_0_i`` is the product of Craig eq 3.6's four screw factors; ``L = T - U`` with
    ``T = 1/2 m v.v + 1/2 w_b^T I w_b`` (``w_b = vee(R^T Rdot)``) and ``U = -m g.p_c``;
    ``tau_i = d/dt dL/dqd_i - dL/dq_i``, the time derivative along ``(qd, qdd)``. All algebra
    is in a sparse polynomial ring, reduced modulo ``s^2 + c^2 = 1`` after every product.
    """
    n = sum(kind != "fixed" for kind in kinds)
    names = names or [f"q{i + 1}" for i in range(n)]
    q = tuple(sp.Symbol(name, real=True) for name in names)
    qd = tuple(sp.Symbol(f"{name}_d", real=True) for name in names)
    qdd = tuple(sp.Symbol(f"{name}_dd", real=True) for name in names)
    revolute = [i for i, kind in enumerate(k for k in kinds if k != "fixed") if kind == "revolute"]
    sines = {i: sp.Symbol(f"s_{names[i]}", real=True) for i in revolute}
    cosines = {i: sp.Symbol(f"c_{names[i]}", real=True) for i in revolute}
    inputs = [*masses, *(x for c in coms for x in c), *(x for i in inertias for row in i for x in row), *gravity,
              *(x for row in dh_rows for x in row)]
    parameters = sorted(set().union(*(sp.sympify(x).free_symbols for x in inputs)), key=str)
    generators = [*sines.values(), *cosines.values(), *(q[i] for i in range(n) if i not in sines), *qd, *qdd,
                  *parameters]
    ring = sp.ring(generators, sp.QQ)[0]
    identities = [ring(cosines[i] ** 2 + sines[i] ** 2 - 1) for i in revolute]
    chain = SymbolicChain(ring, q, qd, qdd, sines, cosines, [])

    def poly(x):
        return ring(sp.expand(sp.sympify(x)))

    def reduce(p):
        return p.rem(identities) if identities else p

    def d_dq(p, i):
        if i in sines:
            return ring(cosines[i]) * p.diff(ring(sines[i])) - ring(sines[i]) * p.diff(ring(cosines[i]))
        return p.diff(ring(q[i]))

    def rate(p):
        return sum((d_dq(p, j) * ring(qd[j]) for j in range(n)), ring(0))

    def matmul(a, b):
        return [[reduce(sum((a[i][k] * b[k][j] for k in range(len(b))), ring(0))) for j in range(len(b[0]))]
                for i in range(len(a))]

    def screw(a, alpha, d, cos_theta, sin_theta):
        ca, sa = poly(sp.cos(alpha)), poly(sp.sin(alpha))
        one, zero = ring(1), ring(0)
        rx = [[one, zero, zero, zero], [zero, ca, -sa, zero], [zero, sa, ca, zero], [zero, zero, zero, one]]
        tx = [[one, zero, zero, poly(a)], [zero, one, zero, zero], [zero, zero, one, zero], [zero, zero, zero, one]]
        rz = [[cos_theta, -sin_theta, zero, zero], [sin_theta, cos_theta, zero, zero], [zero, zero, one, zero],
              [zero, zero, zero, one]]
        tz = [[one, zero, zero, zero], [zero, one, zero, zero], [zero, zero, one, d], [zero, zero, zero, one]]
        return matmul(matmul(matmul(rx, tx), rz), tz)

    transform = [[ring(int(i == j)) for j in range(4)] for i in range(4)]
    kinetic, potential, k = ring(0), ring(0), 0
    g = [poly(x) for x in gravity]
    for kind, (a, alpha, d, theta), m, com, inertia in zip(kinds, dh_rows, masses, coms, inertias):
        ct, st, d = poly(sp.cos(theta)), poly(sp.sin(theta)), poly(d)
        if kind == "revolute":
            ct, st = ct * ring(cosines[k]) - st * ring(sines[k]), st * ring(cosines[k]) + ct * ring(sines[k])
        elif kind == "prismatic":
            d = d + ring(q[k])
        k += kind != "fixed"
        transform = matmul(transform, screw(a, alpha, d, ct, st))
        rotation = [row[:3] for row in transform[:3]]
        com_p = [poly(x) for x in com]
        centre = [sum((rotation[i][j] * com_p[j] for j in range(3)), transform[i][3]) for i in range(3)]
        velocity = [reduce(rate(x)) for x in centre]
        rotation_t = [[rotation[j][i] for j in range(3)] for i in range(3)]
        skew = matmul(rotation_t, [[rate(x) for x in row] for row in rotation])
        omega = [skew[2][1], skew[0][2], skew[1][0]]
        inertia_p = [[poly(x) for x in row] for row in inertia]
        m_p = poly(m)
        kinetic += m_p * sum((v * v for v in velocity), ring(0)) / 2
        kinetic += sum((omega[i] * inertia_p[i][j] * omega[j] for i in range(3) for j in range(3)), ring(0)) / 2
        potential -= m_p * sum((g[i] * centre[i] for i in range(3)), ring(0))
    lag = reduce(kinetic - potential)
    for i in range(n):
        momentum = lag.diff(ring(qd[i]))
        rate_of_momentum = rate(momentum) + sum((momentum.diff(ring(qd[j])) * ring(qdd[j]) for j in range(n)), ring(0))
        chain.tau.append(reduce(rate_of_momentum - d_dq(lag, i)).as_expr())
    return chain


# --------------------------------------------------------------------------------------
# Closed forms typed from the thesis and the notes
# --------------------------------------------------------------------------------------


def eq_2_8(params, q, qd, qdd):
    """RP joint forces, thesis eq 2.8 (also valid with any diagonal inertias)."""
    P = lambda n: _p(params, n)  # noqa: E731
    _, d2 = q
    th1d, d2d = qd
    th1dd, d2dd = qdd
    tau1 = (P("Izz1") + P("Iyy2") + P("m1") * P("Lc1") ** 2 + P("m2") * d2**2 + P("m3") * d2**2) * th1dd + (
        2 * P("m2") * d2 + 2 * P("m3") * d2) * th1d * d2d
    tau2 = (P("m2") + P("m3")) * d2dd - (P("m2") * d2 + P("m3") * d2) * th1d**2
    return np.array([tau1, tau2])


def eq_2_9(params, q, qd):
    """RP ``(M, V, G)``, thesis eq 2.9."""
    P = lambda n: _p(params, n)  # noqa: E731
    _, d2 = q
    th1d, d2d = qd
    m = np.array([[P("Izz1") + P("Iyy2") + P("m1") * P("Lc1") ** 2 + P("m2") * d2**2 + P("m3") * d2**2, 0.0],
                  [0.0, P("m2") + P("m3")]])
    v = np.array([(2 * P("m2") * d2 + 2 * P("m3") * d2) * th1d * d2d, (-P("m2") * d2 - P("m3") * d2) * th1d**2])
    return m, v, np.zeros(2)


def eq_3_29(q, qd, qdd):
    """Regressor of eq 3.29, typed literally: ``Y P = tau`` with ``P`` of eq 3.28."""
    _, d = q
    t1d, dd = qd
    t1dd, ddd = qdd
    a = d**2 * t1dd + 2 * d * t1d * dd
    b = ddd - d * t1d**2
    return np.array([[t1dd, t1dd, a, a], [0.0, 0.0, b, b]])


def eq_3_28(params):
    P = lambda n: _p(params, n)  # noqa: E731
    return np.array([P("Izz1") + P("Iyy2"), P("m1") * P("Lc1") ** 2, P("m2"), P("m3")])


def rr_closed_form_terms(params, s2, c2, s3, c3, qd, R, g):
    """3R ``(M, V, G)`` of ``docs/thesis-notes.md`` §1 (L1 = L2 = R) as nested lists.

    Generic over the scalar type (floats or sympy); angles enter through their sines and
    cosines, ``c23 = c2 c3 - s2 s3`` and ``s23 = s2 c3 + c2 s3``.
    """
    P = lambda n: _p(params, n)  # noqa: E731
    m1, m2, m3, Lc1, Lc2 = P("m1"), P("m2"), P("m3"), P("Lc1"), P("Lc2")
    L1 = L2 = R
    t1d, t2d, t3d = qd
    s23, c23 = s2 * c3 + c2 * s3, c2 * c3 - s2 * s3
    K = m2 * Lc2 + m3 * L2
    Ix, Iy, Iz = P("Ixx2") + P("Ixx3"), P("Iyy2") + P("Iyy3"), P("Izz2") + P("Izz3")
    m11 = (P("Ixx1") * s2**2 + P("Iyy1") * c2**2 + Ix * s23**2 + Iy * c23**2 + m1 * Lc1**2 * c2**2
           + m2 * (L1 * c2 + Lc2 * c23) ** 2 + m3 * (L1 * c2 + L2 * c23) ** 2)
    # Partial derivatives of M11, written out by hand.
    dm11_d3 = (2 * (Ix - Iy) * s23 * c23 - 2 * m2 * (L1 * c2 + Lc2 * c23) * Lc2 * s23
               - 2 * m3 * (L1 * c2 + L2 * c23) * L2 * s23)
    dm11_d2 = (2 * (P("Ixx1") - P("Iyy1")) * s2 * c2 - 2 * m1 * Lc1**2 * c2 * s2
               - 2 * m2 * (L1 * c2 + Lc2 * c23) * (L1 * s2 + Lc2 * s23)
               - 2 * m3 * (L1 * c2 + L2 * c23) * (L1 * s2 + L2 * s23) + 2 * (Ix - Iy) * s23 * c23)
    m22 = P("Izz1") + Iz + m1 * Lc1**2 + m2 * (L1**2 + Lc2**2 + 2 * L1 * Lc2 * c3) + m3 * (
        L1**2 + L2**2 + 2 * L1 * L2 * c3)
    m23 = Iz + m2 * (Lc2**2 + L1 * Lc2 * c3) + m3 * (L2**2 + L1 * L2 * c3)
    m33 = Iz + m2 * Lc2**2 + m3 * L2**2
    M = [[m11, 0, 0], [0, m22, m23], [0, m23, m33]]
    V = [
        t1d * (dm11_d2 * t2d + dm11_d3 * t3d),
        -dm11_d2 * t1d**2 / 2 - L1 * K * s3 * (2 * t2d * t3d + t3d**2),
        -dm11_d3 * t1d**2 / 2 + L1 * K * s3 * t2d**2,
    ]
    G = [0, g * ((m1 * Lc1 + (m2 + m3) * L1) * c2 + K * c23), g * K * c23]
    return M, V, G


def rr_closed_form(params, q, qd, R=1.5, g=G0):
    """Numeric 3R ``(M, V, G)`` (notes §1) at one state."""
    _, t2, t3 = q
    M, V, G = rr_closed_form_terms(params, np.sin(t2), np.cos(t2), np.sin(t3), np.cos(t3), qd, R, g)
    return np.array(M, dtype=float), np.array(V, dtype=float), np.array(G, dtype=float)


def eq_2_5(q, L2):
    """RP ``T_0_3`` of eq 2.5 with entry (2,2) corrected to ``-s1`` (erratum 4)."""
    t1, d2 = q
    c1, s1 = np.cos(t1), np.sin(t1)
    return np.array([[-s1, -c1, 0, d2 * c1], [c1, -s1, 0, d2 * s1], [0, 0, 1, -L2], [0, 0, 0, 1]])


def eq_2_10(q, L1, L2):
    """3R ``T_0_4`` of eq 2.10 (printed as ``T_0_3``)."""
    t1, t2, t3 = q
    c1, s1, c2, s2 = np.cos(t1), np.sin(t1), np.cos(t2), np.sin(t2)
    c23, s23 = np.cos(t2 + t3), np.sin(t2 + t3)
    return np.array([
        [c1 * c23, -c1 * s23, s1, L2 * c1 * c23 + L1 * c1 * c2],
        [s1 * c23, -s1 * s23, -c1, L2 * s1 * c23 + L1 * s1 * c2],
        [s23, c23, 0, L2 * s23 + L1 * s2],
        [0, 0, 0, 1],
    ])


def eq_4_6(q):
    """End-effector (x, y) velocity Jacobian of the RP model in ``(theta1, d)``, eq 4.6."""
    t1, d = q
    return np.array([[-d * np.sin(t1), np.cos(t1)], [d * np.cos(t1), np.sin(t1)]])


# --------------------------------------------------------------------------------------
# The constrained 3R model: IK and its derivatives (eqs 2.15, 2.26, 2.31, 2.35)
# --------------------------------------------------------------------------------------


def _wrap(angle):
    return jnp.arctan2(jnp.sin(angle), jnp.cos(angle))


def ik_eq_2_26(x, Z=1.372, R=1.5, sign=1.0):
    """``(theta2, theta3)`` for reach ``x`` at depth ``Z``: eq 2.15 and 2.26, corrected (erratum 14).

    ``sign = +1`` is the ``+`` of the ``+-`` (elbow up), ``-1`` elbow down. Differentiable (jnp).
    """
    alpha = jnp.arctan(x / Z)
    beta = 3.0 * jnp.pi / 2.0 + alpha
    S = jnp.sqrt(x**2 + Z**2)
    theta2 = _wrap(beta + sign * jnp.arccos(S**2 / (2.0 * S * R)))
    s2, c2 = jnp.sin(theta2), jnp.cos(theta2)
    theta3 = _wrap(jnp.arctan2(S * jnp.sin(beta) - R * s2, S * jnp.cos(beta) - R * c2) - theta2)
    return theta2, theta3


def jx_eq_2_31(theta2, theta3, R=1.5):
    """``(dtheta2/dx, dtheta3/dx)`` of eq 2.31."""
    s2, c2 = np.sin(theta2), np.cos(theta2)
    s23, c23 = np.sin(theta2 + theta3), np.cos(theta2 + theta3)
    den = R * (s2 * c23 - s23 * c2)
    return np.array([-c23 / den, (c2 + c23) / den])


def acc_eq_2_35(theta2, theta3, t2d, t3d, xdd, R=1.5, printed=False):
    """``(theta2dd, theta3dd)`` of eq 2.35 with the erratum-16 fix (``printed=True``: as printed)."""
    s3, c3 = np.sin(theta3), np.cos(theta3)
    c2, c23 = np.cos(theta2), np.cos(theta2 + theta3)
    t2dd = (xdd * c23 + (R * c3 + R) * t2d**2 + R * t3d**2 + 2 * R * t2d * t3d) / (R * s3)
    cross = 3 * R if printed else 2 * R
    t3dd = (-xdd * (c2 + c23) - (2 * R * c3 + 2 * R) * t2d**2 - (R * c3 + R) * t3d**2
            - (2 * R * c3 + cross) * t2d * t3d) / (R * s3)
    return np.array([t2dd, t3dd])


@partial(jax.jit, compiler_options=_FAST_COMPILE)
def _reduced_id(padded, qr, qdr, qddr, Z, R, sign):
    def full(qr):
        t2, t3 = ik_eq_2_26(qr[1], Z=Z, R=R, sign=sign)
        return _pad_q(jnp.stack([qr[0], t2, t3]), padded.mass.shape[0])

    def reduced_lagrangian(qr, qdr):
        theta, theta_d = jax.jvp(full, (qr,), (qdr,))
        return lagrangian(padded, theta, theta_d)

    return jax.vmap(partial(euler_lagrange, reduced_lagrangian))(qr, qdr, qddr)


def reduced_mvg(robot3r, qr, qdr, Z=1.372, R=1.5, sign=1.0):
    """``(M_r, V_r, G_r)`` in ``(theta1, x)`` from ``L_r(q_r, qd_r) = L(theta(q_r), J qd_r)``.

    ``theta(q_r) = (theta1, eq 2.26)`` is the oracle IK and the Euler-Lagrange equations of
    ``L_r`` come by autodiff: column j of ``M_r`` is the force at ``qd_r = 0, qdd_r = e_j``
    without gravity, ``V_r`` the force at ``qdd_r = 0`` without gravity, ``G_r`` the force at
    rest with gravity. Batched: ``qr, qdr`` of shape (..., 2).
    """
    qr, qdr = np.broadcast_arrays(np.asarray(qr, dtype=float), np.asarray(qdr, dtype=float))
    padded = pad(robot3r, size=len(robot3r.kinds))
    free = _no_gravity(padded)
    zero = np.zeros_like(qr)
    unit = np.broadcast_to(np.eye(2), qr.shape[:-1] + (2, 2))
    geometry = (float(Z), float(R), float(sign))  # traced: one compilation for every branch and size
    columns = _batched(_reduced_id, free, np.broadcast_to(qr[..., None, :], unit.shape), np.zeros(unit.shape), unit,
                       *geometry)
    coriolis = _batched(_reduced_id, free, qr, qdr, zero, *geometry)
    gravity = _batched(_reduced_id, padded, qr, zero, zero, *geometry)
    return np.swapaxes(columns, -1, -2), coriolis, gravity
