"""Exciting trajectories: finite Fourier series optimised for the base regressor (Swevers 1997).

Each coordinate follows a periodic finite Fourier series of base frequency ``f`` (period
``T = 1/f``) with ``L`` harmonics::

    q_j(t) = q0_j + sum_{l=1..L} a_jl / (w l) sin(w l t) - b_jl / (w l) cos(w l t),  w = 2 pi f

so ``qd`` and ``qdd`` are exact, and the series repeats: averaging periods averages noise out.
The coefficients ``(q0, a, b)`` minimise a criterion of the base regressor ``W`` stacked at
``n_samples`` times over one period:

* ``"condition"``: the condition number of ``W`` with unit-norm columns (independent of units);
* ``"log-det"``: ``-log det(W_n^T W_n)`` of the same (D-optimality);

under the limits ``lower <= q <= upper``, ``|qd| <= velocity``, ``|qdd| <= acceleration``
(linear in the coefficients) and ``|tau| <= effort`` (nonlinear) at those times, and, for a
model with a valid region (the constrained SAM), a positive validity margin. The problem is
solved by SLSQP (:func:`scipy.optimize.minimize`) with exact JAX gradients.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import scipy.optimize

from ..dynamics.terms import inverse_dynamics, regressor
from ..errors import ConfigError, ModelError
from ..model.constrained import ConstrainedModel
from ._base import base_parameters

CRITERIA = ("condition", "log-det")


def _basis(t, frequency, harmonics):
    """Matrices ``(S, C)`` of shape (len(t), L) and the harmonic rates ``w l``."""
    rates = 2.0 * np.pi * frequency * np.arange(1, harmonics + 1)
    phase = np.outer(t, rates)
    return np.sin(phase), np.cos(phase), rates


@dataclasses.dataclass(frozen=True)
class Excitation:
    """An optimised periodic excitation trajectory.

    Attributes
    ----------
    offset : numpy.ndarray, shape (n_dof,)
        ``q0`` (rad or m).
    a, b : numpy.ndarray, shape (n_dof, harmonics)
        Fourier coefficients (rad/s or m/s).
    frequency : float
        Base frequency ``f`` (Hz); the trajectory repeats every ``1/f`` s.
    criterion : str
    value : float
        The criterion at the optimum.
    condition_number : float
        Of the unit-norm-column base regressor on a fine grid over one period.
    initial_condition_number : float
        The same for the starting coefficients.
    max_limit_ratio : dict
        ``{"q", "qd", "qdd", "tau"}`` -> largest ``|value| / limit`` on the fine grid (<= 1 within limits).
    success : bool
    message : str
    """

    offset: np.ndarray
    a: np.ndarray
    b: np.ndarray
    frequency: float
    criterion: str
    value: float
    condition_number: float
    initial_condition_number: float
    max_limit_ratio: dict
    success: bool
    message: str

    @property
    def period(self) -> float:
        return 1.0 / self.frequency

    def sample(self, t):
        """``q, qd, qdd`` at times ``t`` (s), each of shape ``(len(t), n_dof)``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        S, C, rates = _basis(t, self.frequency, self.a.shape[1])
        q = self.offset + (S / rates) @ self.a.T - (C / rates) @ self.b.T
        qd = C @ self.a.T + S @ self.b.T
        qdd = (-S * rates) @ self.a.T + (C * rates) @ self.b.T
        return q, qd, qdd

    def trajectory(self, duration: float, dt: float):
        """The excitation as a :class:`~robotadapt.reference.Trajectory` the simulator takes."""
        from ..reference import Trajectory
        from ..reference._trajectory import sample_count, sample_times

        t = np.asarray(sample_times(sample_count(duration, dt), dt))
        q, qd, qdd = self.sample(t)
        return Trajectory(jnp.asarray(t), jnp.asarray(q), jnp.asarray(qd), jnp.asarray(qdd), dt=dt)

    def sinusoids(self) -> dict:
        """The series as the arguments of :func:`robotadapt.reference.sinusoids` (a scenario's ``"sinusoids"`` reference).

        ``a/(w l) sin(w l t) - b/(w l) cos(w l t) = A sin(w l t + phi)`` with
        ``A cos(phi) = a/(w l)`` and ``A sin(phi) = -b/(w l)``.

        Returns
        -------
        dict
            ``amplitude``, ``frequency`` (Hz), ``phase`` (rad): lists of shape (harmonics, n_dof);
            ``offset``: list of shape (n_dof,).
        """
        L = self.a.shape[1]
        rates = 2.0 * np.pi * self.frequency * np.arange(1, L + 1)
        sine, cosine = self.a / rates, -self.b / rates
        return {"amplitude": np.hypot(sine, cosine).T.tolist(),
                "frequency": np.tile(self.frequency * np.arange(1, L + 1)[:, None], (1, self.a.shape[0])).tolist(),
                "phase": np.arctan2(cosine, sine).T.tolist(), "offset": self.offset.tolist()}

    def reference_toml(self) -> str:
        """A scenario ``[reference]`` table (``kind = "sinusoids"``) that plays this excitation."""
        data = self.sinusoids()

        def rows(matrix):
            return "[" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in matrix) + "]"

        return "\n".join([
            f"# Excitation: {self.a.shape[1]} harmonics of {self.frequency:g} Hz, condition number "
            f"{self.condition_number:.4g} (criterion {self.criterion})",
            "[reference]", 'kind = "sinusoids"', f"amplitude = {rows(data['amplitude'])}",
            f"frequency = {rows(data['frequency'])}", f"phase = {rows(data['phase'])}",
            "offset = [" + ", ".join(repr(float(v)) for v in data["offset"]) + "]",
        ]) + "\n"

    def write_csv(self, path, coordinate_names, duration: float, dt: float) -> None:
        """Write ``t, q_<c>, qd_<c>, qdd_<c>`` at period ``dt`` for a real controller to play (atomically)."""
        from .._io import atomic_path

        if len(coordinate_names) != self.offset.shape[0]:
            raise ModelError(f"need {self.offset.shape[0]} coordinate names, got {list(coordinate_names)}")
        trajectory = self.trajectory(duration, dt)
        columns = [np.asarray(trajectory.t)]
        header = ["t"]
        for prefix, values in (("q", trajectory.q), ("qd", trajectory.qd), ("qdd", trajectory.qdd)):
            for j, name in enumerate(coordinate_names):
                header.append(f"{prefix}_{name}")
                columns.append(np.asarray(values)[:, j])
        with atomic_path(path) as temporary:
            np.savetxt(temporary, np.column_stack(columns), delimiter=",", header=",".join(header), comments="",
                       fmt="%.12g")


