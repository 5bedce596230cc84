"""Computed torque on the simple model (thesis eqs 3.1-3.3; case 2 of ch. 4), on both SAM plants.

    tau = M_hat(q) (qdd_d + Kv Ed + Kp E) + V_hat(q, qd) + G_hat(q)

With a perfect model the error obeys Edd + Kv Ed + Kp E = 0 (eq 3.7); here the model is the
simple RP arm with Table 4.2's refined estimates, so the error is driven by
M_hat^-1 (M~ qdd + V~ + G~) (eq 3.6): small on the simple plant, larger on the complex one, and
dominated by the missing gravity force where the complex plant has gravity.

Run: ``python examples/computed_torque.py [--csv DIR]``.
"""

import _sam
import robotadapt as ra
from robotadapt.control import ComputedTorque

model = ra.sam.simple_parameter_model(ra.sam.TABLE_4_2_ESTIMATED)
controller = ComputedTorque(model, _sam.KP, _sam.KV)

if __name__ == "__main__":
    _sam.main("Computed torque (eqs 3.1-3.3) with the Table 4.2 simple model", controller)
