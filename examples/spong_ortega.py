"""The thesis's adaptive controller (eqs 3.21-3.27 and the ch. 4 pseudo-code), on both SAM plants.

    a    = qdd_d + Kv Ed + Kp E
    tau  = M_o(q) (a + M_o^-1 Y (P_hat - P_o)) + V_o(q, qd) + G_o(q)
    P_hat <- P_hat + dt Gamma (M_o^-1 Y)^T E1,   E1 = Ed + Psi E

``M_o, V_o, G_o`` are the simple model at Table 4.1's initial estimates P_o (eq 3.28); Y (eq 3.29)
uses the measured motion, whose acceleration is one sample old. That closes a loop through the
acceleration with gain ~ M^-1 (M(P_hat) - M(P_o)): it diverges once the mass-estimate error nears
the plant's effective mass (42-100 kg in x on the complex plant). Upper bounds on the masses keep
P2 + P3 - P_o,2 - P_o,3 below 42 kg, so the same controller runs on every plant; P0 and P1 move
together (equal columns and gains), so their box must hold the line P0 - P1 = const the estimates
follow. Only P0 + P1 and P2 + P3 are identifiable
(eq 3.29 has equal columns); on the simple plant they converge to 112.1 and 77.7.

Run: ``python examples/spong_ortega.py [--csv DIR]``.
"""

import _sam
import robotadapt as ra
from robotadapt.control import AdaptationLaw, SpongOrtegaAdaptive

model = ra.sam.simple_parameter_model(ra.sam.TABLE_4_1_ESTIMATED)
gamma = _sam.adaptation_gain(model, _sam.reference(), time_constant=1.0)
law = AdaptationLaw(gamma, lower=[5.0, 5.0, 5.0, 5.0], upper=[150.0, 250.0, 50.0, 25.0])
controller = SpongOrtegaAdaptive(model, _sam.KP, _sam.KV, _sam.PSI, law)


def summary(result):
    p = _sam.final_estimates(result)
    return (f"estimates: Izz1+Iyy2+m1Lc1^2 = {p['Izz1+Iyy2'] + p['m1*Lc1^2']:.1f} kg m^2 (true RP 112.1), "
            f"m2+m3 = {p['m2'] + p['m3']:.1f} kg (true RP 77.7)")


if __name__ == "__main__":
    _sam.main("Spong-Ortega adaptive computed torque (eqs 3.21-3.27), bounded estimates", controller, summary=summary)