def _limit_array(value, n, default, name):
    array = np.broadcast_to(np.asarray(default if value is None else value, dtype=float), (n,)).copy()
    if np.any(np.isnan(array)):
        raise ConfigError(f"{name} must be numbers, got {array.tolist()}")
    return array


def excitation(model, *, frequency: float = 0.1, harmonics: int = 5, lower=None, upper=None, velocity=None,
               acceleration=None, effort=None, criterion: str = "condition", n_samples: int = 100,
               seed: int = 0, maxiter: int = 100) -> Excitation:
    """Optimise a Fourier-series excitation trajectory for identifying ``model``'s base parameters.

    Parameters
    ----------
    model : AbstractModel
    frequency : float
        Base frequency (Hz).
    harmonics : int
        Number of harmonics ``L`` per coordinate.
    lower, upper : array_like, shape (n_dof,), optional
        Position limits (rad or m); default the model's finite joint limits, else ``-+pi``
        (revolute) and ``-+1`` m (prismatic).
    velocity, acceleration, effort : array_like, shape (n_dof,), optional
        Limits on ``|qd|``, ``|qdd|``, ``|tau|``; default the model's velocity/effort limits
        where finite, else none (acceleration: none).
    criterion : {"condition", "log-det"}
    n_samples : int
        Times per period at which the criterion and the limits are evaluated.
    seed : int
        Of the random start.
    maxiter : int

    Returns
    -------
    Excitation

    Examples
    --------
    >>> import numpy as np, robotadapt as ra
    >>> arm = ra.Chain([ra.Link(mass=1.0, com=[0.5, 0, 0], inertia=np.eye(3) * 0.01),
    ...                 ra.Link(a=1.0, mass=1.0, com=[0.5, 0, 0], inertia=np.eye(3) * 0.01)])
    >>> e = excitation(arm, harmonics=3, lower=[-1, -1], upper=[1, 1], velocity=[2, 2], n_samples=60)
    >>> e.condition_number < e.initial_condition_number, e.max_limit_ratio["qd"] <= 1.0 + 1e-6
    (True, True)
    """
    if criterion not in CRITERIA:
        raise ConfigError(f"criterion must be one of {CRITERIA}, got {criterion!r}")
    if not (frequency > 0.0 and np.isfinite(frequency)):
        raise ConfigError(f"frequency must be a positive number of Hz, got {frequency!r}")
    if int(harmonics) < 1:
        raise ConfigError(f"harmonics must be a positive integer, got {harmonics!r}")
    n, L = model.n_dof, int(harmonics)
    kinds = model.coordinate_kinds
    limits = getattr(model, "limits", None)
    span = np.array([np.pi if kind == "revolute" else 1.0 for kind in kinds])
    lower = _limit_array(lower, n, -span if limits is None else np.where(np.isfinite(limits.lower), limits.lower,
                                                                         -span), "lower")
    upper = _limit_array(upper, n, span if limits is None else np.where(np.isfinite(limits.upper), limits.upper,
                                                                        span), "upper")
    if np.any(upper <= lower):
        raise ConfigError(f"need lower < upper per coordinate, got {lower.tolist()} and {upper.tolist()}")
    inf = np.full(n, np.inf)
    velocity = _limit_array(velocity, n, inf if limits is None else limits.velocity, "velocity")
    acceleration = _limit_array(acceleration, n, inf, "acceleration")
    effort = _limit_array(effort, n, inf if limits is None else limits.effort, "effort")
    base = base_parameters(model)
    independent = list(base.independent)

    t = np.arange(n_samples) / (n_samples * frequency)
    S, C, rates = _basis(t, frequency, L)
    # q = q0 + Pq @ [a; b] per coordinate, linear in the coefficients.
    Pq = np.hstack([S / rates, -C / rates])
    Pv = np.hstack([C, S])
    Pa = np.hstack([-S * rates, C * rates])

    def unpack(x):
        q0 = x[:n]
        coefficients = x[n:].reshape(n, 2 * L)
        return q0, coefficients

    def motion(x):
        q0, c = unpack(x)
        return q0 + Pq @ c.T, Pv @ c.T, Pa @ c.T

    def criterion_value(x):
        q, qd, qdd = motion(x)
        W = regressor(model, q, qd, qdd)[..., independent].reshape(-1, len(independent))
        W = W / jnp.linalg.norm(W, axis=0)
        if criterion == "condition":
            s = jnp.linalg.svd(W, compute_uv=False)
            return s[0] / s[-1]
        return -jnp.linalg.slogdet(W.T @ W)[1]

    def torque(x):
        q, qd, qdd = motion(x)
        return inverse_dynamics(model, q, qd, qdd)

    value = jax.jit(criterion_value)
    gradient = jax.jit(jax.grad(criterion_value))
    tau_fn = jax.jit(torque)
    tau_jac = jax.jit(jax.jacfwd(torque))
    margin_fn = jax.jit(lambda x: model.validity_margin(motion(x)[0]))
    margin_jac = jax.jit(jax.jacfwd(lambda x: model.validity_margin(motion(x)[0])))

    # Linear limits: lower <= q0 + Pq c <= upper, |Pv c| <= v, |Pa c| <= a (rows per time and coordinate).
    rows, bounds = [], []
    for j in range(n):
        for matrix, low, high, with_offset in ((Pq, lower[j], upper[j], True), (Pv, -velocity[j], velocity[j], False),
                                               (Pa, -acceleration[j], acceleration[j], False)):
            if not np.isfinite(high - low):
                continue
            block = np.zeros((n_samples, n + 2 * n * L))
            if with_offset:
                block[:, j] = 1.0
            block[:, n + 2 * L * j: n + 2 * L * (j + 1)] = matrix
            rows += [block, -block]
            bounds += [np.full(n_samples, high), np.full(n_samples, -low)]
    constraints = []
    if rows:
        A, c = np.vstack(rows), np.concatenate(bounds)
        # A x <= c: block x <= high and -block x <= -low.
        constraints.append({"type": "ineq", "fun": lambda x: c - A @ x, "jac": lambda x: -A})
    finite_effort = np.isfinite(effort)
    if np.any(finite_effort):
        def effort_margin(x):
            tau = np.asarray(tau_fn(x))[:, finite_effort]
            return np.concatenate([(effort[finite_effort] - tau).ravel(), (effort[finite_effort] + tau).ravel()])

        def effort_jacobian(x):
            J = np.asarray(tau_jac(x))[:, finite_effort, :].reshape(-1, x.size)
            return np.vstack([-J, J])

        constraints.append({"type": "ineq", "fun": effort_margin, "jac": effort_jacobian})
    if isinstance(model, ConstrainedModel):
        constraints.append({"type": "ineq", "fun": lambda x: np.asarray(margin_fn(x)) - 1e-3,
                            "jac": lambda x: np.asarray(margin_jac(x))})

    # Start: the middle of the range, random coefficients scaled inside every linear limit.
    rng = np.random.default_rng(seed)
    x0 = np.concatenate([(lower + upper) / 2.0, rng.normal(size=2 * n * L) / np.tile(np.concatenate([rates, rates]), n)])
    if rows:
        step = A @ np.concatenate([np.zeros(n), x0[n:]])
        room = c - A @ np.concatenate([x0[:n], np.zeros(2 * n * L)])
        ratio = np.max(step / np.maximum(room, 1e-12))
        x0[n:] *= 0.5 / max(ratio, 1e-12)
    solution = scipy.optimize.minimize(lambda x: float(value(x)), x0, jac=lambda x: np.asarray(gradient(x)),
                                       method="SLSQP", constraints=constraints,
                                       options={"maxiter": int(maxiter), "ftol": 1e-9})
    x = solution.x.copy()
    fine = np.linspace(0.0, 1.0 / frequency, 10 * n_samples, endpoint=False)
    # The limits hold at the optimisation's samples; between them the motion may overshoot a
    # little: shrink the oscillation (about q0) until the linear limits hold on a 10x finer grid.
    Sf, Cf, _ = _basis(fine, frequency, L)
    q0, coefficients = unpack(x)
    deviation = np.hstack([Sf / rates, -Cf / rates]) @ coefficients.T
    checks = ((deviation, lower - q0, upper - q0), (np.hstack([Cf, Sf]) @ coefficients.T, -velocity, velocity),
              (np.hstack([-Sf * rates, Cf * rates]) @ coefficients.T, -acceleration, acceleration))
    over = max(float(np.max(np.where(values > 0.0, values / high, values / low))) for values, low, high in checks)
    shrink = 1.0 / max(over, 1.0)
    x[n:] *= shrink
    q0, coefficients = unpack(x)
    result = Excitation(offset=q0, a=coefficients[:, :L].copy(), b=coefficients[:, L:].copy(), frequency=float(frequency),
                        criterion=criterion, value=float(value(x)), condition_number=0.0,
                        initial_condition_number=0.0, max_limit_ratio={}, success=bool(solution.success),
                        message=str(solution.message))
    start = dataclasses.replace(result, offset=x0[:n], a=x0[n:].reshape(n, 2 * L)[:, :L],
                                b=x0[n:].reshape(n, 2 * L)[:, L:])

    def fine_condition(excitation_):
        q, qd, qdd = excitation_.sample(fine)
        W = np.asarray(regressor(model, q, qd, qdd))[..., independent].reshape(-1, len(independent))
        return float(np.linalg.cond(W / np.linalg.norm(W, axis=0)))

    q, qd, qdd = result.sample(fine)
    tau = np.asarray(inverse_dynamics(model, q, qd, qdd))
    middle, half = (upper + lower) / 2.0, (upper - lower) / 2.0
    ratios = {"q": float(np.max(np.abs(q - middle) / half)), "qd": float(np.max(np.abs(qd) / velocity)),
              "qdd": float(np.max(np.abs(qdd) / acceleration)), "tau": float(np.max(np.abs(tau) / effort))}
    return dataclasses.replace(result, condition_number=fine_condition(result),
                               initial_condition_number=fine_condition(start), max_limit_ratio=ratios)
