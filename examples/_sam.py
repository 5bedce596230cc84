"""What the controller examples share: the SAM plants, one reference, and a runner that prints errors.

The plants (thesis ch. 2; conventions and errata in ``docs/thesis-notes.md``):

* ``simple``: the RP chain of Table 2.2 with Table 4.1 "True" parameters, the structure every
  controller's model has;
* ``complex, gravity``: the 3R arm of Table 2.3 constrained to a fixed hand height (eq 2.26), as
  derived, with gravity along -z0 -- a horizontal force of several hundred newtons in x that the
  simple model lacks (``docs/thesis-notes.md`` section 5);
* ``complex, balanced``: the same arm with g = 0, the reading in which counterweights and the
  pneumatic lift balance the real SAM.

Every run uses the thesis's gains (zeta = 0.707, ts = 1 s, chapter 4) and the same reference, a
sum of sinusoids inside the SAM's workspace (x from 0.8 to 1.6 m, as in Figure 4.1).
"""

from __future__ import annotations

import argparse
import pathlib

import jax
import jax.numpy as jnp
import numpy as np

import robotadapt as ra
from robotadapt.control import THESIS_GAIN_SPEC, adaptation_gains, design_pd_gains
from robotadapt.reference import sinusoids
from robotadapt.sim import simulate, tracking_metrics, write_csv

DT = 2e-3
"""Controller sample period (s)."""
DURATION = 10.0
"""Length of each run (s), the thesis's."""
GAINS = design_pd_gains(**THESIS_GAIN_SPEC, n_joints=2)
KP, KV = GAINS.kp, GAINS.kv
"""kp = 36.28 s^-2, kv = 8.517 s^-1 for both coordinates."""
PSI = 4.0
"""Corner of the filtered error E1 = Ed + psi E (eq 3.10); (s + 4)/(s^2 + 8.517 s + 36.28) is SPR (eq 3.11)."""


def plants() -> dict:
    """The three plants, by name."""
    true = ra.sam.TABLE_4_1_TRUE
    return {
        "simple": ra.sam.simple_chain(true),
        "complex, gravity": ra.sam.complex_model(true),
        "complex, balanced": ra.sam.complex_model(true, g=0.0),
    }


def reference():
    """``(theta1, x)``: the base swings through 0.5 rad while the hand moves between 0.8 and 1.6 m."""
    return sinusoids([[0.15, 0.3], [0.1, 0.1]], [[0.1, 0.13], [0.37, 0.41]], phase=[[0.0, 0.0], [1.0, 2.0]],
                     offset=[0.25, 1.2], duration=DURATION, dt=DT)


def adaptation_gain(model, trajectory, time_constant: float) -> np.ndarray:
    """Diagonal Gamma that moves each estimate with ``time_constant`` (s) along ``trajectory``.

    :func:`robotadapt.control.adaptation_gains` on samples of ``M_o^-1 Y`` (eq 3.26) along the
    desired motion; parameters the motion does not excite (none here) would raise.
    """
    samples = jax.jit(jax.vmap(lambda q, qd, qdd: jnp.linalg.solve(ra.mass_matrix(model, q),
                                                                    ra.regressor(model, q, qd, qdd))))(
        trajectory.q, trajectory.qd, trajectory.qdd)
    gains = adaptation_gains(np.asarray(samples), DT, KP, KV, [PSI] * 2, time_constant=time_constant,
                             parameter_names=model.parameter_names)
    return np.asarray(gains.gamma)


def main(title: str, controller, *, summary=None) -> dict:
    """Run ``controller`` on every plant, print its errors (and estimates), return the results by plant."""
    parser = argparse.ArgumentParser(description=title)
    parser.add_argument("--csv", type=pathlib.Path, help="write each run's time series as CSV into this folder")
    arguments = parser.parse_args()
    trajectory = reference()
    print(title)
    print(f"reference: {DURATION:g} s of sinusoids in (theta1, x) at dt = {DT:g} s; kp = {KP[0]:.4g}, kv = {KV[0]:.4g}")
    results = {}
    for name, plant in plants().items():
        result = simulate(plant, controller, trajectory, check=False)
        results[name] = result
        if not result.ok:
            print(f"  {name:18s} stopped at t = {float(result.failure_time):.3f} s (status {int(result.status)})")
            continue
        metrics = tracking_metrics(result, plant)
        (theta1, x), (_, x_late) = (metrics["max_abs_error"].values(),
                                    tracking_metrics(result, start_time=DURATION - 2.0)["max_abs_error"].values())
        print(f"  {name:18s} max |E| theta1 = {theta1:.2e} rad, x = {x:.2e} m, hand "
              f"{metrics['max_cartesian_error_m']:.2e} m; last 2 s: x {x_late:.2e} m")
        if summary is not None:
            print(f"  {'':18s} {summary(result)}")
        if arguments.csv is not None:
            write_csv(result, arguments.csv / f"{name.replace(', ', '-').replace(' ', '_')}.csv")
    return results


def final_estimates(result, seconds: float = 1.0) -> dict:
    """Mean of each estimate over the last ``seconds`` of a run, by parameter name."""
    window = np.asarray(result.t) >= float(result.t[-1]) - seconds
    values = np.asarray(result.estimates)[window].mean(axis=0)
    return dict(zip(result.parameter_names, values))
