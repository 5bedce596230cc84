"""Control laws: computed torque (eqs 3.1-3.7), PD with gain scheduling, Slotine-Li, and their errors.

Closed-loop runs go through ``closed_loop.run`` so one compiled loop per controller type
serves the module (and the simulator tests, which use the same computed-torque loop).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import closed_loop as cl
import oracles
import robotadapt as ra
from robotadapt.control import (
    AbstractController,
    AdaptationLaw,
    ComputedTorque,
    CraigAdaptive,
    Measurement,
    PDController,
    Setpoint,
    SlotineLi,
    SpongOrtegaAdaptive,
    tracking_errors,
)
from robotadapt.control.base import as_gain_vector
from robotadapt.errors import ConfigError, ModelError
from robotadapt.reference import Trajectory, from_function
from robotadapt.sim import SensorOptions

TRUE = cl.TRUE
ESTIMATED = dict(ra.sam.TABLE_4_1_ESTIMATED)


def smooth_path(t):
    """A smooth desired motion of the RP arm in (theta1, d2)."""
    return jnp.stack([0.5 * jnp.sin(2 * jnp.pi * 0.4 * t), 1.2 + 0.3 * jnp.sin(2 * jnp.pi * 0.3 * t + 0.4)])


@pytest.fixture(scope="module")
def plant():
    return ra.sam.simple_chain(TRUE)


@pytest.fixture(scope="module")
def path():
    return from_function(smooth_path, duration=cl.DURATION, dt=cl.DT)


# ---------------------------------------------------------------------------------------------
# computed torque


@pytest.fixture(scope="module")
def exact_run(plant, path):
    """Computed torque whose model is the plant, started 5 cm / 4 cm off the desired path."""
    reference = cl.with_initial_offset(path, [0.05, -0.04])
    return reference, cl.run(plant, ComputedTorque(plant, cl.KP, cl.KV), reference)


def test_computed_torque_exact_model_matches_zoh_oracle(exact_run):
    """With M_hat = M, V_hat = V the plant's acceleration is the commanded one (eq 3.2) at every sample.

    Integrating the commanded acceleration as if held over each sample (a ZOH double
    integrator) then predicts the errors up to the drift of M^-1 (tau - V) within a sample,
    which feeds an O(dt) residual through the loop.
    """
    reference, result = exact_run
    commanded = (np.asarray(reference.qdd) + cl.KV * np.asarray(result.velocity_error)
                 + cl.KP * np.asarray(result.error))
    oracles.compare("CT exact model: plant acceleration vs commanded (eq 3.2)", result.qdd, commanded, rtol=1e-12)
    errors, rates = cl.zoh_double_integrator_errors(reference, cl.KP, cl.KV, reference.q[0], reference.qd[0])
    initial = np.max(np.abs(errors))
    oracles.compare("CT exact model vs ZOH double integrator (E)", result.error, errors, rtol=0, atol=3e-3 * initial)
    oracles.compare("CT exact model vs ZOH double integrator (Ed)", result.velocity_error, rates,
                    rtol=0, atol=3e-3 * np.max(np.abs(rates)))


def test_computed_torque_exact_model_follows_error_equation(exact_run):
    """From the error at t = dt on, E follows Edd + Kv Ed + Kp E = 0 (eq 3.7) to O(wn dt)."""
    reference, result = exact_run
    error, rate, t = np.asarray(result.error), np.asarray(result.velocity_error), np.asarray(result.t)
    assert np.max(np.abs(error[1])) > 0.03, "the offset start must give an initial error"
    expected = cl.error_ode_solution(cl.KP, cl.KV, error[1], rate[1], t[1:] - t[1])
    # Zero-order hold delays the feedback by about dt/2: a relative error of order wn dt = 0.006.
    wn_dt = np.sqrt(cl.KP[0]) * cl.DT
    oracles.compare("CT exact model vs expm of eq 3.7", error[1:], expected, rtol=0,
                    atol=wn_dt * np.max(np.abs(error)))


def test_computed_torque_mismatched_model_obeys_eq_3_6(plant, path):
    """With a wrong model, at every sample Edd + Kv Ed + Kp E = M_hat^-1 (M~ qdd + V~ + G~) (eq 3.6)."""
    model = ra.sam.simple_chain(ESTIMATED)
    result = cl.run(plant, ComputedTorque(model, cl.KP, cl.KV), path)
    q, qd, qdd = (np.asarray(a) for a in (result.q, result.qd, result.qdd))
    lhs = (np.asarray(result.qdd_desired) - qdd + cl.KV * np.asarray(result.velocity_error)
           + cl.KP * np.asarray(result.error))
    terms = jax.jit(jax.vmap(lambda q, qd, qdd: (ra.mass_matrix(model, q), ra.mass_matrix(plant, q),
                                                 ra.bias_vector(plant, q, qd) - ra.bias_vector(model, q, qd), qdd)))
    m_hat, m, bias, qdd = terms(q, qd, qdd)
    drive = np.einsum("kij,kj->ki", np.asarray(m) - np.asarray(m_hat), np.asarray(qdd)) + np.asarray(bias)
    rhs = np.linalg.solve(np.asarray(m_hat), drive[..., None])[..., 0]
    oracles.compare("CT mismatched model vs eq 3.6", lhs, rhs, rtol=1e-9)
    assert np.max(np.abs(result.error)) > 1e-3, "a wrong model must leave a tracking error"


# ---------------------------------------------------------------------------------------------
# PD with gain scheduling


def m11_closed_form(params, d2):
    """Eq 2.8/2.9: M11 = Izz1 + Iyy2 + m1 Lc1^2 + (m2 + m3) d2^2."""
    p = {**params}
    return p["Izz1"] + p["Iyy2"] + p["m1"] * p["Lc1"] ** 2 + (p["m2"] + p["m3"]) * d2**2


def test_pd_effective_inertia_is_the_closed_form_diagonal():
    model = ra.sam.simple_chain(TRUE)
    scheduled = PDController(model, 36.0, 8.0, [0.0, 0.5], schedule=True)
    fixed = PDController(model, 36.0, 8.0, [0.0, 0.5], schedule=False)
    d2 = np.linspace(0.3, 2.0, 7)
    q = np.stack([np.linspace(-1.0, 1.0, 7), d2], axis=-1)
    got = np.asarray(jax.jit(jax.vmap(scheduled.effective_inertia))(jnp.asarray(q)))
    expected = np.stack([m11_closed_form(TRUE, d2), np.full(7, TRUE["m2"] + TRUE["m3"])], axis=-1)
    oracles.compare("PD scheduled effective inertia vs eq 2.9", got, expected, rtol=1e-12)
    got_fixed = np.asarray(jax.jit(jax.vmap(fixed.effective_inertia))(jnp.asarray(q)))
    oracles.compare("PD fixed effective inertia vs eq 2.9 at q0", got_fixed,
                    np.broadcast_to([m11_closed_form(TRUE, 0.5), TRUE["m2"] + TRUE["m3"]], (7, 2)), rtol=1e-12)
    # The base joint's inertia grows about 3.2-fold from 0.5 m to 2 m of reach.
    assert m11_closed_form(TRUE, 2.0) / m11_closed_form(TRUE, 0.5) > 3.0


def test_pd_law_and_gravity_compensation():
    """tau = D(q) (Kp E + Kv Ed) + G_hat(q), with G of the lift robot (0, (m2 + m3) g) by hand."""
    model = cl.lift_chain()
    inertia, mass, bias = cl.lift_closed_form()
    controller = PDController(model, [30.0, 20.0], [7.0, 6.0], [0.0, 0.0], schedule=True, gravity_compensation=True)
    measurement = Measurement(jnp.array([0.2, 0.5]), jnp.array([0.1, -0.3]), jnp.zeros(2))
    setpoint = Setpoint(jnp.array([0.25, 0.45]), jnp.array([0.0, 0.2]), jnp.array([9.0, 9.0]))
    tau, state = controller(0.0, measurement, setpoint, controller.init(measurement, setpoint), 1e-3)
    e, ed = np.array([0.05, -0.05]), np.array([-0.1, 0.5])
    expected = np.array([inertia, mass]) * (np.array([30.0, 20.0]) * e + np.array([7.0, 6.0]) * ed) + [0.0, bias]
    oracles.compare("PD law with gravity compensation vs hand formula", tau, expected, rtol=1e-12)
    assert state == ()


@pytest.mark.slow
def test_scheduled_pd_tracks_better_at_large_reach(plant):
    """A base swing at 2 m reach: fixed gains tuned at 0.5 m are ~3x too soft there; scheduled ones are not."""
    swing = from_function(lambda t: jnp.stack([0.4 * jnp.sin(2 * jnp.pi * 0.5 * t), 2.0 + 0.0 * t]),
                          duration=cl.DURATION, dt=cl.DT)
    model = ra.sam.simple_chain(TRUE)
    errors = {}
    for schedule in (True, False):
        controller = PDController(model, cl.KP, cl.KV, [0.0, 0.5], schedule=schedule)
        result = cl.run(plant, controller, swing)
        errors[schedule] = np.max(np.abs(np.asarray(result.error)[:, 0]))
    assert errors[True] < 0.5 * errors[False], errors


# ---------------------------------------------------------------------------------------------
# Slotine-Li


def slotine_li(model=None, **kwargs):
    model = ra.sam.simple_parameter_model() if model is None else model
    return SlotineLi(model, 5.0, [1500.0, 400.0], AdaptationLaw([2e3, 2e3, 3e2, 3e2]), **kwargs)


def uses_input(function, *args, argnum):
    """Whether the traced jaxpr of ``function(*args)`` reads its argument ``argnum`` at all."""
    closed = jax.make_jaxpr(function)(*args)
    jaxpr = closed.jaxpr
    variable = jaxpr.invars[argnum]
    read = {id(v) for eqn in jaxpr.eqns for v in eqn.invars} | {id(v) for v in jaxpr.outvars}
    return id(variable) in read


@pytest.mark.parametrize(
    "make, reads_acceleration",
    [
        pytest.param(lambda: slotine_li(), False, marks=pytest.mark.slow),
        pytest.param(lambda: slotine_li(regressor_signals="desired"), False, marks=pytest.mark.slow),
        (lambda: ComputedTorque(ra.sam.simple_chain(ESTIMATED), 36.0, 8.0), False),
        (lambda: PDController(ra.sam.simple_chain(ESTIMATED), 36.0, 8.0, [0.0, 1.0], schedule=True), False),
        (lambda: SpongOrtegaAdaptive(ra.sam.simple_parameter_model(), 36.0, 8.0, 4.0, AdaptationLaw([1.0] * 4)), True),
        (lambda: SpongOrtegaAdaptive(ra.sam.simple_parameter_model(), 36.0, 8.0, 4.0, AdaptationLaw([1.0] * 4),
                                     regressor_signals="desired"), False),
        (lambda: CraigAdaptive(ra.sam.simple_parameter_model(), 36.0, 8.0, 4.0, AdaptationLaw([1.0] * 4)), True),
    ],
    ids=["slotine-li", "slotine-li-desired", "computed-torque", "pd", "spong-ortega", "spong-ortega-desired", "craig"],
)
def test_which_laws_read_the_measured_acceleration(make, reads_acceleration):
    """Slotine-Li, computed torque and PD never read the acceleration measurement; Y(q, qd, qdd) laws do."""
    controller = make()
    q, qd, qdd = jnp.array([0.1, 1.2]), jnp.array([0.3, -0.2]), jnp.array([1.0, 2.0])
    setpoint = Setpoint(jnp.array([0.12, 1.1]), jnp.array([0.2, -0.1]), jnp.array([0.5, 0.4]))
    state = controller.init(Measurement(q, qd, qdd), setpoint)

    def law(acceleration):
        return controller(0.0, Measurement(q, qd, acceleration), setpoint, state, 1e-3)

    assert uses_input(law, qdd, argnum=0) is reads_acceleration


@pytest.fixture(scope="module")
def slotine_li_runs(plant):
    reference = cl.exciting_reference()
    return {sensor: cl.run(plant, slotine_li(), reference, sensor=SensorOptions(sensor))
            for sensor in ("ideal", "filtered")}


@pytest.mark.slow
def test_slotine_li_tracking_error_vanishes(slotine_li_runs):
    """Matched structure, wrong parameters: s and E go to zero (Slotine & Li 1987)."""
    result = slotine_li_runs["ideal"]
    error = np.abs(np.asarray(result.error))
    windows = error[:6000].reshape(6, 1000, 2).max(axis=1)  # max |E| in each second
    assert np.all(windows[-1] < 0.1 * windows[0]), windows
    assert np.all(windows[-1] < 1e-3), windows


@pytest.mark.slow
def test_slotine_li_run_does_not_depend_on_the_acceleration_sensor(slotine_li_runs):
    """The filtered acceleration differs from the ideal one, yet the runs are identical."""
    ideal, filtered = slotine_li_runs["ideal"], slotine_li_runs["filtered"]
    for name in ("q", "qd", "tau", "estimates"):
        np.testing.assert_array_equal(np.asarray(getattr(ideal, name)), np.asarray(getattr(filtered, name)),
                                      err_msg=name)


# ---------------------------------------------------------------------------------------------
# construction errors


def test_gain_shape_errors_name_the_shape():
    model = ra.sam.simple_chain(TRUE)
    with pytest.raises(ModelError, match=r"kp must be a scalar or have shape \(2,\), got shape \(3,\)"):
        ComputedTorque(model, [1.0, 2.0, 3.0], 8.0)
    with pytest.raises(ModelError, match=r"kv must be a scalar or have shape \(2,\)"):
        PDController(model, 1.0, [[1.0, 2.0]], [0.0, 1.0])
    with pytest.raises(ModelError, match=r"reference_configuration must have shape \(2,\), got \(3,\)"):
        PDController(model, 1.0, 1.0, [0.0, 1.0, 2.0])
    with pytest.raises(ModelError, match=r"lambda_ must be a scalar or have shape \(2,\)"):
        SlotineLi(ra.sam.simple_parameter_model(), [1.0, 2.0, 3.0], 1.0, AdaptationLaw([1.0] * 4))


@pytest.mark.parametrize("law_class", [SpongOrtegaAdaptive, CraigAdaptive])
def test_adaptive_construction_errors(law_class):
    model = ra.sam.simple_parameter_model()
    with pytest.raises(ModelError, match=r"the adaptation law has 3 gains but the model has 4 parameters"):
        law_class(model, 36.0, 8.0, 4.0, AdaptationLaw([1.0] * 3))
    with pytest.raises(ConfigError, match=r"q1: .* psi=9 is not strictly positive real .* \(0, 8\)"):
        law_class(model, 36.0, 8.0, 9.0, AdaptationLaw([1.0] * 4))
    with pytest.raises(ConfigError, match=r"q2: .*not Hurwitz"):
        law_class(model, [36.0, -1.0], 8.0, 4.0, AdaptationLaw([1.0] * 4))
    with pytest.raises(ModelError, match=r"regressor_signals must be one of \('measured', 'desired'\), got 'true'"):
        law_class(model, 36.0, 8.0, 4.0, AdaptationLaw([1.0] * 4), regressor_signals="true")
    with pytest.raises(ModelError, match=r"initial_estimate must have shape \(4,\), got \(2,\)"):
        law_class(model, 36.0, 8.0, 4.0, AdaptationLaw([1.0] * 4), initial_estimate=[1.0, 2.0])


def test_slotine_li_construction_errors():
    model = ra.sam.simple_parameter_model()
    with pytest.raises(ModelError, match=r"the adaptation law has 5 gains but the model has 4 parameters"):
        SlotineLi(model, 5.0, 100.0, AdaptationLaw([1.0] * 5))
    with pytest.raises(ModelError, match=r"regressor_signals must be one of"):
        SlotineLi(model, 5.0, 100.0, AdaptationLaw([1.0] * 4), regressor_signals="filtered")
    with pytest.raises(ModelError, match=r"initial_estimate must have shape \(4,\)"):
        SlotineLi(model, 5.0, 100.0, AdaptationLaw([1.0] * 4), initial_estimate=np.zeros(3))


def test_adaptive_controllers_report_their_estimates():
    model = ra.sam.simple_parameter_model()
    start = np.array([70.0, 40.0, 60.0, 12.0])
    for controller in (SpongOrtegaAdaptive(model, 36.0, 8.0, 4.0, AdaptationLaw([1.0] * 4), initial_estimate=start),
                       CraigAdaptive(model, 36.0, 8.0, 4.0, AdaptationLaw([1.0] * 4), initial_estimate=start),
                       slotine_li(initial_estimate=start)):
        assert controller.is_adaptive
        state = controller.init(None, None)
        np.testing.assert_array_equal(controller.parameter_estimate(state), start)
    fixed = ComputedTorque(model, 36.0, 8.0)
    assert not fixed.is_adaptive and fixed.init(None, None) == ()
    np.testing.assert_array_equal(fixed.parameter_estimate(()), model.parameters)


# ---------------------------------------------------------------------------------------------
# a user-written controller (the one in docs/control.md)


class PIDFeedforward(AbstractController):
    """tau = M_hat qdd_d + V_hat + G_hat + Kp E + Kd Ed + Ki int E dt (gains in N/m, N s/m, N/(m s) or rad)."""

    model: ra.AbstractModel
    kp: jax.Array
    kd: jax.Array
    ki: jax.Array

    def __init__(self, model, kp, kd, ki):
        self.model = model
        self.kp, self.kd, self.ki = (as_gain_vector(k, model.n_dof, name)
                                     for k, name in ((kp, "kp"), (kd, "kd"), (ki, "ki")))

    def init(self, measurement, setpoint):
        return jnp.zeros(self.model.n_dof)  # the integral of E

    def __call__(self, t, measurement, setpoint, state, dt):
        error, rate = tracking_errors(measurement, setpoint)
        integral = state + dt * error
        feedforward = ra.inverse_dynamics(self.model, measurement.q, measurement.qd, setpoint.qdd)
        return feedforward + self.kp * error + self.kd * rate + self.ki * integral, integral


@pytest.mark.slow
def test_user_controller_from_the_docs_removes_a_constant_bias():
    """On the lift robot, a gravity-free model leaves (m2 + m3) g = 981 N on d2; the integral takes it up."""
    plant = cl.lift_chain()
    inertia, mass, bias = cl.lift_closed_form()
    controller = PIDFeedforward(cl.lift_parameter_model(inertia, mass), [4e3, 1e4], [1e3, 2e3], [2e3, 2e4])
    reference = from_function(lambda t: jnp.stack([0.5 * jnp.sin(t), 0.5 + 0.2 * jnp.sin(1.3 * t)]),
                              duration=cl.DURATION, dt=cl.DT)
    result = cl.run(plant, controller, reference)
    error = np.abs(np.asarray(result.error))
    assert error[:, 1].max() > 0.01, "the bias must first push the lift off its path"
    assert error[-1000:].max() < 0.05 * error[:, 1].max()
    # The integral term holds the bias: Ki int E dt -> (m2 + m3) g on the lift axis.
    integral = np.sum(np.asarray(result.error)[:-1, 1]) * cl.DT
    assert 2e4 * integral == pytest.approx(bias, rel=0.02)
