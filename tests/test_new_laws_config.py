"""Scenario records of the newer laws (robotadapt.config._laws): options, bodies, and what they build."""

import inspect
from types import SimpleNamespace

import numpy as np
import pytest

from robotadapt.config._laws import (OPTIONS, ConcurrentOptions, CompositeOptions, consistent_bodies, is_sliding,
                                     read_options)
from robotadapt.study.build import build_law
from robotadapt.config._reader import Reader
from robotadapt.control import AdaptationLaw, CompositeSlotineLi, ConcurrentLearning, ConsistentSlotineLi
from robotadapt.errors import ConfigError, ModelError
from robotadapt.registry import CONTROLLER_KINDS


def _options(kind, table, n=2):
    data = {} if table is None else {"options": table}
    return read_options(Reader(data, "controllers[2]", "test.toml"), kind, n)


def test_every_newer_kind_is_registered_and_sliding():
    for kind in ("composite", "concurrent_learning", "consistent"):
        assert kind in CONTROLLER_KINDS and is_sliding(kind)
    assert is_sliding("slotine_li") and not is_sliding("spong_ortega") and not is_sliding("craig")


@pytest.mark.parametrize("kind, law", [("composite", CompositeSlotineLi), ("concurrent_learning", ConcurrentLearning)])
def test_option_defaults_are_the_laws_defaults(kind, law):
    # Oracle: the controller class's own keyword defaults.
    record = _options(kind, None)
    defaults = inspect.signature(law.__init__).parameters
    for name, value in record.keywords().items():
        assert value == defaults[name].default, name


