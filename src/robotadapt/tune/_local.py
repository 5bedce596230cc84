"""The local stage: gradients through the simulator, and a bounded quasi-Newton search on them.

:class:`Evaluator` runs one point of a :class:`~robotadapt.tune._space.Space` through the
closed loop and returns the sweep row's metrics and the tuner's
(:class:`~robotadapt.tune._objective.Objective`) with the gradient of the smooth
``surrogate`` with respect to the unit coordinates ``u`` of the space (log of the gains) by
JAX autodiff of the whole run (adaptation, RK4 plant and all) in forward mode, one tangent per
free number: a handful of free numbers, and no residuals of 10 000 samples to store.

What it costs (``thesis-case3``, ``adaptive_augmented``, 4 free numbers, 10 s run, measured
on the 2-core development machine under a load of 6-10, ``docs/tuning.md``): the
differentiated run is compiled once per tune (one :class:`Evaluator` serves every start);
each call then runs the values and the 4 tangents together. On the scalar layout of the
simulator (:func:`robotadapt.sim.scalarize.scalarize`, the default here) a call takes
10-14 s after a 22 s trace and a 190 s compilation; on the stacked layout (arrays as they
are) the compilation is 4 s but a call 110 s, against 3.1 s for the values alone. Reverse
mode on the stacked layout did not finish compiling in 3 minutes (XLA's slow-compile alarm),
so forward mode on the scalar layout is the one used.

How a point reaches the simulator: the free numbers change the controller's arrays (its
``Gamma``, ``psi``, gains) affinely -- the scenario's numbers are copied into them -- so the
controller at ``theta`` is ``leaves(theta0) + sum_i (theta_i - theta0_i) dleaves/dtheta_i``, with
the slopes taken from controllers built at ``theta0`` and ``theta0 + h e_i``, and checked at
``theta0 + 2 h e_i`` (a free number that does not enter affinely, or that changes anything but
the controller, is refused with a message). The differentiated run uses the simulator's
``layout`` (default ``"scalar"``), the same physics as the sweep's.

:func:`refine` runs SciPy's L-BFGS-B on the surrogate in the unit box from a start point; the
tuner keeps the best *feasible* point by the exact objective (the max Cartesian error).
"""

from __future__ import annotations

import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)
from ..config import apply_overrides, parse
from ..errors import ConfigError
from ..sim.simulate import _simulate, prepare
from ..sweep.engine import _pieces
from ..sweep.spec import expand_overrides, resolve_keys

AFFINE_RTOL = 1e-9


