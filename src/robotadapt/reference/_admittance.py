"""Operator-force admittance: the SAM's handle force -> desired joint trajectory (eqs 4.1-4.6).

The thesis writes ``Delta X = K_force F`` per sample (eq 4.1) and maps it to the joints with
the inverse Jacobian (eqs 4.2-4.4): "the harder the user pushes the faster the manipulator
moves". Read as a rate, this is an admittance ``v = k_f R(q) F``: the handle force ``F``
(handle frame), rotated into the base frame by ``R = 0_3R``, sets the Cartesian velocity of
the hand. See ``docs/reference.md`` for the formulas and how smoothness is obtained.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import sam
from ..errors import ConfigError, ModelError
from ._forces import PushProfile, push_pattern
from ._taskmap import AbstractTaskMap, ChainTaskMap
from ._trajectory import Trajectory, check_positive, is_traced, sample_count, sample_times

SINGULARITY_TOLERANCE = 0.05
"""Default smallest ``|det J|`` accepted along an admittance path (for the SAM, ``d >= 5 cm``)."""

SAM_WORKSPACE = (0.3, 2.0)
"""Radial working range of the SAM's hand, ``x = d2`` in m (thesis, Chapter 2)."""

THESIS_FORCE_GAIN = 0.02
"""``k_f`` of the thesis push profile (m/s per N): 25 N of push moves the hand at 0.5 m/s."""

THESIS_START = (0.0, 0.8)
"""Start pose ``(theta1, x)`` of the thesis push profile (rad, m)."""

THESIS_DURATION = 10.0
"""Length of the thesis runs (s)."""

THESIS_PUSHES = (
    (0.5, 2.5, (20.0, -30.0)),
    (3.5, 2.5, (-30.0, 0.0)),
    (6.5, 2.5, (10.0, 35.0)),
)
"""The thesis push pattern: ``(start s, duration s, (f_x, f_y) N in the handle frame)``.

With ``k_f = 0.02`` from ``(theta1, x) = (0, 0.8)``: out to ``x = 1.6 m`` while turning
``+0.462 rad``; swing back ``-0.5 rad``; pull in to ``x = 0.667 m`` turning ``+0.250 rad``.
"""


class _State(eqx.Module):
    q: jax.Array
    force: jax.Array | None
    force_rate: jax.Array | None
    velocity: jax.Array | None


_RK4_NODES = np.array([0.0, 0.5, 0.5, 1.0])
_RK4_WEIGHTS = np.array([1.0, 2.0, 2.0, 1.0]) / 6.0


def _rk4(rates, t, state, h):
    """One classical RK4 step. Stage ``i`` evaluates ``rates`` at ``t + c_i h`` and
    ``state + c_i h k_{i-1}``; the stages run in a loop so that ``rates`` is traced (and
    compiled) once rather than four times."""

    def shift(base, slope, scale):
        return jax.tree_util.tree_map(lambda y, k: y + scale * k, base, slope)

    def stage(carry, node_weight):
        previous, total = carry
        node, weight = node_weight
        slope = rates(t + node * h, shift(state, previous, node * h))
        return (slope, shift(total, slope, weight)), None

    zero = jax.tree_util.tree_map(jnp.zeros_like, state)
    (_, total), _ = jax.lax.scan(stage, (zero, zero), (_RK4_NODES, _RK4_WEIGHTS))
    return shift(state, total, h)


