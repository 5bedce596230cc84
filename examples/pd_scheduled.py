"""Gain-scheduled joint PD, the SAM's present controller (thesis ch. 1), on both SAM plants.

    tau = D(q) (Kp E + Kv Ed),   D(q) = diag M_hat(q)

``D`` is the diagonal of the simple model's mass matrix (eq 2.9) at the measured pose, so the base
joint's gains grow with the radial reach as M11 = Izz1 + Iyy2 + m1 Lc1^2 + (m2 + m3) d2^2 does.
There is no model of V or G: on the complex plant with gravity the x error is the gravity force
over the stiffness D22 kp.

Run: ``python examples/pd_scheduled.py [--csv DIR]``.
"""

import _sam
import robotadapt as ra
from robotadapt.control import PDController

model = ra.sam.simple_chain(ra.sam.TABLE_4_2_ESTIMATED)
controller = PDController(model, _sam.KP, _sam.KV, reference_configuration=[0.0, 1.2], schedule=True)

if __name__ == "__main__":
    _sam.main("Gain-scheduled PD (thesis ch. 1) with the Table 4.2 simple model's inertia", controller)
