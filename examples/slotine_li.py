"""Slotine-Li passivity-based adaptive control (the thesis's reference [11]), on both SAM plants.

    s = Ed + Lambda E,  qd_r = qd_d + Lambda E,  qdd_r = qdd_d + Lambda Ed
    tau   = M(q; P_hat) qdd_r + C(q, qd; P_hat) qd_r + G(q; P_hat) + K_D s
    P_hat <- P_hat + dt Gamma Y(q, qd, qd_r, qdd_r)^T s

No acceleration is measured and no mass matrix is inverted; with the matched structure the
tracking error goes to zero for any bounded reference.

Run: ``python examples/slotine_li.py [--csv DIR]``.
"""

import _sam
import robotadapt as ra
from robotadapt.control import AdaptationLaw, SlotineLi

model = ra.sam.simple_parameter_model(ra.sam.TABLE_4_1_ESTIMATED)
law = AdaptationLaw([2e3, 2e3, 3e2, 3e2], lower=[5.0, 5.0, 5.0, 5.0])
controller = SlotineLi(model, lambda_=5.0, kd=[1500.0, 400.0], law=law)


def summary(result):
    p = _sam.final_estimates(result)
    return (f"estimates: Izz1+Iyy2+m1Lc1^2 = {p['Izz1+Iyy2'] + p['m1*Lc1^2']:.1f} kg m^2 (true RP 112.1), "
            f"m2+m3 = {p['m2'] + p['m3']:.1f} kg (true RP 77.7)")


if __name__ == "__main__":
    _sam.main("Slotine-Li passivity-based adaptive control", controller, summary=summary)