@eqx.filter_jit
def _admittance_core(task_map, force, q0, k_f, bandwidth, mass, n_samples, dt, substeps):
    filtered, inertial = bandwidth is not None, mass is not None

    def velocity_of(q, handle_force, state):
        world_force = task_map.rotation(q) @ handle_force
        velocity = state.velocity if inertial else k_f * world_force
        return world_force, velocity

    def rates(t, state):
        handle_force = state.force if filtered else force(t)
        world_force, velocity = velocity_of(state.q, handle_force, state)
        return _State(
            q=jnp.linalg.solve(task_map.jacobian(state.q), velocity),
            force=state.force_rate if filtered else None,
            force_rate=(bandwidth**2 * (force(t) - state.force) - 2.0 * bandwidth * state.force_rate
                        if filtered else None),
            velocity=(world_force - velocity / k_f) / mass if inertial else None,
        )

    def outputs(t, state):
        if filtered:
            handle_force, handle_force_rate = state.force, state.force_rate
        else:
            handle_force, handle_force_rate = jax.jvp(force, (t,), (jnp.ones_like(t),))
        q = state.q
        world_force, velocity = velocity_of(q, handle_force, state)
        jacobian = task_map.jacobian(q)
        qd = jnp.linalg.solve(jacobian, velocity)
        if inertial:
            acceleration = (world_force - velocity / k_f) / mass
        else:
            acceleration = k_f * (task_map.rotation_rate(q, qd) @ handle_force
                                  + task_map.rotation(q) @ handle_force_rate)
        qdd = jnp.linalg.solve(jacobian, acceleration - task_map.jacobian_rate(q, qd))
        return q, qd, qdd, task_map.position(q), velocity, acceleration, handle_force, jnp.linalg.det(jacobian)

    force0 = force(jnp.zeros(()))
    state0 = _State(q=q0, force=force0 if filtered else None,
                    force_rate=jnp.zeros_like(force0) if filtered else None,
                    velocity=k_f * task_map.rotation(q0) @ force0 if inertial else None)
    h = dt / substeps

    def sample_step(state, index):
        def sub_step(j, s):
            return _rk4(rates, index * dt + j * h, s, h)

        state = jax.lax.fori_loop(0, substeps, sub_step, state)
        return state, state

    _, later = jax.lax.scan(sample_step, state0, jnp.arange(n_samples - 1, dtype=float))
    states = jax.tree_util.tree_map(lambda first, rest: jnp.concatenate([first[None], rest]), state0, later)
    return jax.vmap(outputs)(jnp.arange(n_samples, dtype=float) * dt, states)


def _bounds(value, fill, n, name):
    if value is None:
        return np.full(n, fill)
    array = np.asarray(value, dtype=float)
    if array.shape != (n,) or np.isnan(array).any():
        raise ConfigError(f"{name} must be {n} numbers (use +-inf for no limit), got {value!r}")
    return array


@eqx.filter_jit
def _path_measures(task_map, q):
    """``det J`` and the hand position at every row of ``q`` (N, n)."""
    return jax.vmap(lambda c: (jnp.linalg.det(task_map.jacobian(c)), task_map.position(c)))(q)


def _outside(q, q_min, q_max):
    """Per row of ``q`` (N, n): ``(below, above)`` masks (N, n) of the coordinate bounds."""
    return q < q_min, q > q_max


def _violations(t, q, rates, det, hand, q_min, q_max, tolerance):
    """First sample that breaks the path conditions, as ``(index, message)``, or ``None``.

    ``det`` (N,) and ``hand`` (N, m) are ``det J`` and the hand position at each sample.
    """
    q, det, hand = np.asarray(q), np.asarray(det), np.asarray(hand)
    pose_finite = np.isfinite(q).all(axis=-1)
    finite = pose_finite & np.all([np.isfinite(np.asarray(r)).all(axis=-1) for r in rates], axis=0)
    singular = pose_finite & ~(np.abs(det) >= tolerance)
    below, above = _outside(q, q_min, q_max)
    outside = pose_finite & (below.any(axis=1) | above.any(axis=1))
    bad = ~finite | singular | outside
    if not bad.any():
        return None
    k = int(np.argmax(bad))
    pose = f"q = {q[k].tolist()}, hand at x = {hand[k].tolist()} m"
    if singular[k]:
        return k, (
            f"comes within the singularity tolerance at t = {t[k]:.6g} s (sample {k}): {pose}, "
            f"|det J| = {abs(det[k]):.4g} < {tolerance}. Keep the path away from the singular pose "
            f"(for the SAM: x = d2 near 0) by changing the force profile, k_f or the start pose"
        )
    if outside[k]:
        i = int(np.argmax(below[k] | above[k]))
        side, limit = ("below the lower", q_min[i]) if below[k, i] else ("above the upper", q_max[i])
        return k, (
            f"leaves the workspace at t = {t[k]:.6g} s (sample {k}): {pose}; coordinate {i} = {float(q[k, i])!r} is "
            f"{side} bound {float(limit)!r}. Change the force profile, k_f or the start pose, or widen the bounds"
        )
    last = max(k - 1, 0)
    return k, (
        f"became non-finite at t = {t[k]:.6g} s (sample {k}); the last finite pose, at t = {t[last]:.6g} s, "
        f"is q = {q[last].tolist()}, |det J| = {abs(det[last]):.4g}. Lower the force or k_f, or shorten dt"
    )


