"""The task family of issue 36: our reconstruction, the calibrated sequence and ankle-led are
members; the ankle lead moves the squats' ankles alone; bad parameters are one line."""

import numpy as np
import pytest

from legmodel.model.task_family import GAS_LEAD, KNOWN, TaskFamily, lead_of, limit_excess, member, poses, squats
from legmodel.model.tasks import TaskError, load_tasks


@pytest.mark.parametrize("name", sorted(KNOWN))
def test_the_packaged_sequences_are_members(name):
    got, want = member(KNOWN[name]), load_tasks(name)
    assert np.array_equal(np.asarray(got.waypoints), np.asarray(want.waypoints))
    assert got.reading == want.reading


@pytest.mark.parametrize("knee", [0.3, 1.0, 1.7])
def test_a_squat_stretches_gas_exactly_when_its_ankle_leads_by_more_than_gas_lead(knee):
    from legmodel.model.actuators import elongation, muscle

    gas = muscle("GAS").r
    for lead, stretched in ((GAS_LEAD * 0.98, False), (GAS_LEAD * 1.02, True)):
        assert (elongation(0.0, (-lead * knee, knee, 0.0), gas) > 0) is stretched  # eq. (5), hip free
    assert lead_of(load_tasks("paper")) < GAS_LEAD < lead_of(load_tasks("ankle-led"))


def test_the_ankle_lead_moves_the_squats_ankles_and_nothing_else():
    base = np.asarray(load_tasks("paper").waypoints)
    moved = np.asarray(member(TaskFamily("paper", depth=1.0, ankle_lead=0.6)).waypoints)
    sq = squats(base)
    assert sq.sum() == 8 and not sq[-1]  # the lean (task 7) and upright are not squats
    assert np.array_equal(moved[:, 1], base[:, 1]) and np.array_equal(moved[~sq], base[~sq])
    assert lead_of(member(TaskFamily("paper", ankle_lead=0.6))) == pytest.approx(0.6, abs=1e-5)
    ratios = -moved[sq, 0] / moved[sq, 1] / (-base[sq, 0] / base[sq, 1])
    assert np.allclose(ratios, ratios[0], atol=1e-4)  # each pose keeps its share of the lead


def test_a_member_past_a_joint_limit_is_a_task_error_and_its_excess_is_measured():
    with pytest.raises(TaskError, match="waypoint 5: theta1 = -1.208 rad is outside the joint limits"):
        member(TaskFamily("paper", ankle_lead=0.7))  # the deepest squat's ankle past -1.047 rad
    assert limit_excess(poses(TaskFamily("paper", ankle_lead=0.7))) == pytest.approx(1.208 - 1.0472, abs=1e-3)
    assert limit_excess(poses(TaskFamily("paper"))) == 0.0


@pytest.mark.parametrize(("field", "value", "message"), [
    ("base", "alt", "base 'alt'; choose one of paper, ankle-led"),
    ("path_cost", "mean", "path_cost 'mean'; choose one of integral, sum"),
    ("depth", -1.0, "depth = -1.0: must be a number > 0"),
    ("w_time", float("nan"), "w_time = nan: must be a number > 0"),
])
def test_bad_parameters_are_one_line_naming_the_field(field, value, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        TaskFamily(**{field: value})
