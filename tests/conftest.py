import os
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
# compiled derivatives kept in the clone (as the Makefile does), never in the home folder
os.environ.setdefault("LEGMODEL_COMPILED", str(Path(__file__).resolve().parent.parent / "cache" / "compiled"))


@pytest.fixture(scope="session")
def config2_short(tmp_path_factory):
    """Config 2 reproduced on the short tasks, 6 segments per task: the start of the studies' tests."""
    from legmodel.model.params import ProblemSettings
    from legmodel.model.spec import RunSpec, Strategy
    from legmodel.model.tasks import short_tasks
    from legmodel.results import ResultsFolder
    from legmodel.search.driver import reproduce

    out = tmp_path_factory.mktemp("config2-short")
    spec = RunSpec(2, short_tasks(), settings=ProblemSettings(segments=6, T_max=9.0),
                   strategy=Strategy(mesh=(6,), starts=1))
    reproduce([spec], out=out, progress=None, jobs=1)
    return ResultsFolder(out).read(2)
