"""Tests of robotadapt.control.gains against closed forms, simulations and brute force."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.signal

import robotadapt  # noqa: F401  (enables float64)
from robotadapt.control.gains import (
    THESIS_GAIN_SPEC,
    PDGains,
    adaptation_gains,
    check_spr,
    design_pd_gains,
    lyapunov_function,
    lyapunov_matrices,
    require_spr,
    settling_time,
)
from robotadapt.errors import ConfigError

RULES = ("envelope", "exact", "simple")


# ---------------------------------------------------------------------------- oracles


def free_response_by_expm(kp, kv, t):
    """e(t) of e'' + kv e' + kp e = 0 from e(0)=1, e'(0)=0, by the matrix exponential."""
    A = np.array([[0.0, 1.0], [-kp, -kv]])
    step = scipy.linalg.expm(A * (t[1] - t[0]))
    x = np.array([1.0, 0.0])
    out = np.empty(t.size)
    for k in range(t.size):
        out[k] = x[0]
        x = step @ x
    return out


def last_exit_time(t, e, tol):
    """Last sampled time with |e| > tol (linearly interpolated to the band)."""
    outside = np.flatnonzero(np.abs(e) > tol)
    k = outside[-1]
    a, b = abs(e[k]), abs(e[k + 1])
    return t[k] + (a - tol) / (a - b) * (t[k + 1] - t[k])


def envelope_ts(zeta, wn, tol):
    return -math.log(tol * math.sqrt(1.0 - zeta**2)) / (zeta * wn)


# ---------------------------------------------------------------------------- PD design


def test_thesis_pair_closed_form():
    g = design_pd_gains(**THESIS_GAIN_SPEC, n_joints=2)
    wn = -math.log(0.02 * math.sqrt(1 - 0.707**2)) / 0.707
    np.testing.assert_allclose(g.wn, [wn, wn], rtol=1e-13)
    np.testing.assert_allclose(g.kp, [wn**2] * 2, rtol=1e-13)
    np.testing.assert_allclose(g.kv, [2 * 0.707 * wn] * 2, rtol=1e-13)
    np.testing.assert_allclose(g.ts, [1.0, 1.0], rtol=1e-13)
    stiff = design_pd_gains(damping_ratio=0.707, natural_frequency_hz=4.0)
    np.testing.assert_allclose(stiff.kp, (8 * math.pi) ** 2, rtol=1e-13)
    np.testing.assert_allclose(stiff.kv, 2 * 0.707 * 8 * math.pi, rtol=1e-13)
    np.testing.assert_allclose(stiff.ts, envelope_ts(0.707, 8 * math.pi, 0.02), rtol=1e-13)
    assert g.Kp.shape == (2, 2) and np.allclose(np.diag(g.Kp), g.kp) and np.allclose(g.Kv, np.diag(g.kv))


@pytest.mark.parametrize("rule", RULES)
def test_round_trips(rule):
    rng = np.random.default_rng(1)
    for _ in range(40):
        zeta = rng.uniform(0.05, 3.0)
        wn = math.exp(rng.uniform(math.log(0.5), math.log(50.0)))
        tol = rng.choice([0.01, 0.02, 0.05])
        g = design_pd_gains(damping_ratio=zeta, natural_frequency=wn, tolerance=tol, rule=rule)
        back = PDGains.from_gains(g.kp, g.kv, tolerance=tol, rule=rule)
        np.testing.assert_allclose([back.zeta[0], back.wn[0], back.ts[0]], [zeta, wn, g.ts[0]], rtol=1e-12)
        again = design_pd_gains(damping_ratio=zeta, settling_time=g.ts, tolerance=tol, rule=rule)
        np.testing.assert_allclose([again.kp[0], again.kv[0]], [g.kp[0], g.kv[0]], rtol=1e-11)
        consistent = design_pd_gains(damping_ratio=zeta, natural_frequency=wn, settling_time=g.ts[0] * 1.01,
                                     tolerance=tol, rule=rule)
        np.testing.assert_allclose(consistent.kp, g.kp, rtol=1e-14)


@pytest.mark.parametrize("rule", ["envelope", "simple"])
def test_frequency_and_settling_time_give_lightly_damped_branch(rule):
    rng = np.random.default_rng(2)
    upper = 0.9 if rule == "envelope" else 0.99  # zeta* = 0.9096 for the 2 % envelope
    for _ in range(30):
        zeta, wn = rng.uniform(0.05, upper), rng.uniform(1.0, 30.0)
        g = design_pd_gains(damping_ratio=zeta, natural_frequency=wn, rule=rule)
        back = design_pd_gains(natural_frequency=wn, settling_time=g.ts, rule=rule)
        np.testing.assert_allclose(back.zeta, zeta, rtol=1e-10)
        np.testing.assert_allclose(back.kv, g.kv, rtol=1e-10)


def test_envelope_branch_end_is_the_fastest_settling():
    zetas = np.linspace(0.05, 0.999, 20001)
    taus = -np.log(0.02 * np.sqrt(1 - zetas**2)) / zetas
    tau_min = taus.min()
    with pytest.raises(ConfigError, match=r"fastest is 5\.266 s at damping_ratio=0\.9096"):
        design_pd_gains(natural_frequency=1.0, settling_time=tau_min * 0.999)
    g = design_pd_gains(natural_frequency=1.0, settling_time=tau_min * 1.001)
    assert abs(g.zeta[0] - zetas[taus.argmin()]) < 0.05


def test_free_response_settles_at_ts():
    """The simulated free response leaves the band at the exact ts, and never after the envelope ts."""
    cases = [(0.707, 6.0), (0.3, 2.0), (0.5, 10.0), (0.78, 4.0), (0.95, 3.0), (1.0, 5.0), (1.7, 2.0), (6.0, 8.0)]
    for zeta, wn in cases:
        for tol in (0.02, 0.05):
            kp, kv = wn**2, 2 * zeta * wn
            exact = PDGains.from_gains(kp, kv, tolerance=tol, rule="exact").ts[0]
            envelope = PDGains.from_gains(kp, kv, tolerance=tol, rule="envelope").ts[0]
            t = np.linspace(0.0, 2.0 * max(exact, envelope), 40001)
            e = free_response_by_expm(kp, kv, t)
            assert abs(last_exit_time(t, e, tol) - exact) < 1e-6 * exact
            assert np.all(np.abs(e[t >= envelope]) <= tol * (1 + 1e-9))
            if zeta < 1:
                half_period = math.pi / (wn * math.sqrt(1 - zeta**2))
                assert envelope - half_period <= exact <= envelope * (1 + 1e-12)
            else:
                assert envelope == exact
    # the thesis pair: the exact 2 % time is within 1.5 % of the envelope bound (not much earlier)
    g = design_pd_gains(**THESIS_GAIN_SPEC)
    assert 0.985 < PDGains.from_gains(g.kp, g.kv, rule="exact").ts[0] <= 1.0


def test_step_response_oracle():
    """scipy.signal's step response of wn^2/(s^2 + 2 zeta wn s + wn^2) enters the band at ts."""
    g = design_pd_gains(damping_ratio=0.707, settling_time=1.0, rule="exact")
    system = scipy.signal.lti([g.kp[0]], [1.0, g.kv[0], g.kp[0]])
    t, y = scipy.signal.step(system, T=np.linspace(0.0, 3.0, 30001))
    assert abs(last_exit_time(t, 1.0 - y, 0.02) - 1.0) < 1e-5
    np.testing.assert_allclose(settling_time(0.707, g.wn, rule="exact"), 1.0, rtol=1e-12)


