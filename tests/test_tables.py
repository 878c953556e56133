"""Tables III and IV, the verification tables and the page header, from hand-made summaries."""

from legmodel.book import defaults
from legmodel.model.params import ActuatorParams
from legmodel.ocp.verify import TOLERANCES
from legmodel.report import page
from legmodel.report.tables import design_flag, diagnostics_table, reductions, table_iii, table_iv, verification_table


def _entry(e_total: float, passed: bool = True, joint: float = 0.0) -> dict:
    ver = {"constraints": {**dict.fromkeys(TOLERANCES, 0.0), "joint_limits_rad": joint,
                           "dynamics_fine_grid_scaled": 2.0},
           "tolerances": TOLERANCES, "passed": passed,
           "resimulation": {"segment_max_q_error_rad": 1e-4, "open_loop_within_1deg_s": [0.5, 0.7]},
           "energy_balance": {"relative_residual": 2e-3, "tolerance": 1e-2, "fine_grid_relative_residual": 0.9}}
    return {"E_SEA": e_total, "E_MA": 0.0, "E_total": e_total, "P_mean_SEA": e_total / 10, "P_mean_MA": 0.0,
            "P_mean_total": e_total / 10, "T_total": 10.0, "k": {"SOL": 1.0, "VAS": 5e3}, "n": {"SOL": 1.0, "VAS": 2.0},
            "verification": ver}


SUMMARY = {0: _entry(400.0), 1: _entry(40.0, passed=False, joint=3e-3)}


def test_without_the_paper_only_our_columns_remain():
    assert any("paper" in c for c in table_iii(SUMMARY).columns)
    assert not any("paper" in c or "diff" in c for c in table_iii(SUMMARY, paper=False).columns)
    iv = table_iv(SUMMARY, paper=False)
    assert list(iv.index) == [0, 1] and iv.loc[1, "E_total [J]"] == 40.0
    assert reductions(SUMMARY, paper=False).loc[1, "E_total [%]"] == -90.0


def test_table_iv_has_a_block_of_rows_per_configuration():
    iv = table_iv(SUMMARY)
    assert list(iv.index) == [(c, s) for c in (0, 1) for s in ("ours", "paper", "diff [%]")]
    assert len(iv.columns) == 7  # the quantities of the paper's Table IV
    ours, theirs = iv.loc[(1, "ours"), "T_total [s]"], iv.loc[(1, "paper"), "T_total [s]"]
    assert iv.loc[(1, "diff [%]"), "T_total [s]"] == 100 * (ours - theirs) / theirs


def test_table_iii_flags_switched_off_muscles_and_bounds():
    ap = ActuatorParams()
    assert design_flag(ap, 1.0, 5.0) == "switched off"
    assert design_flag(ap, 5e3, 6.3e5) == "n at n_max"
    assert design_flag(ap, 1e5, 2.0) == "k at k_max"
    assert design_flag(ap, 5e3, 2.0) == ""
    assert design_flag(ActuatorParams(k_max=5e3, n_max=1e3), 5e3, 1e3) == "k at k_max, n at n_max"  # its own bounds
    flags = table_iii(SUMMARY)["design"]
    assert flags.loc[(1, "SOL")] == "switched off" and flags.loc[(1, "VAS")] == ""


def test_the_verification_marks_each_check_and_keeps_diagnostics_apart():
    checks = verification_table(SUMMARY)
    row = next(line for line in checks.splitlines() if line.startswith("| joint limits"))
    assert "| 0.001 |" in row and "✓\u00a00" in row and "✗\u00a0**fail** 0.003" in row
    assert "✗ **failed**" in checks.splitlines()[-1]
    assert "dynamics between points" not in checks
    diag = diagnostics_table(SUMMARY)
    assert "dynamics between points" in diag and "tolerance" not in diag.splitlines()[0].split("|")[2]
    assert all(len(line.split("|")[-2].strip()) > 40 for line in diag.splitlines()[2:]), "each says why"