class Evaluator:
    """Metrics, feasibility and surrogate gradient of points of ``space`` (see the module docstring).

    Parameters
    ----------
    data : dict
        The base scenario's data (after inheritance) with the fixed overrides applied.
    label : str
        Its name for messages.
    space : Space
    factory : ObjectiveFactory
    start : array_like, shape (d,)
        Values of the free numbers at which the affine map is taken (any point of the space).
    layout : {"scalar", "stacked"}
        The simulator's layout of the differentiated run (module docstring: scalar is about
        ten times faster per call, stacked compiles faster).
    """

    def __init__(self, data, label, space, factory, start, layout: str = "scalar"):
        self.space = space
        self.data, self.label = data, label
        base = parse(data, label)
        self.targets = resolve_keys(space.keys, data, base)
        theta0 = np.asarray(start, dtype=float)
        run, reference, sensor, substeps, summary = self._pieces(theta0, factory)
        self.arguments = prepare(run.plant, run.controller, reference, schedule=run.schedule, noise=run.noise,
                                      sensor=sensor, torque_limit=run.torque_limit,
                                      divergence_bound=run.divergence_bound, seed=run.seed, workspace=run.workspace)
        self.substeps, self.summary = substeps, summary
        leaves0, self.static = eqx.partition(run.controller, eqx.is_array)
        flat0, self.treedef = jax.tree.flatten(leaves0)
        slopes = []
        for i in range(space.dimension):
            step = 0.1 * abs(theta0[i]) if theta0[i] != 0 else 1e-3
            near, far = (self._leaves(theta0 + k * step * np.eye(space.dimension)[i], factory) for k in (1, 2))
            slope = [(np.asarray(a) - np.asarray(b)) / step for a, b in zip(near, flat0)]
            curvature = max((float(np.max(np.abs(np.asarray(c) - 2 * np.asarray(a) + np.asarray(b)), initial=0.0))
                             / max(float(np.max(np.abs(np.asarray(a)), initial=0.0)), 1e-300)
                             for a, b, c in zip(near, flat0, far)), default=0.0)
            if curvature > AFFINE_RTOL:
                raise ConfigError(f"tune: the free number {space.keys[i]!r} does not enter the controller's arrays "
                                  f"affinely (relative curvature {curvature:.3g}), so the local stage cannot "
                                  f"differentiate it; tune it with the global stage only (local_steps = 0)")
            slopes.append(slope)
        self.theta0, self.flat0, self.slopes = theta0, [np.asarray(a) for a in flat0], slopes
        self.layout = layout
        self._jacobian = jax.jit(jax.jacfwd(self._surrogate, has_aux=True))
        self.evaluations = 0
        self.seconds = 0.0

    def _scenario(self, theta):
        overrides = expand_overrides(self.space.overrides(theta), self.targets)
        return parse(apply_overrides(self.data, overrides), self.label)

    def _pieces(self, theta, factory):
        scenario = self._scenario(theta)
        spec = next(c for c in scenario.controllers if c.name == self.space.controller)
        return _pieces(scenario, spec, factory)

    def _leaves(self, theta, factory):
        run, reference, *_ = self._pieces(theta, factory)
        plant_ok = jax.tree.all(jax.tree.map(lambda a, b: bool(np.array_equal(np.asarray(a), np.asarray(b))),
                                             eqx.filter(run.plant, eqx.is_array),
                                             eqx.filter(self.arguments[0], eqx.is_array)))
        if not plant_ok:
            raise ConfigError("tune: a free number changes the plant; the local stage varies the controller only")
        return jax.tree.leaves(eqx.filter(run.controller, eqx.is_array))

    def controller(self, theta):
        """The controller at ``theta`` (JAX-traceable), from the affine map."""
        shift = jnp.asarray(theta) - self.theta0
        # Leaves no free number moves stay NumPy constants: the compiler folds them (the model's geometry).
        leaves = [a if not any(np.any(slope[k]) for slope in self.slopes)
                  else a + sum(shift[i] * slope[k] for i, slope in enumerate(self.slopes) if np.any(slope[k]))
                  for k, a in enumerate(self.flat0)]
        return eqx.combine(jax.tree.unflatten(self.treedef, leaves), self.static)

    def _surrogate(self, u):
        theta = self.space.values(u, xp=jnp)
        plant, _, reference, schedule, *rest = self.arguments
        result = _simulate(plant, self.controller(theta), reference, schedule, *rest, self.substeps,
                                layout=self.layout)
        metrics = self.summary(result, plant, schedule)
        return metrics["surrogate"], metrics

    def __call__(self, u, gradient: bool = True):
        """``(surrogate, gradient or None, metrics)`` at unit coordinates ``u`` (NumPy; metrics as floats)."""
        started = time.perf_counter()
        u = jnp.asarray(u, dtype=float)
        grad, metrics = self._jacobian(u)   # one compiled program for values and gradients
        grad, value = (np.asarray(grad) if gradient else None), metrics["surrogate"]
        self.evaluations += 1
        self.seconds += time.perf_counter() - started
        return float(value), grad, {name: float(np.asarray(v)) for name, v in metrics.items()}


def refine(evaluator: Evaluator, u0, steps: int, record=None):
    """L-BFGS-B on the surrogate in the unit box from ``u0`` (at most ``steps`` iterations).

    Parameters
    ----------
    evaluator : Evaluator
    u0 : array_like, shape (d,)
    steps : int
        Most L-BFGS-B iterations (each one or a few surrogate-and-gradient evaluations).
    record : callable, optional
        ``record(u, metrics)`` after every evaluation (the tuner writes them to the table).

    Returns
    -------
    list of (u, metrics)
        Every evaluation, in order.
    """
    from scipy.optimize import minimize

    evaluations = []

    def fun(u):
        value, grad, metrics = evaluator(u)
        evaluations.append((np.array(u), metrics))
        if record is not None:
            record(np.array(u), metrics)
        if not np.isfinite(value) or not np.all(np.isfinite(grad)):
            return 1e6, np.zeros_like(u)
        return value, grad

    if steps > 0:
        minimize(fun, np.clip(np.asarray(u0, dtype=float), 0.0, 1.0), jac=True, method="L-BFGS-B",
                 bounds=[(0.0, 1.0)] * len(u0), options={"maxiter": int(steps), "maxfun": 2 * int(steps) + 2})
    return evaluations