def critical_settling_factor(tol):
    """wn ts at zeta = 1: (1 + t) exp(-t) = tol, solved by fixed-point iteration."""
    t = 5.0
    for _ in range(200):
        t = math.log((1 + t) / tol)
    return t


def test_critically_damped_settling_closed_form():
    t = critical_settling_factor(0.02)
    for rule in RULES:
        np.testing.assert_allclose(settling_time(1.0, 2.0, rule=rule), t / 2.0, rtol=1e-12)


def test_per_joint_specifications():
    g = design_pd_gains(damping_ratio=[0.707, 1.0], settling_time=1.0)
    assert g.n_joints == 2 and g.kp.shape == (2,)
    np.testing.assert_allclose(g.zeta, [0.707, 1.0])
    np.testing.assert_allclose(g.ts, [1.0, 1.0], rtol=1e-12)
    np.testing.assert_allclose(g.kp[1], critical_settling_factor(0.02) ** 2, rtol=1e-12)
    h = design_pd_gains(damping_ratio=0.707, natural_frequency=[1.0, 2.0, 3.0])
    np.testing.assert_allclose(h.kp, [1.0, 4.0, 9.0])
    with pytest.raises(ValueError):
        g.kp[0] = 1.0  # read-only
    assert "kp=[36.28" in repr(design_pd_gains(**THESIS_GAIN_SPEC))


