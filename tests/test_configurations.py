import pytest

import legmodel as lm
from legmodel.cli import main


@pytest.mark.parametrize(
    ("key", "muscles"),
    [(0, ()), (1, ("SOL", "VAS")), (2, ("VAS", "GAS")), (3, ("GAS", "RF", "GMAX")),
     (4, ("GAS", "RF", "HAM")), ("single-bi", ("VAS", "GAS")), ("3", ("GAS", "RF", "GMAX"))],
)
def test_configurations_by_number_and_name(key, muscles):
    c = lm.configuration(key)
    assert c.muscles == muscles
    assert c.names[:3] == ("SEA1", "SEA2", "SEA3")
    assert [a.name for a in c.actuators if a.codesigned] == list(muscles)


def test_configuration_tells_its_actuators():
    text = str(lm.configuration(2))
    assert "GAS" in text and "VAS" in text and "SEA3" in text and "co-designed" in text


def test_unknown_configuration_lists_valid():
    with pytest.raises(lm.ConfigurationError) as err:
        lm.configuration(7)
    for c in lm.CONFIGURATIONS:
        assert f"{c.number} ({c.name})" in str(err.value)


def test_cli_info(capsys):
    assert main(["info", "--config", "2"]) == 0
    out = capsys.readouterr().out
    assert "m4" in out and "[kg]" in out and "GAS" in out and "W/(N m)^2" in out
    assert main(["info", "--config", "9"]) == 2
    assert "valid configurations" in capsys.readouterr().err


def test_design_reads_and_writes_gamma_by_name():
    import dataclasses

    import casadi as ca
    import numpy as np

    from legmodel.model.design import Design

    free = dataclasses.replace(lm.configuration(2), free_radii=("GAS",))
    gamma = np.array([5600.0, 1.7, 6.3e5, 1.1, 0.05, 0.02])  # k VAS, GAS; n VAS, GAS; GAS's two radii
    d = Design.of(free, gamma)
    assert d.by_muscle() == {"VAS": (5600.0, 6.3e5), "GAS": (1.7, 1.1)} and d.lists() == ([5600.0, 1.7], [6.3e5, 1.1])
    assert d.vector().tobytes() == gamma.tobytes()
    assert Design.from_muscles(free, d.by_muscle(), {"GAS": [-0.05, -0.02, 0.0]}).vector().tobytes() == gamma.tobytes()
    assert Design.tail(free) == (0.075, 0.035) and Design.size(free) == 6
    assert Design.positions(free.muscles, "GAS") == (1, 3)
    assert d.radius_vectors(free) == {"VAS": [0.0, 0.075, 0.0], "GAS": [-0.05, -0.02, 0.0]}
    assert d.with_muscle("VAS", 1.0, 2.0).vector().tolist() == [1.0, 1.7, 2.0, 1.1, 0.05, 0.02]
    assert Design.of(lm.configuration(0), None).by_muscle() == {} == Design.of(free, np.zeros(0)).by_muscle()
    g = ca.SX.sym("g", 6)  # the model's Functions read a symbolic gamma the same way
    assert str(Design.of(free, g).n[1]) == "g_3" and str(Design.of(free, g).radius_vectors(free)["GAS"][0]) == "(-g_4)"
