"""The run specification: validated, hashed, stored in the result file and rebuilt from it."""

import json

import numpy as np
import pytest

from legmodel.model.configurations import ConfigurationError, configuration
from legmodel.model.params import ParameterError, ProblemSettings
from legmodel.model.spec import RunSpec, Strategy, parse_overrides

SMALL = ProblemSettings(segments=6, T_max=9.0)


def test_round_trip_and_key():
    spec = RunSpec(2, "short", settings=SMALL).override(["leg.J4=0.25", "actuators.sea_k=800", "weights.w_time=2"])
    back = RunSpec.from_dict(json.loads(json.dumps(spec.to_dict())))
    assert back == spec and back.key() == spec.key()
    assert back.leg.J4 == 0.25 and back.config.params.sea_k == 800 and back.weights.w_time == 2
    assert spec.key() != RunSpec(2, "short", settings=SMALL).key()


def test_the_summed_path_cost_round_trips_and_the_integral_keeps_the_old_keys():
    spec = RunSpec(0, "short", settings=SMALL)
    assert "path_cost" not in spec.to_dict()["method"]  # files and caches written before it still match
    summed = spec.override(["method.path_cost=sum"])
    back = RunSpec.from_dict(json.loads(json.dumps(summed.to_dict())))
    assert back == summed and back.method.path_cost == "sum" and back.key() != spec.key()


def test_periodic_pretension_round_trips_and_zero_keeps_the_old_keys():
    spec = RunSpec(2, "short")
    assert "pretension" not in spec.to_dict()["method"]
    periodic = spec.override(["method.pretension=periodic"])
    back = RunSpec.from_dict(periodic.to_dict())
    assert back == periodic and back.method.pretension == "periodic" and back.key() != spec.key()
    with pytest.raises(ParameterError, match="Method.pretension = 'free': choose one of zero, periodic"):
        spec.override(["method.pretension=free"])


@pytest.mark.parametrize(("override", "words"), [
    ("method.path_cost=mean", ["Method.path_cost", "integral, sum"]),
    ("leg.m4=-1", ["LegParams.m4", "positive"]),
    ("leg.mass=3", ["unknown field", "valid fields are l1"]),
    ("motor.x=1", ["SECTION one of actuators, leg"]),
    ("settings.segments=2.5", ["segments", "whole number"]),
    ("method.zmp=exact", ["Method.zmp", "cart-table, multibody"]),
    ("strategy.starts=0", ["starts"]),
])
def test_overrides_are_refused_with_one_clear_line(override, words):
    with pytest.raises(ParameterError) as err:
        RunSpec(2, "short", settings=SMALL).override([override])
    for w in words:
        assert w in str(err.value)
    assert "\n" not in str(err.value)


def test_parse_overrides_needs_an_equals_sign():
    assert parse_overrides(["leg.m4=12", "method.zmp=multibody"]) == {"leg.m4": 12, "method.zmp": "multibody"}
    with pytest.raises(ParameterError, match="SECTION.FIELD=VALUE"):
        parse_overrides(["leg.m4"])


def test_configuration_of_your_own(tmp_path):
    path = tmp_path / "my.json"
    path.write_text(json.dumps({"name": "sol-vas-gas", "muscles": {"SOL": [-0.075, 0, 0], "VAS": [0, 0.075, 0],
                                                                   "GAS": [-0.075, -0.035, 0]},
                                "actuators": {"n_max": 1e5}}))
    c = configuration(str(path))
    assert c.label == "sol-vas-gas" and c.muscles == ("SOL", "VAS", "GAS") and c.params.n_max == 1e5
    assert configuration(c.to_dict()) == c
    (tmp_path / "bad.json").write_text("{\"name\": \"x\", \"muscles\": {\"SOL\": [1, 2]}}")
    with pytest.raises(ConfigurationError, match="bad.json.*three radii"):
        configuration(str(tmp_path / "bad.json"))
    (tmp_path / "broken.json").write_text("{name: x}")
    with pytest.raises(ConfigurationError, match="broken.json: not valid JSON"):
        configuration(str(tmp_path / "broken.json"))


def test_strategy_mesh_must_end_at_the_segments():
    with pytest.raises(ParameterError, match="must end at segments = 6"):
        RunSpec(0, "short", settings=SMALL, strategy=Strategy(mesh=(3, 5)))