def check_path(trajectory: Trajectory, task_map: AbstractTaskMap, *, q_min=None, q_max=None,
               singularity_tolerance: float = SINGULARITY_TOLERANCE) -> None:
    """Raise at the first sample of a trajectory that is non-finite, near-singular or outside bounds.

    :func:`admittance` calls this on its result; call it yourself on each member of a
    batch generated under ``vmap`` (where the generator cannot raise).

    Parameters
    ----------
    trajectory : Trajectory
        One (unbatched) trajectory.
    task_map : AbstractTaskMap
        Its kinematics (gives ``det J`` and the hand position).
    q_min, q_max : array_like, shape (n,), optional
        Coordinate bounds (``+-inf`` for none).
    singularity_tolerance : float
        Smallest ``|det J|`` accepted.

    Raises
    ------
    ModelError
        Naming the time, the sample, the pose ``q`` and hand position, and the violated
        condition.
    """
    n = trajectory.n_dof
    q = np.asarray(trajectory.q)
    det, hand = _path_measures(task_map, jnp.asarray(np.where(np.isfinite(q), q, 0.0)))
    found = _violations(np.asarray(trajectory.t), q, (trajectory.qd, trajectory.qdd), det, hand,
                        _bounds(q_min, -np.inf, n, "q_min"), _bounds(q_max, np.inf, n, "q_max"),
                        float(singularity_tolerance))
    if found is not None:
        raise ModelError(f"the path {found[1]}")


