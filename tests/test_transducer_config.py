"""The ``[transducer]`` record of scenario files (robotadapt.reference._transducer_kind)."""

import inspect

import numpy as np
import pytest
from scipy import signal

from robotadapt.config._reader import Reader
from robotadapt.errors import ConfigError
from robotadapt.reference import ForceTransducer, KalmanForceFilter, SOSFilter
from robotadapt.reference._transducer_kind import (FILTER_KEYS, FilterSpec, TransducerSpec, read_transducer,
                                                   online_reference)


def _read(data):
    return read_transducer(Reader(data, "transducer", "test.toml"))


def test_defaults_are_the_transducer_class_defaults():
    # Oracle: ForceTransducer's own keyword defaults (the datasheet figures) read by inspection.
    spec = _read({})
    defaults = {name: p.default for name, p in inspect.signature(ForceTransducer.__init__).parameters.items()
                if name != "self"}
    for name, value in defaults.items():
        assert getattr(spec, name) == pytest.approx(value), name
    built = spec.transducer()
    for name, value in defaults.items():
        assert float(getattr(built, name)) == pytest.approx(value), name
    assert spec.filter.kind == "none" and spec.build(1e-3)[1] is None


@pytest.mark.parametrize("data, key", [
    ({"white_std": -0.1}, "transducer.white_std"),
    ({"quantum": "fine"}, "transducer.quantum"),
    ({"dropout_probability": 1.5}, "transducer.dropout_probability"),
    ({"lag_time_constant": float("inf")}, "transducer.lag_time_constant"),
    ({"filter": {"kind": "chebyshev"}}, "transducer.filter.kind"),
    ({"filter": {"kind": "butterworth", "order": 0}}, "transducer.filter.order"),
    ({"filter": {"kind": "butterworth", "time_constant": 0.1}}, "transducer.filter.time_constant"),
    ({"filter": {"kind": "kalman", "measurement_std": 0.0}}, "transducer.filter.measurement_std"),
    ({"filter": "butterworth"}, "transducer.filter"),
])
def test_a_bad_value_names_its_key(data, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        _read(data)


def test_unknown_keys_are_refused():
    with pytest.raises(ConfigError, match="unknown key.*transducer.gain"):
        _read({"gain": 2.0})
    with pytest.raises(ConfigError, match="unknown key.*transducer.filter.poles"):
        _read({"filter": {"kind": "none", "poles": 3}})


def test_filters_build_the_designs_they_name():
    dt = 1e-3
    butter = _read({"filter": {"kind": "butterworth", "order": 3, "cutoff": 8.0}}).filter.build(dt)
    # Oracle: scipy's own design.
    assert isinstance(butter, SOSFilter)
    np.testing.assert_allclose(np.asarray(butter.sos), signal.butter(3, 8.0, fs=1 / dt, output="sos"), rtol=1e-12)
    first = _read({"filter": {"kind": "first_order", "time_constant": 0.02}}).filter.build(dt)
    a = np.exp(-dt / 0.02)
    np.testing.assert_allclose(np.asarray(first.sos), [[1 - a, 0, 0, 1, -a, 0]], rtol=1e-12, atol=1e-15)
    second = _read({"filter": {"kind": "second_order", "bandwidth": 30.0, "damping": 0.7}}).filter.build(dt)
    b, den = signal.bilinear([900.0], [1.0, 42.0, 900.0], fs=1 / dt)
    np.testing.assert_allclose(np.asarray(second.sos)[0], np.concatenate([b, den]) / den[0], rtol=1e-12)
    kalman = _read({"filter": {"kind": "kalman", "process_std": 50.0, "measurement_std": 0.2}}).filter.build(dt)
    assert isinstance(kalman, KalmanForceFilter)
    assert float(kalman.process_variance) == pytest.approx(2500.0)
    assert float(kalman.measurement_variance) == pytest.approx(0.04)


@pytest.mark.parametrize("kind", list(FILTER_KEYS))
def test_records_round_trip_through_to_dict(kind):
    spec = TransducerSpec(white_std=0.3, bias=-0.2, dropout_probability=0.01, filter=FilterSpec(kind=kind))
    back = _read(spec.to_dict())
    assert back == spec
    assert set(spec.to_dict().get("filter", {})) <= {"kind", *FILTER_KEYS[kind]}


def test_online_reference_carries_the_scenario_reference_and_the_sensor():
    from robotadapt.config import load

    scenario = load("thesis-case3")
    sensor, filter_ = _read({"white_std": 0.7, "filter": {"kind": "butterworth"}}).build(scenario.simulation.dt)
    online = online_reference(scenario.reference, scenario.simulation, sensor, filter_)
    spec = scenario.reference
    assert online.n_samples == round(scenario.simulation.duration / scenario.simulation.dt) + 1
    assert float(online.k_f) == spec.k_f and [float(v) for v in online.q0] == list(spec.start)
    assert float(online.transducer.white_std) == 0.7 and online.filter is filter_
    # The force profile is the scenario's pushes: the first push's peak at its middle.
    push = spec.pushes[0]
    np.testing.assert_allclose(np.asarray(online.force(push.start + push.duration / 2)), push.force, rtol=1e-12)


def test_a_scenario_transducer_makes_the_reference_online():
    from robotadapt.config import load, loads, to_toml
    from robotadapt.reference import OnlineAdmittance
    from robotadapt.study.build import build_reference

    plain = load("thesis-case3")
    text = to_toml(plain) + "\n[transducer]\nwhite_std = 0.4\n[transducer.filter]\nkind = \"first_order\"\n" \
                            "time_constant = 0.02\n"
    scenario = loads(text, "sensed.toml")
    assert scenario.transducer.white_std == 0.4 and scenario.transducer.filter.kind == "first_order"
    assert loads(to_toml(scenario), "again.toml") == scenario
    online = build_reference(scenario)
    assert isinstance(online, OnlineAdmittance) and float(online.transducer.white_std) == 0.4
    np.testing.assert_allclose(np.asarray(online.filter.sos)[0, 0], 1 - np.exp(-1e-3 / 0.02), rtol=1e-12)
    assert not isinstance(build_reference(plain), OnlineAdmittance)
    with pytest.raises(ConfigError, match=r"transducer\.white_std"):
        loads(text.replace("white_std = 0.4", "white_std = -0.4"), "bad.toml")


def test_a_transducer_needs_a_force_driven_reference():
    from robotadapt.reference._transducer_kind import check_reference_kind

    check_reference_kind(Reader({}, "transducer", "t.toml"), "operator-force")
    with pytest.raises(ConfigError, match=r"t\.toml: transducer: .*operator-force.*\"sinusoids\""):
        check_reference_kind(Reader({}, "transducer", "t.toml"), "sinusoids")
