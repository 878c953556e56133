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