def admittance(task_map: AbstractTaskMap, force: Callable, q0, *, k_f, duration, dt,
               filter_bandwidth=None, admittance_mass=None, substeps: int = 1,
               q_min=None, q_max=None, singularity_tolerance: float = SINGULARITY_TOLERANCE) -> Trajectory:
    """Desired trajectory from an operator's handle force (thesis eqs 4.1-4.6, as an admittance).

    The hand's Cartesian velocity follows the handle force (``m = n`` components)::

        F_f'' = w_f^2 (F(t) - F_f) - 2 w_f F_f'     (optional transducer filter, w_f = filter_bandwidth)
        v = k_f R(q) F_f                             (pure gain, default), or
        M_a v' + v / k_f = R(q) F_f                  (mass-damper, M_a = admittance_mass)
        qd = J(q)^-1 v,   qdd = J(q)^-1 (a - Jdot qd)

    with ``a = k_f (Rdot F_f + R F_f')`` (gain) or ``a = v'`` (mass-damper). Without the filter
    ``F_f = F(t)`` and ``F_f' = dF/dt`` by forward-mode autodiff of the profile. ``q`` (and the
    filter and velocity states) are integrated by RK4 with ``substeps`` steps per sample;
    ``qd`` and ``qdd`` are evaluated from the integrator state at each sample, never by
    differencing samples.

    Parameters
    ----------
    task_map : AbstractTaskMap
        Kinematics ``p(q)``, ``J(q)`` and handle rotation ``R(q)`` (``m = n``).
    force : callable
        ``F(t) -> (m,)`` handle force (N), JAX-traceable in the scalar time ``t`` (s); e.g. a
        :class:`PushProfile` or :class:`SampledForce`.
    q0 : array_like, shape (n,)
        Start pose.
    k_f : float
        Force gain (m/s per N), ``> 0`` (the thesis's ``K_force``); may be traced (``vmap``).
    duration, dt : float
        Length of the run and sample period (s); ``duration`` a whole multiple of ``dt``.
    filter_bandwidth : float, optional
        ``w_f`` (rad/s) of a critically damped second-order low-pass on the force, started at
        rest at ``F(0)``; the DC gain is 1, the lag ``2 / w_f`` s.
    admittance_mass : float, optional
        ``M_a`` (kg) of a mass-damper admittance with damping ``1 / k_f``: time constant
        ``M_a k_f``; the velocity starts at ``k_f R(q0) F(0)``.
    substeps : int
        RK4 steps per sample period.
    q_min, q_max : array_like, shape (n,), optional
        Workspace bounds on the coordinates (``+-inf`` for none), checked at every sample.
    singularity_tolerance : float
        Smallest ``|det J|`` accepted at every sample.

    Returns
    -------
    Trajectory
        ``q, qd, qdd`` and the hand's ``x, xd, xdd`` (base frame) and the (filtered) handle
        ``force``.

    Raises
    ------
    ConfigError
        For invalid numbers or mismatched force and task dimensions.
    ModelError
        When the start pose or any sample is near-singular, outside the bounds or
        non-finite; the message gives the time and pose. These checks run only when the
        result is concrete: under ``jit`` or ``vmap`` call :func:`check_path` on the result.

    Examples
    --------
    >>> import robotadapt as ra
    >>> push = PushProfile([0.0], [1.0], [[0.0, -30.0]])   # push the handle away from the column
    >>> traj = admittance(sam_task_map(), push, [0.0, 0.8], k_f=0.02, duration=1.0, dt=0.01)
    >>> round(float(traj.q[-1, 1]), 6)   # x grows by k_f * 30 N * (8/15) * 1 s
    1.12
    """
    if not isinstance(task_map, AbstractTaskMap):
        raise ConfigError(f"task_map must be an AbstractTaskMap (e.g. ChainTaskMap), got {type(task_map).__name__}")
    if not callable(force):
        raise ConfigError(f"force must be a callable F(t) -> (m,), got {type(force).__name__}")
    q0 = jnp.asarray(q0, dtype=float)
    if q0.ndim != 1:
        raise ConfigError(f"q0 must have shape (n,), got shape {q0.shape}")
    n = q0.shape[0]
    check_positive(k_f, "k_f", "m/(N s)")
    for name, value in (("filter_bandwidth", filter_bandwidth), ("admittance_mass", admittance_mass)):
        if value is not None:
            check_positive(value, name, "rad/s" if name == "filter_bandwidth" else "kg")
    if not (isinstance(substeps, int) and substeps >= 1):
        raise ConfigError(f"substeps must be an integer >= 1, got {substeps!r}")
    check_positive(singularity_tolerance, "singularity_tolerance", "(units of det J)")
    n_samples = sample_count(duration, dt)
    try:
        shapes = jax.eval_shape(lambda q: (task_map.position(q), task_map.jacobian(q), task_map.rotation(q)), q0)
        force_shape = jax.eval_shape(force, jnp.zeros(())).shape
    except Exception as error:  # a wrong-sized q0 or a profile that is not traceable
        raise ConfigError(f"could not evaluate the task map at q0 (shape {q0.shape}) or force(t): {error}") from error
    m = shapes[0].shape
    if shapes[1].shape != (*m, n) or len(m) != 1 or m[0] != n or shapes[2].shape != (n, n):
        raise ConfigError(
            f"the task map must give a square Jacobian for this {n}-coordinate q0: position {m}, "
            f"jacobian {shapes[1].shape}, rotation {shapes[2].shape}; choose n Cartesian rows"
        )
    if force_shape != (n,):
        raise ConfigError(f"force(t) must have shape ({n},), one component per Cartesian row, got {force_shape}")
    low, high = _bounds(q_min, -np.inf, n, "q_min"), _bounds(q_max, np.inf, n, "q_max")
    if not is_traced(q0):
        below, above = _outside(np.asarray(q0)[None], low, high)
        if below.any() or above.any():
            raise ModelError(f"the start pose q0 = {np.asarray(q0).tolist()} lies outside the bounds "
                             f"q_min = {low.tolist()}, q_max = {high.tolist()}; start inside the workspace")

    def maybe(value):
        return None if value is None else jnp.asarray(value, dtype=float)

    q, qd, qdd, x, xd, xdd, handle_force, det = _admittance_core(
        task_map, force, q0, jnp.asarray(k_f, dtype=float), maybe(filter_bandwidth), maybe(admittance_mass),
        n_samples, jnp.asarray(dt, dtype=float), substeps)
    t = sample_times(n_samples, dt)
    if not is_traced(q, qd, qdd):
        found = _violations(np.asarray(t), q, (qd, qdd), det, x, low, high, float(singularity_tolerance))
        if found is not None:
            raise ModelError(f"the path {found[1]}")
    return Trajectory(t, q, qd, qdd, x=x, xd=xd, xdd=xdd, force=handle_force, dt=float(dt))