def test_the_header_labels_quick_builds_and_hides_machine_paths():
    quick, full = defaults(quick=True), defaults()
    assert "Quick build" in page.header(quick) and "3 tasks, 10 segments" in page.header(quick)
    assert "Quick build" not in page.header(full)
    for params in (quick, full, {**full, "tasks": "/home/someone/my-tasks.json"}):
        text = page.header(params)
        assert params["results"] not in text and "/home/someone" not in text
    assert "my-tasks.json" in page.header({**full, "tasks": "/home/someone/my-tasks.json"})


def test_design_flags_read_a_result_against_its_own_bounds():
    import xarray as xr

    from legmodel.model.spec import RunSpec
    from legmodel.report.tables import design_flags

    def result(spec: RunSpec) -> xr.Dataset:
        ap = spec.config.params  # VAS at n_max, GAS at k_min (switched off)
        coords = {"actuator": ["VAS", "GAS"]}
        return xr.Dataset({"k": ("actuator", [5e3, ap.k_min]), "n": ("actuator", [ap.n_max, 1e3])}, coords,
                          attrs={"spec": spec.to_dict()})

    assert design_flags(result(RunSpec(2, "short"))) == {"VAS": "n at n_max", "GAS": "switched off"}
    looser = RunSpec(2, "short").override(["actuators.n_max=1e6"])
    ds = result(RunSpec(2, "short"))
    ds.attrs["spec"] = looser.to_dict()  # the same design read against a looser bound
    assert design_flags(ds)["VAS"] == ""


def test_the_stage_notes_explain_only_what_the_stage_table_holds():
    from types import SimpleNamespace

    from legmodel.report.tables import stage_notes

    def result(stages, **attrs):
        return SimpleNamespace(attrs={"stages": stages, **attrs})

    coarse = [{"stage": "fixed", "segments": 10}, {"stage": "codesign", "segments": 10},
              {"stage": "codesign", "segments": 50}]
    said = stage_notes({0: result(coarse[:1]), 2: result(coarse)})
    assert "searched in this build" in said and "config 0, has no design" in said
    assert "held" not in said and "rebuilt" not in said and "repair" not in said and "nothing is refined" not in said
    one_mesh = stage_notes({2: result(coarse[:2])})  # the quick build: no finer mesh, so nothing refined
    assert "the only one of this build: nothing is refined" in one_mesh and "finer meshes" not in one_mesh
    held = [{"stage": "codesign", "segments": 50, "held": ["GAS"], "held_gradient": 3e-7}]
    said = stage_notes({2: result(held, optimum_source="archive:abc"), 1: result(held, seeded_from="2")})
    assert "Config 2 was rebuilt from the search's archive" in said and "searched in this build" not in said
    assert "Config 1 was solved on the final mesh from config 2's result" in said
    assert "(here: GAS)" in said and "free: dual inf." in said
    said = stage_notes({2: result([{"stage": "codesign", "segments": 50, "held": ["GAS"], "held_gradient": None}])})
    assert "(here: GAS)" in said and "free: dual inf." not in said


def test_the_diagnostics_summary_says_what_holds_and_what_does_not():
    from legmodel.report.tables import diagnostics_summary

    def entry(passed, loop, fine):
        return {"verification": {"passed": passed, "resimulation": {"open_loop_within_1deg_s": loop},
                                 "energy_balance": {"fine_grid_relative_residual": fine}}}

    said = diagnostics_summary({0: entry(True, [0.5, 0.9], 1e-6), 2: entry(True, [0.4], 2e-3)})
    assert "configs 0, 2 every constraint holds" in said and "0.4 s at the shortest" in said
    assert "unverified" not in said and "fine grid the energy balance" not in said
    said = diagnostics_summary({0: entry(True, [0.5], 1e-6), 2: entry(False, [0.6], 0.97)})
    assert "config 0 every" in said and "Config 2 failed a check" in said and "off by up to 97 % of the energy" in said
