"""The results folder: one summary writer, rebuilt from the files, safe with two runs at once."""

import json
import multiprocessing

import pytest

from legmodel.model.params import ParameterError, ProblemSettings
from legmodel.results import ResultsFolder
from legmodel.runtime.parallel import default_jobs
from legmodel.search.driver import reproduce, specs_for

pytestmark = pytest.mark.slow

SMALL = ProblemSettings(segments=4, T_max=9.0)


def _one(args):
    config, out = args
    reproduce(specs_for([config], "short", settings=SMALL), out, progress=None, jobs=1)


@pytest.fixture(scope="module")
def two_at_once(tmp_path_factory):
    """Configurations 0 and 2 solved by two processes into one folder at the same time."""
    out = tmp_path_factory.mktemp("shared")
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_one, [(0, out), (2, out)])
    return ResultsFolder(out)


def test_two_runs_into_one_folder_lose_no_entry(two_at_once):
    data = json.loads((two_at_once.path / "summary.json").read_text())
    assert set(data) == {"0", "2"}
    assert two_at_once.labels() == ["0", "2"]


@pytest.mark.parametrize("damage", ["{\"0\": {bad json", None])
def test_summary_is_rebuilt_when_missing_or_corrupt(two_at_once, damage):
    path = two_at_once.path / "summary.json"
    if damage is None:
        path.unlink()
    else:
        path.write_text(damage)
    data = two_at_once.summary()
    assert set(data) == {"0", "2"} and data["2"]["converged"]
    assert json.loads(path.read_text()) == json.loads(json.dumps(data))


def test_folder_names_each_configuration_file(two_at_once):
    assert two_at_once.file(2).name == two_at_once.file("single-bi").name == "config-2.nc"
    with pytest.raises(FileNotFoundError, match="no result for configuration 4"):
        two_at_once.read(4)


def test_configuration_of_your_own_through_the_cli(tmp_path):
    from legmodel.cli import main

    cfg = tmp_path / "my.json"
    cfg.write_text(json.dumps({"name": "sol-vas-gas", "muscles": {"SOL": [-0.075, 0, 0], "VAS": [0, 0.075, 0],
                                                                   "GAS": [-0.075, -0.035, 0]}}))
    out = tmp_path / "out"
    assert main(["reproduce", "--configs", str(cfg), "--tasks", "short", "--segments", "4", "--t-max", "9",
                 "--starts", "1", "--set", "actuators.sea_k=800", "--out", str(out)]) == 0
    ds = ResultsFolder(out).read("sol-vas-gas")
    assert list(ds.actuator.values) == ["SEA1", "SEA2", "SEA3", "SOL", "VAS", "GAS"]
    assert ds.attrs["spec"]["config"]["actuators"] == {"sea_k": 800}
    assert float(ds.k.sel(actuator="SEA1")) == 800


def test_jobs_default_to_the_cores():
    assert default_jobs() >= 1


@pytest.mark.parametrize(("params", "words"), [
    ({"wtime": 2.0}, ["unknown parameter(s) wtime", "valid parameters are configs"]),
    ({"w_time": "fast"}, ["w_time = 'fast'", "must be int or float"]),
    ({"segments": 0}, ["segments"]),
    ({"configs": [9]}, ["unknown configuration 9"]),
    ({"overrides": {"leg.m4": -1}}, ["LegParams.m4"]),
])
def test_notebook_parameters_refused_before_any_work(params, words, capsys):
    from legmodel.cli import main

    assert main(["notebook", "results", "--quick", *sum((["-p", k, repr(v)] for k, v in params.items()), [])]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    for w in words:
        assert w in err


def test_check_parameters_refuses_an_unknown_notebook():
    from legmodel.book import check_parameters

    with pytest.raises(ParameterError, match="choose from pendulum, modelling"):
        check_parameters("result", {})


def test_a_json_file_with_the_same_text_is_not_rewritten(tmp_path):
    from legmodel.results import write_json

    path = tmp_path / "x.json"
    write_json({"a": 1}, path)
    inode = path.stat().st_ino  # an atomic replace gives the file a new inode
    write_json({"a": 1}, path)
    assert path.stat().st_ino == inode
    write_json({"a": 2}, path)
    assert '"a": 2' in path.read_text()


def test_a_cached_study_stands_only_for_its_own_key(tmp_path):
    from legmodel.results import cached_json, write_json

    path = tmp_path / "study.json"
    assert cached_json(path, "k1") is None  # missing
    write_json({"key": "k1", "x": 1}, path)
    assert cached_json(path, "k1") == {"key": "k1", "x": 1}
    assert cached_json(path, "k2") is None  # other inputs
    path.write_text('{"key": "k1", ')  # cut short: computed again, not a JSON error
    assert cached_json(path, "k1") is None
