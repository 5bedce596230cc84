"""Operator-force admittance: the SAM's handle force -> desired joint trajectory (eqs 4.1-4.6).

The thesis writes ``Delta X = K_force F`` per sample (eq 4.1) and maps it to the joints with
the inverse Jacobian (eqs 4.2-4.4): "the harder the user pushes the faster the manipulator
moves". Read as a rate, this is an admittance ``v = k_f R(q) F``: the handle force ``F``
(handle frame), rotated into the base frame by ``R = 0_3R``, sets the Cartesian velocity of
the hand. See ``docs/reference.md`` for the formulas and how smoothness is obtained.
"""

from __future__ import annotations

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError, ModelError
from ._cache import cached_arrays
from ._taskmap import AbstractTaskMap
from ._trajectory import Trajectory, check_positive, is_traced, sample_count, sample_times
from ._transducer import AbstractForceFilter, ForceTransducer

SINGULARITY_TOLERANCE = 0.05
"""Default smallest ``|det J|`` accepted along an admittance path (for the SAM, ``d >= 5 cm``)."""
_OUTPUTS = ("q", "qd", "qdd", "x", "xd", "xdd", "force")
"""The sampled arrays of :func:`admittance`'s :class:`Trajectory` (besides ``t``), as cached on disk."""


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


class _Law(eqx.Module):
    """The admittance's physics, shared by the precomputed (:func:`admittance`) and the online
    (:class:`OnlineAdmittance`) generators: the state's rates, one sample of RK4, the outputs.

    ``force`` is the handle force over the current sample, ``F(t) -> (m,)``: the operator's
    profile itself (continuous ideal sensor), or the held reading of a sampled transducer.
    """

    task_map: AbstractTaskMap
    k_f: jax.Array
    bandwidth: jax.Array | None
    mass: jax.Array | None

    def start(self, q0, force0) -> _State:
        """The state at ``t = 0``: ``q0``, a filter at rest at ``force0``, ``v(0) = k_f R(q0) force0``."""
        filtered, inertial = self.bandwidth is not None, self.mass is not None
        return _State(q=q0, force=force0 if filtered else None,
                      force_rate=jnp.zeros_like(force0) if filtered else None,
                      velocity=self.k_f * self.task_map.rotation(q0) @ force0 if inertial else None)

    def _velocity(self, q, handle_force, state):
        world_force = self.task_map.rotation(q) @ handle_force
        velocity = state.velocity if self.mass is not None else self.k_f * world_force
        return world_force, velocity

    def rates(self, force, t, state) -> _State:
        filtered, inertial = self.bandwidth is not None, self.mass is not None
        bandwidth, k_f, mass = self.bandwidth, self.k_f, self.mass
        handle_force = state.force if filtered else force(t)
        world_force, velocity = self._velocity(state.q, handle_force, state)
        return _State(
            q=jnp.linalg.solve(self.task_map.jacobian(state.q), velocity),
            force=state.force_rate if filtered else None,
            force_rate=(bandwidth**2 * (force(t) - state.force) - 2.0 * bandwidth * state.force_rate
                        if filtered else None),
            velocity=(world_force - velocity / k_f) / mass if inertial else None,
        )

    def advance(self, force, state, index, dt, substeps) -> _State:
        """The state one sample period on, from sample ``index`` (a float), by ``substeps`` RK4 steps."""
        h = dt / substeps

        def sub_step(j, s):
            return _rk4(lambda t, y: self.rates(force, t, y), index * dt + j * h, s, h)

        return jax.lax.fori_loop(0, substeps, sub_step, state)

    def outputs(self, force, t, state):
        """``(q, qd, qdd, x, xd, xdd, handle force, det J)`` at time ``t`` from the state."""
        task_map, k_f = self.task_map, self.k_f
        if self.bandwidth is not None:
            handle_force, handle_force_rate = state.force, state.force_rate
        else:
            handle_force, handle_force_rate = jax.jvp(force, (t,), (jnp.ones_like(t),))
        q = state.q
        world_force, velocity = self._velocity(q, handle_force, state)
        jacobian = task_map.jacobian(q)
        qd = jnp.linalg.solve(jacobian, velocity)
        if self.mass is not None:
            acceleration = (world_force - velocity / k_f) / self.mass
        else:
            acceleration = k_f * (task_map.rotation_rate(q, qd) @ handle_force
                                  + task_map.rotation(q) @ handle_force_rate)
        qdd = jnp.linalg.solve(jacobian, acceleration - task_map.jacobian_rate(q, qd))
        return q, qd, qdd, task_map.position(q), velocity, acceleration, handle_force, jnp.linalg.det(jacobian)


