"""The thesis's adaptive law on an augmented simple model that can learn the complex plant's gravity.

The constrained 3R plant's gravity is a horizontal force G_r2 = theta_g f_A(x) with
f_A = g d(sin theta2)/dx and theta_g = m1 Lc1 + m2 (R - Lc2) = 104.355 kg m (Table 4.1, R = 1.5 m;
``docs/thesis-notes.md`` section 5). The simple model (eq 2.9) has no gravity, so its adaptive
controller keeps a static x error. Adding the basis term theta_g f_A(x) to its x row -- which needs
only the arm's kinematics (eq 2.26), not its masses -- lets the same law (eqs 3.21-3.27) adapt
theta_g with the other parameters and remove the error.

Run: ``python examples/augmented_adaptive.py [--csv DIR]``.
"""

import jax
import jax.numpy as jnp

import _sam
import robotadapt as ra
from robotadapt.control import AdaptationLaw, SpongOrtegaAdaptive
from robotadapt.model.augmented import AugmentedModel, BasisTerm

constraint = ra.sam.complex_model(ra.sam.TABLE_4_1_TRUE).constraint  # the IK of eq 2.26 (geometry only)


def gravity_basis(q, qd):
    """f_A(x) = g d(sin theta2)/dx (N per kg m), elementwise over leading dimensions."""
    def sin_theta2(x):
        return jnp.sin(constraint.full_coordinates(jnp.stack([jnp.zeros_like(x), x]))[1])

    return ra.sam.G_DEFAULT * jnp.vectorize(jax.grad(sin_theta2))(q[..., 1])


base = ra.sam.simple_parameter_model(ra.sam.TABLE_4_1_ESTIMATED)
model = AugmentedModel(base, [BasisTerm("theta_g", 1, gravity_basis, "gravity")], [0.0])
gamma = _sam.adaptation_gain(model, _sam.reference(), time_constant=1.0)
law = AdaptationLaw(gamma, lower=[60.0, 100.0, 5.0, 5.0, -500.0], upper=[150.0, 250.0, 50.0, 25.0, 500.0])
controller = SpongOrtegaAdaptive(model, _sam.KP, _sam.KV, _sam.PSI, law)
THETA_G = 89.3 * 0.60 + 67.7 * (1.5 - 0.75)


def summary(result):
    p = _sam.final_estimates(result)
    return f"adapted theta_g = {p['theta_g']:.1f} kg m (complex plant with gravity: {THETA_G:.3f}; otherwise 0)"


if __name__ == "__main__":
    _sam.main("Spong-Ortega adaptive control of an augmented simple model (gravity basis f_A(x))", controller,
              summary=summary)