@pytest.mark.parametrize("kind, table, key", [
    ("composite", {"prediction_weight": -1.0}, "controllers[2].options.prediction_weight"),
    ("composite", {"prediction_weight": [1.0, 2.0, 3.0]}, "controllers[2].options.prediction_weight"),
    ("composite", {"filter_bandwidth": 0.0}, "controllers[2].options.filter_bandwidth"),
    ("concurrent_learning", {"capacity": 2.5}, "controllers[2].options.capacity"),
    ("concurrent_learning", {"criterion": "trace"}, "controllers[2].options.criterion"),
    ("concurrent_learning", {"novelty": -0.1}, "controllers[2].options.novelty"),
    ("concurrent_learning", {"rank": 3}, "controllers[2].options.rank"),
    ("consistent", {"capacity": 3}, "controllers[2].options"),
    ("slotine_li", {}, "controllers[2].options"),
])
def test_a_bad_option_names_its_key(kind, table, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.").replace("[", r"\[").replace("]", r"\]")):
        _options(kind, table)


def test_options_round_trip_and_keep_per_coordinate_weights():
    record = _options("concurrent_learning", {"data_weight": [1e-4, 1e-3], "capacity": 6, "criterion": "log_det"})
    assert record.data_weight == (1e-4, 1e-3) and record.capacity == 6
    assert _options("concurrent_learning", record.to_dict()) == record
    assert _options("composite", {"prediction_weight": [2.0, 2.0]}).prediction_weight == 2.0   # collapsed


def test_consistent_bodies_reads_one_gain_per_link():
    assert consistent_bodies([5.0] * 10 + [0.0] * 10 + [20.0] * 10, 3) == ((0, 2), (5.0, 20.0))
    with pytest.raises(ModelError, match="link 1"):
        consistent_bodies([5.0] * 10 + [1.0] * 9 + [2.0], 2)
    with pytest.raises(ModelError, match="10 inertial parameters per link"):
        consistent_bodies([5.0] * 15, 2)


def _adaptation(k, **changes):
    values = dict(gamma=(10.0,) * k, lower=(-np.inf,) * k, upper=(np.inf,) * k, sigma=0.0, dead_zone=0.0,
                  e_modification=0.0, sigma_radius=0.0, initial_estimate=None, regressor_signals="measured")
    values.update(changes)
    return SimpleNamespace(**values)


def test_build_law_passes_every_option_and_the_law():
    import robotadapt as ra

    model = ra.sam.simple_parameter_model()
    gains = SimpleNamespace(lambda_=(4.0, 5.0), kd=(300.0, 200.0))
    law = AdaptationLaw([1.0, 2.0, 3.0, 4.0], sigma=0.1)
    options = CompositeOptions(prediction_weight=(0.5, 0.25), filter_bandwidth=12.0)
    built = build_law("composite", model, gains, _adaptation(4), law, options)
    assert isinstance(built, CompositeSlotineLi) and built.law is law
    np.testing.assert_array_equal(np.asarray(built.prediction_weight), [0.5, 0.25])
    assert float(built.prediction_filter.bandwidth) == 12.0
    np.testing.assert_array_equal(np.asarray(built.lambda_), [4.0, 5.0])
    stack = ConcurrentOptions(data_weight=2.0, capacity=7, novelty=0.2, criterion="log_det")
    built = build_law("concurrent_learning", model, gains, _adaptation(4), law, stack)
    assert isinstance(built, ConcurrentLearning)
    assert (built.capacity, built.criterion, float(built.novelty)) == (7, "log_det", 0.2)
    assert set(OPTIONS) == {"composite", "concurrent_learning"}


def test_build_law_consistent_needs_a_chain_and_no_bounds():
    import robotadapt as ra
    from robotadapt.model.chain import Chain, Link

    arm = Chain([Link(joint="revolute", mass=1.0, com=[0.5, 0.0, 0.0], inertia=np.diag([0.02, 0.1, 0.1])),
                 Link(a=1.0, joint="revolute", mass=1.0, com=[0.5, 0.0, 0.0], inertia=np.diag([0.02, 0.1, 0.1]))])
    k = arm.parameters.shape[0]
    gains = SimpleNamespace(lambda_=(4.0, 4.0), kd=(10.0, 10.0))
    links = len(arm.links)
    from robotadapt.model.inertia import pseudo_inertia

    smallest = np.linalg.eigvalsh(np.asarray(pseudo_inertia(np.asarray(arm.parameters).reshape(links, 10))))[:, 0]
    physical = [i for i in range(links) if smallest[i] > 0]
    assert physical, "the test arm needs a physical link"
    gamma = tuple(20.0 if i in physical else 0.0 for i in range(links) for _ in range(10))
    built = build_law("consistent", arm, gains, _adaptation(k, gamma=gamma), None, None)
    assert isinstance(built, ConsistentSlotineLi) and tuple(built.bodies) == tuple(physical)
    with pytest.raises(ModelError, match="no adaptation bounds"):
        build_law("consistent", arm, gains, _adaptation(k, gamma=gamma, upper=(1e3,) * k), None, None)
    with pytest.raises(ModelError, match="needs a chain model"):
        build_law("consistent", ra.sam.simple_parameter_model(), gains, _adaptation(4), None, None)


# ------------------------------------------------------------------------------------------
# in scenario files (config/schema.py reads the records, study/build.py builds them)

SCENARIO = """
[scenario]
name = "newer-laws"
[plant]
model = "sam-complex"
gravity = "as-derived"
[reference]
kind = "operator-force"
[simulation]
duration = 1.0
dt = 0.001
[[controllers]]
name = "law"
kind = "KIND"
model = "sam-simple"
parameter_set = "table-4.2-estimated"
[controllers.gains]
lambda = [4.0, 4.0]
kd = [5000.0, 2000.0]
[controllers.adaptation]
gamma = [1.0e3, 1.0e3, 2.0e2, 2.0e2]
e_modification = 1.0e-5
sigma_radius = 50.0
sigma = 1.0e-6
EXTRA
"""


def _scenario(kind, extra=""):
    from robotadapt.config import loads

    return loads(SCENARIO.replace("KIND", kind).replace("EXTRA", extra), "laws.toml")


@pytest.mark.parametrize("kind, extra, law, option", [
    ("composite", "[controllers.options]\nprediction_weight = [0.5, 0.25]\nfilter_bandwidth = 12.0",
     CompositeSlotineLi, ("prediction_weight", [0.5, 0.25])),
    ("concurrent_learning", "[controllers.options]\ncapacity = 4\ncriterion = \"log_det\"", ConcurrentLearning,
     ("capacity", 4)),
    ("slotine_li", "", None, None),
])
def test_scenario_files_build_the_newer_laws_with_their_options(kind, extra, law, option):
    from robotadapt.config import loads, to_toml
    from robotadapt.control import SlotineLi
    from robotadapt.study.build import build_controller

    scenario = _scenario(kind, extra)
    assert loads(to_toml(scenario), "again.toml") == scenario
    controller = build_controller(scenario, scenario.controllers[0])
    assert type(controller) is (law or SlotineLi)
    np.testing.assert_array_equal(np.asarray(controller.lambda_), [4.0, 4.0])
    assert float(controller.law.e_modification) == 1e-5 and float(controller.law.sigma_radius) == 50.0
    assert float(controller.law.sigma) == 1e-6
    if option is not None:
        name, value = option
        np.testing.assert_array_equal(np.asarray(getattr(controller, name)), value)


def test_scenario_file_errors_name_the_key():
    from robotadapt.config import loads

    def text(kind, old="", new="", extra=""):
        return SCENARIO.replace("KIND", kind).replace(old, new).replace("EXTRA", extra) if old else \
            SCENARIO.replace("KIND", kind).replace("EXTRA", extra)

    with pytest.raises(ConfigError, match=r"controllers\[0\]\.options\.capacity"):
        loads(text("concurrent_learning", extra="[controllers.options]\ncapacity = -1"), "laws.toml")
    with pytest.raises(ConfigError, match=r"controllers\[0\]\.options"):
        loads(text("slotine_li", extra="[controllers.options]\ncapacity = 3"), "laws.toml")
    with pytest.raises(ConfigError, match=r"controllers\[0\]\.adaptation\.psi"):
        loads(text("composite", "sigma = 1.0e-6", "sigma = 1.0e-6\npsi = [2.0, 2.0]"), "laws.toml")
    with pytest.raises(ConfigError, match=r"controllers\[0\]\.adaptation\.e_modification"):
        loads(text("composite", "e_modification = 1.0e-5", "e_modification = -1.0"), "laws.toml")
    with pytest.raises(ConfigError, match=r"controllers\[0\]\.gains"):
        loads(text("composite", "lambda = [4.0, 4.0]", "damping_ratio = 0.7"), "laws.toml")
