"""The paper's findings judged across basins, and the figure of the local optima."""

import matplotlib

matplotlib.use("Agg")

import pandas as pd  # noqa: E402

from legmodel.report import plots_search  # noqa: E402
from legmodel.search import basins


def _table(optima: dict[str, list[float]]) -> pd.DataFrame:
    rows = [{"config": c, "start": i, "kind": "paper" if i == 0 else "motion", "converged": True, "objective": e,
             "E_total": e, "T_total": 1.0, "middle_objective": None, "refined_objective": None, "chosen": i == 0,
             "wall_s": 1.0} for c, es in optima.items() for i, e in enumerate(es)]
    return pd.DataFrame(rows)


def test_a_finding_is_reproduced_refuted_or_depends_on_the_basin():
    summary = {"1": {"E_total": 40.0}, "2": {"E_total": 30.0}, "3": {"E_total": 35.0}}
    table = _table({"1": [40.0, 41.0], "2": [30.0, 42.0, 43.0], "3": [35.0, 36.0]})
    f = basins.findings(summary, table).set_index("finding")
    # config 2 below config 1 at the best optima, but in only 2 of 6 basin pairs
    assert f.loc["biarticulation (config 2) beats mono-compliance (config 1)", "verdict"] == "depends on the basin"
    # config 3 below config 1 at the best optima and in every pair
    assert f.loc["config 3 beats config 1", "verdict"] == "reproduced"
    assert "paper [J]" in f.columns


def test_off_the_papers_sizes_a_finding_says_nothing_about_the_paper():
    summary = {"1": {"E_total": 30.0}, "3": {"E_total": 35.0}}
    table = _table({"1": [30.0], "3": [35.0]})
    f = basins.findings(summary, table, paper_sizes=False)
    assert "paper [J]" not in f.columns
    assert list(f.verdict) == ["fails here"]


def test_only_the_starts_that_went_on_are_ringed():
    table = _table({"1": [40.0, 41.0, 45.0]})
    table.loc[0, "refined_objective"] = 39.0
    fig = plots_search.plot_basins(table)
    rings = [ln for ax in fig.axes for ln in ax.lines if ln.get_marker() == "o" and ln.get_markersize() == 11]
    assert len(rings) == 2  # the one refined start, on both panels
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "from another config" not in labels  # no seed was drawn


def test_the_spread_of_one_optimum_reached_twice_is_zero_not_solver_noise():
    table = _table({"3": [83.0138, 83.0138 * (1 + 1.5e-10)], "4": [200.0, 203.0]})
    bs = basins.basin_summary(table, {"3": 83.0, "4": 200.0})
    assert bs.loc["3", "spread [%]"] == 0.0
    assert bs.loc["4", "spread [%]"] == 1.5
    assert list(bs.loc[:, "distinct optima"]) == [1, 2]


def test_a_configuration_without_a_star_is_told_why():
    import pandas as pd

    from legmodel.search.basins import unstarred

    table = pd.DataFrame([{"config": "1", "chosen": False}, {"config": "2", "chosen": True},
                          {"config": "3", "chosen": False}, {"config": "4", "chosen": False}])
    said = unstarred(table, {"1": {"optimum_origin": "paper-seed0 final result, from config 2"},
                             "2": {}, "3": {"seeded_from": "4"}, "4": {}})
    assert "Config 1 has no star: the archive's search ended it from config 2's result" in said
    assert "Config 3 has no star: its reported result was solved from config 4's" in said
    assert "Config 4 has no star: none of these starts" in said and "Config 2" not in said
    assert unstarred(table[table.config == "2"], {}) == ""