@eqx.filter_jit
def _admittance_core(task_map, force, q0, k_f, bandwidth, mass, n_samples, dt, substeps):
    law = _Law(task_map, k_f, bandwidth, mass)
    state0 = law.start(q0, force(jnp.zeros(())))

    def sample_step(state, index):
        state = law.advance(force, state, index, dt, substeps)
        return state, state

    _, later = jax.lax.scan(sample_step, state0, jnp.arange(n_samples - 1, dtype=float))
    states = jax.tree_util.tree_map(lambda first, rest: jnp.concatenate([first[None], rest]), state0, later)
    return jax.vmap(lambda t, state: law.outputs(force, t, state))(jnp.arange(n_samples, dtype=float) * dt, states)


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


def _maybe(value):
    return None if value is None else jnp.asarray(value, dtype=float)


def _checked_arguments(task_map, force, q0, k_f, duration, dt, filter_bandwidth, admittance_mass, substeps,
                       q_min, q_max, singularity_tolerance):
    """The checks shared by :func:`admittance` and :class:`OnlineAdmittance`: ``(q0, n_samples, q_min, q_max)``."""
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
    return q0, n_samples, low, high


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

    Notes
    -----
    The samples of concrete arguments are cached on disk (:mod:`robotadapt.reference._cache`,
    keyed by every number, the tree structure and the code that computes them): a second
    process asking for the same trajectory reads the identical arrays instead of tracing the
    integrator again.

    Examples
    --------
    >>> from robotadapt.reference import PushProfile
    >>> from robotadapt.sam._push import sam_task_map
    >>> push = PushProfile([0.0], [1.0], [[0.0, -30.0]])   # push the handle away from the column
    >>> traj = admittance(sam_task_map(), push, [0.0, 0.8], k_f=0.02, duration=1.0, dt=0.01)
    >>> round(float(traj.q[-1, 1]), 6)   # x grows by k_f * 30 N * (8/15) * 1 s
    1.12
    """

    def compute():
        checked_q0, n_samples, low, high = _checked_arguments(
            task_map, force, q0, k_f, duration, dt, filter_bandwidth, admittance_mass, substeps, q_min, q_max,
            singularity_tolerance)
        outputs = _admittance_core(
            task_map, force, checked_q0, jnp.asarray(k_f, dtype=float), _maybe(filter_bandwidth),
            _maybe(admittance_mass), n_samples, jnp.asarray(dt, dtype=float), substeps)
        q, qd, qdd, x, xd, xdd, handle_force, det = outputs
        if not is_traced(q, qd, qdd):
            found = _violations(np.asarray(sample_times(n_samples, dt)), q, (qd, qdd), det, x, low, high,
                                float(singularity_tolerance))
            if found is not None:
                raise ModelError(f"the path {found[1]}")
        return dict(zip(_OUTPUTS, outputs[:-1]))

    # The samples are a pure function of the arguments: a later process reads them from disk (._cache).
    inputs = (task_map, force, q0, k_f, duration, dt, filter_bandwidth, admittance_mass, substeps, q_min, q_max,
              singularity_tolerance)
    samples = {name: jnp.asarray(value) for name, value in
               cached_arrays("admittance", inputs, _OUTPUTS, compute).items()}
    t = sample_times(samples["q"].shape[0], dt)
    return Trajectory(t, samples["q"], samples["qd"], samples["qdd"], x=samples["x"], xd=samples["xd"],
                      xdd=samples["xdd"], force=samples["force"], dt=float(dt))


class OnlineState(eqx.Module):
    """The evolving state of an :class:`OnlineAdmittance` between samples.

    ``admittance``: the integrator's state at the current sample; ``sensor``, ``filter``: the
    transducer's and the filter's states (``None`` without them); ``force, force_rate``: the
    handle force the admittance sees over the current sample (N, N/s, ``(m,)``; ``None`` for
    the continuous ideal sensor); ``setpoint``: ``(q, qd, qdd)`` at the current sample.
    """

    admittance: _State
    sensor: object
    filter: object
    force: jax.Array | None
    force_rate: jax.Array | None
    setpoint: tuple


class OnlineAdmittance(eqx.Module):
    """The admittance of :func:`admittance`, generated online inside the simulation loop from the *measured* force.

    Pass it as the ``reference`` of :func:`robotadapt.sim.simulate`. At each sample ``t_k`` the
    loop reads the setpoint ``(q_d, qd_d, qdd_d)`` from the state and then advances the state
    one sample. The physics of a sample (the state's rates, RK4, the outputs) is the one of
    :func:`admittance` (the same code); what differs is the force the admittance sees:

    * no ``transducer`` and no ``filter``: the continuous ideal sensor, the profile ``F(t)``
      itself at every RK4 stage and its exact rate: the setpoints equal :func:`admittance`'s
      samples (to rounding, tested);
    * otherwise the sampled chain ``F(t_k) -> transducer -> filter``: its output ``F_k`` and a
      rate ``F'_k`` (the filter's estimate where it has one, the Kalman filter's; else the
      backward difference ``(F_k - F_{k-1}) / dt``, 0 at the first sample) drive the
      admittance over ``[t_k, t_k+1)`` as ``F_k + F'_k (t - t_k)``, so the transducer's noise
      reaches ``q_d``, ``qd_d = J^-1 k_f R F_k`` and ``qdd_d`` (through ``F'_k``) as on the real
      device, where the admittance runs on the samples (thesis eq 4.1: ``Delta X = K_force F``
      per sample, differentiated for the acceleration).

    The noise is drawn from the run's ``seed``; every number (gain, peaks, noise levels,
    filter coefficients) is a pytree leaf, so runs that differ only in numbers share one
    compiled loop (``simulate_batch`` with a reference per run) and gradients flow through it
    (a quantiser's rounding has zero derivative).

    Parameters
    ----------
    task_map, force, q0, k_f, duration, dt, filter_bandwidth, admittance_mass, substeps, q_min, q_max, singularity_tolerance
        As in :func:`admittance` (``filter_bandwidth``: the continuous critically damped filter
        of :func:`admittance`, here fed the held readings).
    transducer : ForceTransducer, optional
        The sensor between the operator and the admittance.
    filter : AbstractForceFilter, optional
        A discrete filter of the readings (designed for the same ``dt``).

    Raises
    ------
    ConfigError
        As :func:`admittance`, and for a filter designed for another ``dt``.
    ModelError
        For a start pose outside the bounds. The path itself is checked after the run
        (:func:`robotadapt.sim.simulate` with ``check=True``, by :func:`check_path`).

    Examples
    --------
    >>> from robotadapt.reference import PushProfile, FunctionTaskMap
    >>> import jax, jax.numpy as jnp
    >>> polar = FunctionTaskMap(lambda q: jnp.stack([q[1] * jnp.cos(q[0]), q[1] * jnp.sin(q[0])]))
    >>> online = OnlineAdmittance(polar, PushProfile([0.0], [1.0], [[0.0, 30.0]]), [0.0, 0.8], k_f=0.02,
    ...                           duration=1.0, dt=0.01)
    >>> online.n_samples, online.t.shape
    (101, (101,))
    """

    task_map: AbstractTaskMap
    force: Callable
    q0: jax.Array
    k_f: jax.Array
    filter_bandwidth: jax.Array | None
    admittance_mass: jax.Array | None
    transducer: ForceTransducer | None
    filter: AbstractForceFilter | None
    q_min: jax.Array
    q_max: jax.Array
    singularity_tolerance: jax.Array
    n_samples: int = eqx.field(static=True)
    dt: float = eqx.field(static=True)
    substeps: int = eqx.field(static=True)

    def __init__(self, task_map: AbstractTaskMap, force: Callable, q0, *, k_f, duration, dt, transducer=None,
                 filter=None, filter_bandwidth=None, admittance_mass=None, substeps: int = 1, q_min=None,
                 q_max=None, singularity_tolerance: float = SINGULARITY_TOLERANCE):
        q0, n_samples, low, high = _checked_arguments(task_map, force, q0, k_f, duration, dt, filter_bandwidth,
                                                      admittance_mass, substeps, q_min, q_max, singularity_tolerance)
        if transducer is not None and not isinstance(transducer, ForceTransducer):
            raise ConfigError(f"transducer must be a ForceTransducer or None, got {type(transducer).__name__}")
        if filter is not None:
            if not isinstance(filter, AbstractForceFilter):
                raise ConfigError(f"filter must be a force filter (e.g. butterworth(...)) or None, "
                                  f"got {type(filter).__name__}")
            if abs(filter.dt - float(dt)) > 1e-12 * float(dt):
                raise ConfigError(f"the filter was designed for dt = {filter.dt!r} s but the admittance samples at "
                                  f"dt = {float(dt)!r} s; design it for the run's dt")
        self.task_map, self.force, self.q0 = task_map, force, q0
        self.k_f = jnp.asarray(k_f, dtype=float)
        self.filter_bandwidth, self.admittance_mass = _maybe(filter_bandwidth), _maybe(admittance_mass)
        self.transducer, self.filter = transducer, filter
        # Only the eager check after a run reads them; as array leaves they do not key the compiled loop.
        self.q_min, self.q_max = jnp.asarray(low), jnp.asarray(high)
        self.singularity_tolerance = jnp.asarray(singularity_tolerance, dtype=float)
        self.n_samples, self.dt, self.substeps = n_samples, float(dt), substeps

    @property
    def t(self) -> jax.Array:
        """Sample times ``k dt`` (s), ``(N,)``."""
        return sample_times(self.n_samples, self.dt)

    @property
    def n_dof(self) -> int:
        """Number of coordinates ``n``."""
        return self.q0.shape[0]

    @property
    def sampled(self) -> bool:
        """Whether the admittance sees sampled readings (a transducer or a filter) rather than ``F(t)``."""
        return self.transducer is not None or self.filter is not None

    def _law(self) -> _Law:
        return _Law(self.task_map, self.k_f, self.filter_bandwidth, self.admittance_mass)

    def _read(self, sensor, filter_state, key, t, previous):
        """One sample of the chain ``F(t) -> transducer -> filter``: ``(force, rate, sensor, filter)``.

        Without a rate from the filter the rate is the backward difference from ``previous``
        (the last sample's force; ``None`` at the first sample: rate 0).
        """
        force = self.force(t)
        if self.transducer is not None:
            force, sensor = self.transducer.measure(sensor, key, force, self.dt)
        rate = None
        if self.filter is not None:
            force, rate, filter_state = self.filter.step(filter_state, force)
        if rate is None:
            rate = jnp.zeros_like(force) if previous is None else (force - previous) / self.dt
        return force, rate, sensor, filter_state

    def _setpoint(self, law, admittance_state, force, force_rate, t):
        force_fn = self.force if not self.sampled else (lambda time: force + force_rate * (time - t))
        q, qd, qdd = law.outputs(force_fn, t, admittance_state)[:3]
        return q, qd, qdd

    def start(self, key) -> OnlineState:
        """The state at ``t = 0``, the first reading drawn with ``key`` (the sensor's initial noise too)."""
        law, t0 = self._law(), jnp.zeros(())
        force0 = self.force(t0)
        sensor = filter_state = force = rate = None
        if self.sampled:
            init_key, read_key = jax.random.split(key)
            sensor = None if self.transducer is None else self.transducer.init(init_key, force0)
            filter_state = None if self.filter is None else self.filter.init(force0)
            force, rate, sensor, filter_state = self._read(sensor, filter_state, read_key, t0, None)
        admittance_state = law.start(self.q0, force0 if force is None else force)
        return OnlineState(admittance_state, sensor, filter_state, force, rate,
                           self._setpoint(law, admittance_state, force, rate, t0))

    def advance(self, state: OnlineState, index, key) -> OnlineState:
        """The state at sample ``index + 1`` from the one at ``index`` (an integer); ``key`` draws its reading."""
        law, dt = self._law(), jnp.asarray(self.dt)
        index = jnp.asarray(index, dtype=float)
        t_k, t_next = index * dt, (index + 1.0) * dt
        if self.sampled:
            force, rate = state.force, state.force_rate
            held = lambda t: force + rate * (t - t_k)  # noqa: E731
        else:
            held = self.force
        admittance_state = law.advance(held, state.admittance, index, dt, self.substeps)
        force = rate = None
        sensor, filter_state = state.sensor, state.filter
        if self.sampled:
            force, rate, sensor, filter_state = self._read(sensor, filter_state, key, t_next, state.force)
        return OnlineState(admittance_state, sensor, filter_state, force, rate,
                           self._setpoint(law, admittance_state, force, rate, t_next))

    def precomputed(self) -> Trajectory:
        """:func:`admittance` with the same task map, profile and options: the continuous ideal sensor."""
        return admittance(self.task_map, self.force, self.q0, k_f=self.k_f, duration=(self.n_samples - 1) * self.dt,
                          dt=self.dt, filter_bandwidth=self.filter_bandwidth, admittance_mass=self.admittance_mass,
                          substeps=self.substeps, q_min=np.asarray(self.q_min), q_max=np.asarray(self.q_max),
                          singularity_tolerance=float(self.singularity_tolerance))

    def check(self, q, qd, qdd) -> None:
        """:func:`check_path` on the desired samples a run produced (``(N, n)`` each); raises :class:`ModelError`."""
        check_path(Trajectory(self.t, q, qd, qdd, dt=self.dt), self.task_map, q_min=np.asarray(self.q_min),
                   q_max=np.asarray(self.q_max), singularity_tolerance=float(self.singularity_tolerance))