def test_thesis_disagreement_message():
    with pytest.raises(ConfigError) as info:
        design_pd_gains(damping_ratio=0.707, natural_frequency_hz=4.0, settling_time=1.0)
    message = str(info.value)
    wn = -math.log(0.02 * math.sqrt(1 - 0.707**2)) / 0.707
    ts = wn / (8 * math.pi)
    for text in ("damping_ratio=0.707", "natural_frequency=25.13 rad/s (4 Hz)", "settling_time=1 s",
                 f"natural_frequency={wn:.4g} rad/s", f"settling_time={ts:.4g} s", f"kp={wn**2:.4g}",
                 f"kp={(8 * math.pi) ** 2:.4g}", "damping_ratio=0.1561", "Give exactly two"):
        assert text in message, text


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"damping_ratio": -0.5, "settling_time": 1.0}, r"damping_ratio must be positive.*-0\.5"),
        ({"damping_ratio": 0.7}, r"needs two of.*damping_ratio=0\.7"),
        ({}, r"got none"),
        ({"damping_ratio": [0.7, 0.8], "settling_time": [1.0, 1.0, 1.0]}, r"damping_ratio: 2.*settling_time: 3"),
        ({"damping_ratio": [0.7, 0.8], "settling_time": 1.0, "n_joints": 3}, r"n_joints: 3.*damping_ratio: 2"),
        ({"damping_ratio": 0.7, "natural_frequency": 1.0, "natural_frequency_hz": 1.0}, r"not both"),
        ({"damping_ratio": 0.7, "settling_time": float("nan")}, r"settling_time must be positive.*nan"),
        ({"damping_ratio": 0.7, "settling_time": 1.0, "tolerance": 2.0}, r"tolerance must lie in \(0, 1\).*2\.0"),
        ({"damping_ratio": 0.7, "settling_time": 1.0, "rule": "fast"}, r"rule must be one of.*'fast'"),
        ({"damping_ratio": "a", "settling_time": 1.0}, r"damping_ratio must be a number.*'a'"),
        ({"damping_ratio": 0.7, "settling_time": 1.0, "n_joints": 0}, r"n_joints must be a positive integer, got 0"),
        ({"natural_frequency": 5.0, "settling_time": 1.0, "rule": "exact"}, r"rule='exact'.*give damping_ratio"),
    ],
)
def test_bad_design_inputs(kwargs, pattern):
    with pytest.raises(ConfigError, match=pattern):
        design_pd_gains(**kwargs)


def test_bad_gains():
    with pytest.raises(ConfigError, match=r"kp must be positive.*-1"):
        PDGains.from_gains(-1.0, 2.0)


# ---------------------------------------------------------------------------- SPR


def brute_force_spr(kp, kv, psi):
    if np.any(np.roots([1.0, kv, kp]).real >= 0):
        return False
    w = np.concatenate([[0.0], np.logspace(-4, 5, 3000)])
    g = (1j * w + psi) / (kp - w**2 + 1j * kv * w)
    high = 1e7
    g_high = (1j * high + psi) / (kp - high**2 + 1j * kv * high)
    return bool(np.all(g.real > 0) and high**2 * g_high.real > 0)


def kyp_feasible_by_search(kp, kv, psi):
    """Search p11 for P > 0 with P B = C^T and Q = -(A^T P + P A) > 0 (numerical eigenvalues)."""
    A = np.array([[0.0, 1.0], [-kp, -kv]])
    p11 = np.concatenate([-np.logspace(-3, 5, 2000), np.logspace(-3, 5, 20000)])
    P = np.zeros((p11.size, 2, 2))
    P[:, 0, 0], P[:, 0, 1], P[:, 1, 0], P[:, 1, 1] = p11, psi, psi, 1.0  # the only symmetric P with P B = C^T
    Q = -(A.T @ P + P @ A)
    feasible = (np.linalg.eigvalsh(P).min(axis=-1) > 0) & (np.linalg.eigvalsh(Q).min(axis=-1) > 0)
    return bool(np.any(feasible))


def test_spr_condition_against_frequency_sweep():
    rng = np.random.default_rng(3)
    checked = positives = 0
    while checked < 400:
        kp, kv, psi = rng.uniform(-5, 100), rng.uniform(-5, 30), rng.uniform(-5, 40)
        if min(abs(kp), abs(kv), abs(psi), abs(kv - psi)) < 0.05:
            continue  # boundary cases are for the closed form; a grid cannot decide them
        expected = brute_force_spr(kp, kv, psi)
        assert check_spr(kp, kv, psi).ok == expected, (kp, kv, psi)
        checked += 1
        positives += expected
    assert positives > 40  # both outcomes are exercised


