"""``robotadapt.native.simulate`` and ``simulate_batch``: the simulator's own entry points with ``backend="native"``.

They live apart from :mod:`robotadapt.native._simulate` (the backend the simulator calls) so
that the backend never imports the simulator: :mod:`robotadapt.sim` reaches the native loop,
and only these two wrappers reach back.
"""

from __future__ import annotations

from ..sim.batch import BLOCK_SIZE
from ..sim.batch import simulate_batch as sim_simulate_batch
from ..sim.simulate import simulate as sim_simulate


def simulate(plant, controller, reference, *, schedule=None, noise=None, sensor=None, torque_limit=None,
             substeps: int = 4, divergence_bound: float = 1e6, seed: int = 0, check: bool = True,
             workspace=None, max_memory_gb: float | None = None, max_substeps: int | None = None):
    """:func:`robotadapt.sim.simulate` with ``backend="native"``: the whole closed loop in C (one foreign call per run).

    Same arguments, validation, errors and results (NumPy arrays instead of JAX arrays); the
    trajectories equal the JAX path's to rounding (``tests/test_native.py``: <= 1e-12 relative
    to each signal's largest value). Measurement noise is drawn by JAX (the same numbers as the
    JAX path) before the loop runs.

    Raises
    ------
    NativeUnavailable
        When no C compiler works (:class:`CompilerNotFound`) or the loop holds an operation the
        emitter cannot translate (:class:`UnsupportedOperation`, naming it): use the JAX backend.
    ModelError, SimulationError
        As :func:`robotadapt.sim.simulate`.

    Examples
    --------
    >>> import numpy as np, robotadapt as ra
    >>> from robotadapt.reference import point_to_point
    >>> arm = ra.robot("planar_2r")
    >>> controller = ra.ComputedTorque(arm, kp=36.0, kv=12.0)
    >>> reference = point_to_point([0.0, 0.5], [0.3, 1.0], duration=0.2, dt=0.01)
    >>> result = simulate(arm, controller, reference)
    >>> result.q.shape, int(result.status)
    ((21, 2), 0)
    >>> expected = ra.simulate(arm, controller, reference)
    >>> bool(np.allclose(result.q, expected.q, rtol=1e-12, atol=1e-15))
    True
    """
    return sim_simulate(plant, controller, reference, schedule=schedule, noise=noise, sensor=sensor,
                         torque_limit=torque_limit, substeps=substeps, divergence_bound=divergence_bound, seed=seed,
                         check=check, workspace=workspace, max_memory_gb=max_memory_gb, max_substeps=max_substeps,
                         backend="native")


def simulate_batch(runs, reference, *, sensor=None, substeps: int = 4, summary=None, batch_size: int | None = None,
                   check: bool = False, layout: str = "scalar", block_size: int | None = BLOCK_SIZE,
                   max_memory_gb: float | None = None, max_substeps: int | None = None, threads: int | None = None):
    """:func:`robotadapt.sim.simulate_batch` with every run's loop in C, the runs shared among threads.

    ``simulate_batch(..., backend="native")``: same arguments, validation and results
    (``layout`` is the JAX program's: the native loop has one). ``threads`` (default: the CPUs
    this process may use) threads each run their share of a block in one foreign call, the
    GIL released.

    Examples
    --------
    >>> import robotadapt as ra
    >>> from robotadapt.reference import point_to_point
    >>> from robotadapt.sim.batch import Run
    >>> arm = ra.robot("planar_2r")
    >>> reference = point_to_point([0.0, 0.5], [0.3, 1.0], duration=0.1, dt=0.01)
    >>> runs = [Run(arm, ra.ComputedTorque(arm, kp, 2 * kp ** 0.5)) for kp in (16.0, 36.0, 64.0)]
    >>> simulate_batch(runs, reference, threads=2).q.shape
    (3, 11, 2)
    """
    return sim_simulate_batch(runs, reference, sensor=sensor, substeps=substeps, summary=summary,
                                 batch_size=batch_size, check=check, layout=layout, block_size=block_size,
                                 max_memory_gb=max_memory_gb, max_substeps=max_substeps, backend="native",
                                 threads=threads)
