"""Craig's adaptive computed torque (thesis eqs 3.1-3.20), on both SAM plants.

    tau   = M(q; P_hat) (qdd_d + Kv Ed + Kp E) + V(q, qd; P_hat) + G(q; P_hat)
    P_hat <- proj( P_hat + dt Gamma (M(q; P_hat)^-1 Y)^T E1 )   (eqs 3.16-3.18)

The estimated mass matrix is inverted, so it must stay positive definite: lower bounds on every
entry of P (eq 3.28) guarantee M11 = P0 + P1 + (P2 + P3) d2^2 > 0 and M22 = P2 + P3 > 0; upper
bounds (about twice Table 4.1's guesses) stop the drift the complex plant's gravity causes. That
gravity, which the simple model cannot represent, still drives the estimates to their bounds and the
hand about a metre off in x for a while; ``augmented_adaptive.py`` gives the model the missing term.

Run: ``python examples/craig_adaptive.py [--csv DIR]``.
"""

import _sam
import robotadapt as ra
from robotadapt.control import AdaptationLaw, CraigAdaptive

model = ra.sam.simple_parameter_model(ra.sam.TABLE_4_1_ESTIMATED)
gamma = _sam.adaptation_gain(model, _sam.reference(), time_constant=1.0)
law = AdaptationLaw(gamma, lower=[5.0, 5.0, 5.0, 5.0], upper=[300.0, 300.0, 100.0, 100.0])
controller = CraigAdaptive(model, _sam.KP, _sam.KV, _sam.PSI, law)


def summary(result):
    p = _sam.final_estimates(result)
    return (f"estimates: Izz1+Iyy2+m1Lc1^2 = {p['Izz1+Iyy2'] + p['m1*Lc1^2']:.1f} kg m^2 (true RP 112.1), "
            f"m2+m3 = {p['m2'] + p['m3']:.1f} kg (true RP 77.7)")


if __name__ == "__main__":
    _sam.main("Craig adaptive computed torque (eqs 3.1-3.20), M_hat kept positive definite", controller,
              summary=summary)