def test_spr_condition_against_kyp_search():
    rng = np.random.default_rng(4)
    for _ in range(30):
        kp, kv = rng.uniform(0.5, 100), rng.uniform(0.5, 30)
        psi = kv * rng.choice([rng.uniform(0.1, 0.9), rng.uniform(1.1, 3.0), -rng.uniform(0.1, 1.0)])
        assert kyp_feasible_by_search(kp, kv, psi) == check_spr(kp, kv, psi).ok, (kp, kv, psi)


def test_require_spr_messages():
    check = check_spr([36.0, 36.0, -1.0], [8.0, 8.0, 3.0], [4.0, 8.0, 1.0])
    np.testing.assert_array_equal(check.joint_ok, [True, False, False])
    np.testing.assert_allclose(check.margin[:2], [0.5, 0.0])
    with pytest.raises(ConfigError) as info:
        require_spr([36.0, 36.0, -1.0], [8.0, 8.0, 3.0], [4.0, 8.0, 1.0], joint_names=["theta1", "x", "z"])
    message = str(info.value)
    assert "x: " in message and "psi=8" in message and "(0, kv) = (0, 8)" in message
    assert "z: " in message and "kp=-1" in message and "not Hurwitz" in message
    assert "theta1" not in message
    with pytest.raises(ConfigError, match=r"joint_names has 1 entries"):
        check_spr([1.0, 1.0], 2.0, 1.0, joint_names=["a"])
    with pytest.raises(ConfigError, match=r"psi: 3.*kp: 2|kp: 2.*psi: 3"):
        check_spr([1.0, 1.0], 2.0, [1.0, 1.0, 1.0])


# ---------------------------------------------------------------------------- Lyapunov matrices


def test_lyapunov_matrices_satisfy_equations():
    rng = np.random.default_rng(5)
    for _ in range(20):
        n = int(rng.integers(1, 4))
        kp, kv = rng.uniform(1, 100, n), rng.uniform(1, 30, n)
        psi = kv * rng.uniform(0.05, 0.95, n)
        m = lyapunov_matrices(kp, kv, psi)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(kp), -np.diag(kv)]])
        np.testing.assert_array_equal(m.A, A)
        np.testing.assert_array_equal(m.B, np.vstack([np.zeros((n, n)), np.eye(n)]))
        np.testing.assert_array_equal(m.C, np.hstack([np.diag(psi), np.eye(n)]))
        scale = np.max(np.abs(m.P))
        assert np.max(np.abs(A.T @ m.P + m.P @ A + m.Q)) <= 1e-13 * scale
        assert np.max(np.abs(m.P @ m.B - m.C.T)) <= 1e-15 * scale
        assert np.linalg.eigvalsh(m.P).min() > 0 and np.linalg.eigvalsh(m.Q).min() > 0
        assert m.satisfies_kyp
        # a second algorithm: scipy's Lyapunov solver with the same Q returns the same P
        again = lyapunov_matrices(kp, kv, psi, Q=m.Q)
        np.testing.assert_allclose(again.P, m.P, rtol=1e-10, atol=1e-10 * scale)
        assert again.kyp_residual <= 1e-9 * scale


def test_lyapunov_matrices_with_arbitrary_q_report_kyp_mismatch():
    m = lyapunov_matrices([36.0, 20.0], [8.0, 6.0], [4.0, 3.0], Q=np.eye(4))
    assert m.lyapunov_residual < 1e-12 and m.p_min_eigenvalue > 0
    assert m.kyp_residual > 0.1 and not m.satisfies_kyp
    with pytest.raises(ConfigError, match=r"positive definite.*-1"):
        lyapunov_matrices(36.0, 8.0, 4.0, Q=-np.eye(2))
    with pytest.raises(ConfigError, match=r"\(4, 4\).*\(2, 2\)"):
        lyapunov_matrices([36.0, 36.0], 8.0, 4.0, Q=np.eye(2))
    with pytest.raises(ConfigError, match=r"symmetric"):
        lyapunov_matrices(36.0, 8.0, 4.0, Q=[[1.0, 0.5], [0.0, 1.0]])
    with pytest.raises(ConfigError, match=r"not Hurwitz.*-1"):
        lyapunov_matrices(-1.0, 8.0, 4.0, Q=np.eye(2))
    with pytest.raises(ConfigError, match=r"psi must lie in the open interval \(0, kv\) = \(0, 8\)"):
        lyapunov_matrices(36.0, 8.0, 10.0)


