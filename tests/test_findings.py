"""The first page's findings box: every verdict and every explaining line follows its condition."""

from __future__ import annotations

import copy

import pandas as pd
import pytest

from legmodel.model.configurations import configuration
from legmodel.model.paper import TABLE_III, TABLE_IV
from legmodel.report.findings import claims, findings_markdown


def _paper_like(scale: float = 1.0) -> dict[str, dict]:
    """Summary entries with Table IV's energies and times (energies times ``scale``) and Table III's
    designs, GAS carrying config 2's muscle energy and the n_max muscles nearly idle."""
    out = {}
    for c in range(5):
        e = TABLE_IV["E_total"][c] * scale
        entry = {"converged": True, "verification": {"passed": True}, "E_total": e,
                 "T_total": TABLE_IV["T_total"][c], "k": {}, "n": {}, "E_MA": 0.2 * e if c else 0.0,
                 "E_per_actuator": {}}
        ap = configuration(c).params
        for m, (k, n) in TABLE_III.get(c, {}).items():
            entry["k"][m], entry["n"][m] = float(k), float(ap.n_max if n is None else n)
            entry["E_per_actuator"][m] = 1e-4 * e if n is None else 0.1 * e
        if "GAS" in entry["k"]:
            entry["E_per_actuator"]["GAS"] = 0.19 * e
        out[str(c)] = entry
    return out


def _starts(summary: dict[str, dict]) -> pd.DataFrame:
    return pd.DataFrame([{"config": c, "converged": True, "E_total": s["E_total"]} for c, s in summary.items()])


def _verdicts(summary: dict, quick: bool = False) -> dict[str, str]:
    return {c.name: c.verdict for c in claims(summary, _starts(summary), quick)}


def test_the_paper_s_own_numbers_reproduce_every_claim():
    s = _paper_like()
    assert _verdicts(s) == {"Savings": "reproduced", "Ranking": "reproduced", "GAS": "reproduced",
                            "Passive muscles": "reproduced", "Times": "reproduced"}
    found = claims(s, _starts(s), False)
    assert all(not c.why for c in found)  # nothing differs, so nothing is explained
    text = findings_markdown(found, s, False)
    assert "5 reproduced" in text and "quick build" not in text


def test_a_switched_off_gas_refutes_gas_and_the_ranking_and_says_why():
    s = _paper_like(0.4)
    for c in ("2", "3", "4"):
        s[c]["k"]["GAS"], s[c]["E_per_actuator"]["GAS"] = 1.5, 1e-4
    s["1"]["k"]["SOL"] = 1.0
    s["2"]["E_total"] = s["1"]["E_total"]  # the same machine
    v = _verdicts(s)
    assert v["GAS"] == "refuted" and v["Ranking"] == "refuted"
    by = {c.name: c for c in claims(s, _starts(s), False)}
    assert "no use for GAS" in by["GAS"].why and "the same machine" in by["GAS"].why
    assert "ties with config 1" in by["Ranking"].ours and "switched off" in by["Ranking"].why
    assert "0.4" in by["Savings"].why  # the energies' ratio to the paper's, computed


def test_the_explaining_lines_need_their_condition():
    s = _paper_like(0.4)
    s["2"]["k"]["GAS"] = 1.5  # GAS off, but SOL of config 1 on: not "the same machine"
    by = {c.name: c for c in claims(s, _starts(s), False)}
    assert "the same machine" not in by["GAS"].why
    s = _paper_like(2.0)  # energies above the paper's: no line on joules being lower
    assert not {c.name: c for c in claims(s, _starts(s), False)}["Savings"].why


def test_passive_muscles_are_judged_by_their_motor_energy():
    s = _paper_like()
    s["1"]["E_per_actuator"]["VAS"] = 0.2 * s["1"]["E_total"]
    assert _verdicts(s)["Passive muscles"] == "partly"
    for c, m in (("1", "VAS"), ("2", "VAS"), ("3", "GMAX")):
        s[c]["E_per_actuator"][m] = 0.2 * s[c]["E_total"]
    assert _verdicts(s)["Passive muscles"] == "refuted"


def test_savings_off_by_more_than_ten_points_are_partly_and_no_saving_refutes():
    s = _paper_like()
    for c in ("1", "2", "3", "4"):
        s[c]["E_total"] = 0.5 * s["0"]["E_total"]
    assert _verdicts(s)["Savings"] == "partly"
    s["4"]["E_total"] = 2 * s["0"]["E_total"]
    assert _verdicts(s)["Savings"] == "refuted"


@pytest.mark.parametrize("quick", [True, False])
def test_the_box_names_a_quick_build_and_unverified_results(quick):
    s = _paper_like()
    s["3"] = copy.deepcopy(s["3"]) | {"verification": {"passed": False}}
    s["4"] = copy.deepcopy(s["4"]) | {"converged": False}
    text = findings_markdown(claims(s, _starts(s), quick), s, quick)
    assert ("quick build" in text) is quick
    assert ("**Savings: holds here.**" in text) is quick and ("**Savings: reproduced.**" in text) is not quick
    assert "config(s) 4 did not converge" in text and "config(s) 3 failed a check" in text
    assert text.startswith("````{admonition} What this build finds")


def test_a_selection_without_the_baseline_or_config_2_tests_what_it_can():
    s = {c: e for c, e in _paper_like().items() if c in ("1", "3")}
    assert set(_verdicts(s)) == {"Passive muscles"}


def test_the_bias_claim_follows_the_archive_and_is_left_out_without_one():
    from legmodel.report.findings import bias_claim
    from legmodel.studies.bias import Plan

    def entry(name, e2, passed=True):
        energies = zip("01234", [100, 30, e2, 25, 50], strict=True)
        return {"name": name, "waypoints": [[0, 0]],
                "configs": {lb: {"E_total": e, "objective": e, "converged": True, "passed": passed,
                                 "nesting_holds": True} for lb, e in energies}}

    def archive(wins, n, paper2=True):
        return {"plan": Plan().key(), "sequences": [entry(f"random-{i:02d}", 20 if i < wins else 40) for i in range(n)]
                + [entry("paper", 20 if paper2 else 40)]}

    assert bias_claim(None) is None and bias_claim({"plan": Plan().key(),
                                                   "sequences": [entry("random-00", 20, passed=False)]}) is None
    assert bias_claim(archive(8, 8)).verdict == "refuted"
    c = bias_claim(archive(2, 8))
    assert c.verdict == "reproduced" and c.ours.startswith(
        "in the bias test's archive (computed once, at its own size) config 2 is among the least-energy "
        "configurations (within 1 %) on 2 of the 8 fully verified random task sequences of the paper's kind (of 8 "
        "drawn); config 3 on 6")
    assert c.ours.endswith("; and on our reconstruction of its tasks") and c.evidence[0] == "generated/beyond"
    assert bias_claim(archive(5, 8)).verdict == "partly"
    assert bias_claim(archive(1, 8, paper2=False)).verdict == "not tested"
    assert bias_claim(archive(1, 8, paper2=False)).ours.endswith(", but not on our reconstruction of its tasks")
    assert bias_claim(archive(3, 3)).verdict == "not tested"  # too few to judge