@pytest.mark.slow
def test_result_file_rebuilds_its_problem(tmp_path):
    """The specification read back from a result file re-solves, from the stored solution, to the stored objective."""
    from legmodel.ocp import ipopt
    from legmodel.results import ResultsFolder, guess_from_dataset, spec_of
    from legmodel.search.driver import reproduce
    from legmodel.solve.stages import stage_problem

    spec = RunSpec(2, "short", settings=SMALL, strategy=Strategy(starts=1)).override(["leg.J4=0.25"])
    reproduce([spec], tmp_path, progress=None, jobs=1)
    ds = ResultsFolder(tmp_path).read(2)
    back = spec_of(ds)
    assert back == spec  # J4 = 0.25 included: the result knows its leg
    stored = ds.attrs["stages"][-1]
    problem = stage_problem(back, stored["stage"], back.settings.segments)
    again = problem.solve(guess_from_dataset(ds), options=ipopt.polish(back.settings))
    assert again.success
    assert again.objective == pytest.approx(stored["objective"], rel=1e-6)
    assert again.iterations < 20


def test_weights_and_fixed_design_are_parameters_of_one_build():
    """Changing a weight or the fixed design shares the built NLP and changes the objective as it should."""
    from legmodel.model.params import Weights
    from legmodel.solve.stages import rigid_guess, stage_problem

    spec = RunSpec(2, "short", settings=SMALL)
    gamma = np.array([5000.0, 2e4, 3e5, 9e3])
    p = stage_problem(spec, "fixed", 6, gamma_fixed=gamma)
    q = p.with_values(weights=Weights(w_time=3.0), gamma_fixed=2 * gamma)
    assert q.nlp is p.nlp
    rigid = stage_problem(spec, "rigid", 6)
    guess = rigid_guess(rigid)
    f = lambda prob: float(prob.nlp.objective(rigid.pack(guess), prob.parameters()))  # noqa: E731
    r2 = rigid.with_values(weights=Weights(w_time=3.0))
    assert f(r2) - f(rigid) == pytest.approx(2.0 * guess.T.sum(), rel=1e-9)  # w_time multiplies T_total
    from legmodel.ocp.problem import SolveError

    with pytest.raises(SolveError, match="beta_zmp"):
        p.with_values(weights=Weights(beta_zmp=50.0))


def test_a_shared_build_is_billed_once():
    """The NLP build is billed to the first solve of a problem or of its first variant, and never again."""
    from legmodel.model.params import Weights
    from legmodel.ocp import ipopt
    from legmodel.solve.stages import rigid_guess, stage_problem

    spec = RunSpec(0, "short", settings=SMALL)
    p = stage_problem(spec, "rigid", 6)
    first, second = p.with_values(weights=Weights(w_time=2.0)), p.with_values(weights=Weights(w_time=0.5))
    guess = rigid_guess(p)
    a = first.solve(guess, options=ipopt.cold(SMALL))
    b = second.solve(guess, options=ipopt.cold(SMALL))
    assert a.build_s >= p.build_s > 0
    assert b.build_s <= a.build_s - p.build_s + 0.05  # only its own nlpsol set-up (tens of ms at most)


def test_one_mesh_keeps_everything_but_the_mesh_and_the_starts():
    spec = RunSpec(2, "short", settings=SMALL, strategy=Strategy(starts=6, seed=3))
    one = spec.on_one_mesh(4, 1)
    assert one.settings.segments == 4 and one.mesh == (4,) and one.strategy.starts == 1 and one.strategy.seed == 3
    assert one.settings.T_max == spec.settings.T_max and one.config == spec.config
    assert spec.on_one_mesh(4).strategy.starts == 6


def test_the_subpackages_export_their_public_names():
    import importlib
    import pkgutil
    import types

    for name in ("model", "ocp", "results", "solve"):
        pkg = importlib.import_module(f"legmodel.{name}")
        assert pkg.__doc__ and all(hasattr(pkg, n) for n in pkg.__all__)
        for info in pkgutil.iter_modules(pkg.__path__):  # a name never hides a module of the same name
            assert isinstance(getattr(pkg, info.name, importlib.import_module(f"{pkg.__name__}.{info.name}")),
                              types.ModuleType), f"legmodel.{name}.{info.name}"