def test_lyapunov_derivative_along_adaptive_error_system():
    """V(t) + int_0^t X^T Q X = V(0) along X' = A X + B U^T Phi, Phi' = -Gamma U C X (eqs 3.12-3.17)."""
    n, r = 2, 3
    g = design_pd_gains(damping_ratio=0.707, settling_time=1.0, n_joints=n)
    psi = g.kv / 2
    m = lyapunov_matrices(g.kp, g.kv, psi)
    gamma = np.array([3.0, 0.5, 8.0])

    def U(t):  # r x n, a bounded "M_o^-1 Y"
        return np.array([[np.sin(t), 0.3], [1.0 + 0.5 * np.cos(2 * t), -np.sin(3 * t)], [0.2, np.cos(t)]])

    def rhs(t, z):
        X, Phi = z[: 2 * n], z[2 * n: 2 * n + r]
        u = U(t)
        return np.concatenate([m.A @ X + m.B @ (u.T @ Phi), -gamma * (u @ (m.C @ X)), [X @ m.Q @ X]])

    z0 = np.concatenate([[0.3, -0.2, 0.0, 0.5], [1.0, -2.0, 0.5], [0.0]])
    t = np.linspace(0.0, 10.0, 401)
    sol = scipy.integrate.solve_ivp(rhs, (0.0, 10.0), z0, t_eval=t, rtol=1e-11, atol=1e-13, method="DOP853")
    X, Phi, dissipated = sol.y[: 2 * n].T, sol.y[2 * n: 2 * n + r].T, sol.y[-1]
    V = np.asarray(lyapunov_function(m.P, gamma, X, Phi))
    np.testing.assert_allclose(V + dissipated, V[0], rtol=1e-8)
    assert np.all(np.diff(V) <= 1e-10 * V[0]) and V[-1] < 0.9 * V[0]


def test_lyapunov_function_forms():
    rng = np.random.default_rng(6)
    P = lyapunov_matrices([36.0, 20.0], [8.0, 6.0], [4.0, 3.0]).P
    X, Phi = rng.normal(size=(7, 4)), rng.normal(size=(7, 3))
    gamma = np.array([2.0, 0.5, 4.0])
    loop = [x @ P @ x + phi @ np.linalg.solve(np.diag(gamma), phi) for x, phi in zip(X, Phi)]
    np.testing.assert_allclose(lyapunov_function(P, gamma, X, Phi), loop, rtol=1e-13)
    np.testing.assert_allclose(lyapunov_function(P, np.diag(gamma), X, Phi), loop, rtol=1e-13)
    jitted = jax.jit(lyapunov_function)(jnp.asarray(P), jnp.asarray(gamma), jnp.asarray(X[0]), jnp.asarray(Phi[0]))
    np.testing.assert_allclose(jitted, loop[0], rtol=1e-13)
    with pytest.raises(ConfigError, match=r"X must have shape \(\.\.\., 4\)"):
        lyapunov_function(P, gamma, X[:, :3], Phi)
    with pytest.raises(ConfigError, match=r"Phi must have shape \(\.\.\., 3\)"):
        lyapunov_function(P, gamma, X, Phi[:, :2])
    with pytest.raises(ConfigError, match=r"gamma must have shape"):
        lyapunov_function(P, np.ones((3, 2)), X, Phi)


# ---------------------------------------------------------------------------- adaptation gains


def test_adaptation_gain_constant_regressor_matches_closed_loop_eigenvalue():
    kp, kv, psi, u, T = 36.0, 8.5, 3.0, 0.01, 20.0  # u ~ acceleration / 100 kg
    g = adaptation_gains(np.full((500, 1, 1), u), 0.01, kp, kv, psi, time_constant=T)
    np.testing.assert_allclose(g.gamma, kp / (T * u**2 * psi), rtol=1e-9)  # R = u^2 G(0) = u^2 psi / kp
    np.testing.assert_allclose(g.mode_time_constants, [T], rtol=1e-9)
    np.testing.assert_allclose(g.error_time_constant, 1 / (kv / 2), rtol=1e-12)
    # full LTI loop [X; Phi]: the slow eigenvalue is -1/T up to the time-scale ratio
    full = np.array([[0.0, 1.0, 0.0], [-kp, -kv, u], [-g.gamma[0] * u * psi, -g.gamma[0] * u, 0.0]])
    slow = min(np.linalg.eigvals(full), key=abs)
    assert abs(slow.imag) < 1e-12 and abs(-1 / slow.real / T - 1) < 0.02