def sam_task_map(L2: float = sam.Z_DEFAULT) -> ChainTaskMap:
    """The SAM's hand on the RP model: frame {3}, horizontal rows ``(x, y)``, coordinates ``(theta1, d2)``.

    ``p = (d2 c1, d2 s1)``, ``J`` is eq 4.6 (``det J = -d2``) and the handle frame is frame
    {3} of eq 2.5 (erratum 4 corrected): its x axis is tangential (``+theta1`` direction),
    its y axis points radially *inwards*, so ``theta1' = k_f f_x / d2`` and ``d2' = -k_f f_y``.
    """
    return ChainTaskMap(sam.simple_chain(sam.TABLE_4_1_TRUE, L2=L2), rows=(0, 1), frame=-1)


def sam_admittance(force: Callable, *, duration, dt, k_f=THESIS_FORCE_GAIN, q0=THESIS_START,
                   x_range=SAM_WORKSPACE, filter_bandwidth=None, admittance_mass=None, substeps: int = 1,
                   singularity_tolerance: float = SINGULARITY_TOLERANCE) -> Trajectory:
    """:func:`admittance` for the SAM: handle force ``(f_x, f_y)`` (N) -> ``(theta1, x)`` trajectory.

    Parameters
    ----------
    force : callable
        ``F(t) -> (2,)``, handle-frame force (N): ``f_x`` tangential, ``f_y`` radially inwards.
    x_range : (float, float) or None
        Radial workspace ``[x_min, x_max]`` (m) checked at every sample; ``None`` for none.
    duration, dt, k_f, q0, filter_bandwidth, admittance_mass, substeps, singularity_tolerance
        As in :func:`admittance`; ``q0 = (theta1 rad, x m)``.

    Returns
    -------
    Trajectory
        In the coordinates ``(theta1, x)`` shared by the simple and the constrained complex model.
    """
    if x_range is None:
        q_min = q_max = None
    else:
        low, high = (float(v) for v in x_range)
        if not low < high:
            raise ConfigError(f"x_range must be (x_min, x_max) with x_min < x_max in m, got {x_range!r}")
        q_min, q_max = (-np.inf, low), (np.inf, high)
    return admittance(sam_task_map(), force, q0, k_f=k_f, duration=duration, dt=dt,
                      filter_bandwidth=filter_bandwidth, admittance_mass=admittance_mass, substeps=substeps,
                      q_min=q_min, q_max=q_max, singularity_tolerance=singularity_tolerance)


def thesis_push_profile(shape: str = "minimum_jerk") -> PushProfile:
    """The operator push pattern for the thesis runs (10 s, payload step at 2 s), see :data:`THESIS_PUSHES`.

    Three bell-shaped pushes of 2.5 s with rests between (handle frame, N):

    1. 0.5-3.0 s, peak ``(+20, -30)``: push out radially while turning the base; the hand is
       at 92 % of its peak speed (0.72 m/s) at t = 2 s, when the payload is picked up;
    2. 3.5-6.0 s, peak ``(-30, 0)``: swing the base back at x = 1.6 m (0.6 m/s peak);
    3. 6.5-9.0 s, peak ``(+10, +35)``: pull the load back in (0.73 m/s peak), then rest.

    Examples
    --------
    >>> [round(float(f), 9) for f in thesis_push_profile()(2.0)]   # 92.16 % of the first peak
    [18.432, -27.648]
    """
    return push_pattern(THESIS_PUSHES, shape=shape)


def thesis_trajectory(dt: float = 1e-3, substeps: int = 1) -> Trajectory:
    """The thesis's desired trajectory: :func:`thesis_push_profile` through :func:`sam_admittance`.

    ``k_f = 0.02`` m/(N s), start ``(theta1, x) = (0, 0.8)``, 10 s, checked against the
    radial workspace ``[0.3, 2.0]`` m.
    """
    return sam_admittance(thesis_push_profile(), duration=THESIS_DURATION, dt=dt, substeps=substeps)
