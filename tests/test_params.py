import math

import pytest

from legmodel import ActuatorParams, LegParams, ParameterError, ProblemSettings, Weights
from legmodel.model.params import MA_MOTOR, SEA_MOTOR


def test_defaults_are_table_one():
    p = LegParams()
    assert (p.l1, p.l2, p.l3, p.x_toe, p.x_heel) == (0.5, 0.5, 0.25, 0.4, -0.1)
    assert (p.m0, p.m1, p.m2, p.m3, p.m4) == (0.5, 1.0, 2.0, 2.0, 10.0)
    assert p.q_max[0] == pytest.approx(math.pi / 16)
    assert p.J1 == pytest.approx(1.0 * 0.5**2 / 12)
    assert p.J3 == pytest.approx(2.0 * 0.25**2 / 12)
    assert p.J4 == 0.0


def test_override_and_derived_inertia_follow():
    p = LegParams(m4=12.0, l2=0.6)
    assert p.m4 == 12.0
    assert p.J2 == pytest.approx(2.0 * 0.36 / 12)


@pytest.mark.parametrize(
    ("cls", "kwargs", "words"),
    [
        (LegParams, {"m2": 0.0}, ["m2", "positive"]),
        (LegParams, {"l1": -0.5}, ["l1", "positive"]),
        (LegParams, {"q_min": (0.5, 0.0, 0.0), "q_max": (0.1, 1.0, 1.0)}, ["q_min[0]", "below"]),
        (LegParams, {"x_heel": 0.5}, ["x_heel", "below"]),
        (LegParams, {"mass": 3.0}, ["unknown", "mass", "m4"]),
        (ActuatorParams, {"k_min": 10.0, "k_max": 1.0}, ["k_min", "below"]),
        (ActuatorParams, {"sea_n": -1.0}, ["sea_n", "positive"]),
        (Weights, {"w_zmp": -1.0}, ["w_zmp", "non-negative"]),
        (ProblemSettings, {"segments": 0}, ["segments", ">= 1"]),
    ],
)
def test_invalid_values_name_field_and_rule(cls, kwargs, words):
    with pytest.raises(ParameterError) as err:
        cls(**kwargs)
    for w in words:
        assert w in str(err.value)


def test_frozen():
    with pytest.raises(AttributeError):
        LegParams().m4 = 3.0  # type: ignore[misc]


def test_motor_loss_coefficients_match_design_notes():
    assert SEA_MOTOR.loss_coefficient == pytest.approx(69.0, rel=2e-3)
    assert MA_MOTOR.loss_coefficient == pytest.approx(3950.0, rel=2e-3)


def test_radii_override():
    p = ActuatorParams(radii={"GAS": (-0.05, -0.02, 0.0)})
    assert p.radius("GAS") == (-0.05, -0.02, 0.0)
    with pytest.raises(ParameterError, match="not all zero"):
        ActuatorParams(radii={"GAS": (0.0, 0.0, 0.0)})


def test_method_fields_are_typed_by_their_choices():
    import dataclasses
    import typing

    from legmodel.model.params import METHOD_CHOICES, Method

    hints = typing.get_type_hints(Method)
    assert {f.name: typing.get_args(hints[f.name]) for f in dataclasses.fields(Method)} == METHOD_CHOICES
    with pytest.raises(ParameterError, match="Method.zmp = 'exact': choose one of cart-table, multibody"):
        Method(zmp="exact")