def test_adaptation_gain_sinusoid_weights_by_real_part_of_filter():
    kp, kv, psi, u0, w, T = 36.0, 8.5, 3.0, 0.05, 5.0, 15.0
    re_g = (psi * kp + (kv - psi) * w**2) / ((kp - w**2) ** 2 + (kv * w) ** 2)
    dt = 0.002
    t = np.arange(0.0, 40 * 2 * np.pi / w, dt)
    g = adaptation_gains((u0 * np.sin(w * t))[:, None, None], dt, kp, kv, psi, time_constant=T)
    np.testing.assert_allclose(g.excitation[0, 0], u0**2 / 2 * re_g, rtol=5e-3)
    assert abs(re_g / (psi / kp) - 1) > 0.5  # the DC-gain rule would be far off here

    gamma = g.gamma[0]

    def rhs(time, z):
        e, ed, phi = z
        u = u0 * np.sin(w * time)
        return [ed, -kp * e - kv * ed + u * phi, -gamma * u * (psi * e + ed)]

    times = np.array([T, 2 * T])
    sol = scipy.integrate.solve_ivp(rhs, (0, 2 * T), [0.0, 0.0, 1.0], t_eval=times, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(-times / np.log(sol.y[2]), T, rtol=0.03)


def test_adaptation_gain_modes_report_identifiability():
    dt, t = 0.01, np.arange(0.0, 10 * 2 * np.pi / 0.7, 0.01)  # whole periods
    base = np.sin(0.7 * t) + 0.5
    same = np.stack([base, base], axis=-1)[:, None, :]  # eq 3.29's equal columns
    g = adaptation_gains(same, dt, 36.0, 8.5, 3.0, time_constant=10.0)
    assert np.isinf(g.mode_time_constants[0]) and np.isfinite(g.mode_time_constants[1])
    np.testing.assert_allclose(g.mode_time_constants[1], 10.0 / 2, rtol=1e-6)  # the sum mode is twice as fast
    two = np.stack([0.01 * np.sin(0.7 * t), 3.0 * np.cos(0.7 * t)], axis=-1)[:, None, :]
    h = adaptation_gains(two, dt, 36.0, 8.5, 3.0, time_constant=10.0)
    np.testing.assert_allclose(h.mode_time_constants, [10.0, 10.0], rtol=0.02)  # orthogonal columns decouple
    assert h.gamma[0] / h.gamma[1] > 1e4  # the small column gets the large gain
    two_joints = np.stack([np.stack([base, 0 * t], -1), np.stack([0 * t, np.cos(t)], -1)], axis=1)
    k = adaptation_gains(two_joints, dt, [36.0, 20.0], [8.5, 6.0], [3.0, 2.0], time_constant=10.0)
    assert k.gamma.shape == (2,) and np.allclose(k.mode_time_constants, 10.0, rtol=1e-9)


def test_adaptation_gain_errors():
    t = np.arange(0.0, 10.0, 0.01)
    unexcited = np.stack([np.sin(t), 0 * t], axis=-1)[:, None, :]
    with pytest.raises(ConfigError, match=r"m3 is not excited"):
        adaptation_gains(unexcited, 0.01, 36.0, 8.5, 3.0, time_constant=10.0, parameter_names=["m2", "m3"])
    with pytest.raises(ConfigError, match=r"shape \(K >= 2, n=2, r\).*\(1000, 1, 2\)"):
        adaptation_gains(unexcited, 0.01, [36.0, 36.0], 8.5, 3.0, time_constant=10.0)
    with pytest.raises(ConfigError, match=r"time_constant must be a positive number of seconds, got -1"):
        adaptation_gains(unexcited, 0.01, 36.0, 8.5, 3.0, time_constant=-1.0)
    with pytest.raises(ConfigError, match=r"psi must lie in the open interval"):
        adaptation_gains(unexcited, 0.01, 36.0, 8.5, 9.0, time_constant=10.0)


def test_disagreement_message_when_frequency_and_time_are_unattainable():
    with pytest.raises(ConfigError, match=r"no damping ratio \(the fastest settling at this frequency is 5\.266 s\)"):
        design_pd_gains(damping_ratio=0.707, natural_frequency=1.0, settling_time=2.0)
