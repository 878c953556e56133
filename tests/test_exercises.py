"""The answers the chapters' exercises state, checked against computations that do not use them."""

import numpy as np
import pytest

from legmodel.model.leg import get_leg, gravity_torque
from legmodel.model.params import LegParams


def test_holding_torques_are_the_moments_of_the_masses_above_each_joint():
    """Modelling, exercise 1: -G(q) equals the statics by hand."""
    p, q = LegParams(), np.array([-0.3, 0.7, -0.6])
    leg = get_leg(p)
    joints, centres = np.array(leg.points(q)), np.array(leg.centres(q))
    masses = [p.m1, p.m2, p.m3]
    by_hand = [sum(masses[i] * p.g * (centres[0, i] - joints[0, j]) for i in range(j, 3))
               + p.m4 * p.g * (joints[0, 3] - joints[0, j]) for j in range(3)]
    assert -gravity_torque(q, p) == pytest.approx(by_hand, rel=1e-9, abs=1e-12)
    assert int(np.argmax(np.abs(by_hand))) == 1  # exercise 2: the knee carries the most


def test_the_papers_reductions_read_from_table_iv():
    """Results, exercise 1: the paper's ~80 % average and ~90 % best (config 2) from its own Table IV."""
    from legmodel.model.paper import TABLE_IV

    e = TABLE_IV["E_total"]
    saving = {c: 100 * (1 - e[c] / e[0]) for c in (1, 2, 3, 4)}
    assert max(saving, key=saving.get) == 2 and saving[2] == pytest.approx(89.5, abs=0.1)
    assert np.mean(list(saving.values())) == pytest.approx(78.4, abs=1.0)
