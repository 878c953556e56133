import numpy as np
import pytest

import legmodel as lm
from legmodel.model.leg import get_leg
from legmodel.model.simulate import passive_leg

P = lm.LegParams()
G0 = P.g


def random_poses(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(P.q_min, P.q_max, size=(n, 3))


def test_mass_matrix_symmetric_positive_definite():
    for q in random_poses(200):
        m = lm.mass_matrix(q)
        assert m.shape == (3, 3)
        np.testing.assert_allclose(m, m.T, atol=1e-12)
        assert np.linalg.eigvalsh(m).min() > 1e-4


def test_mass_matrix_upright_by_hand():
    # upright: every body on the vertical line, so M11 = sum m d^2 + sum J
    d = [0.25, 0.75, 1.125, 1.25]
    m = [1.0, 2.0, 2.0, 10.0]
    m11 = sum(mi * di**2 for mi, di in zip(m, d, strict=True)) + P.J1 + P.J2 + P.J3
    assert lm.mass_matrix([0, 0, 0])[0, 0] == pytest.approx(m11)


def test_gravity_is_minus_gradient_of_potential():
    leg = get_leg()
    h = 1e-6
    for q in random_poses(20, seed=1):
        grad = np.array([
            (float(leg.potential(q + h * e)) - float(leg.potential(q - h * e))) / (2 * h)
            for e in np.eye(3)
        ])
        np.testing.assert_allclose(lm.gravity_torque(q), -grad, rtol=1e-6, atol=1e-6)


def test_gravity_zero_upright():
    np.testing.assert_allclose(lm.gravity_torque([0, 0, 0]), 0.0, atol=1e-12)


def test_gravity_straight_leg_tilted_by_hand():
    # a straight leg tilted back by a: G_i = g sin(a) * sum over the bodies above joint i of m d
    a = 0.2
    expected = G0 * np.sin(a) * np.array([
        1.0 * 0.25 + 2.0 * 0.75 + 2.0 * 1.125 + 10.0 * 1.25,
        2.0 * 0.25 + 2.0 * 0.625 + 10.0 * 0.75,
        2.0 * 0.125 + 10.0 * 0.25,
    ])
    np.testing.assert_allclose(lm.gravity_torque([a, 0, 0]), expected, rtol=1e-12)


def test_gravity_horizontal_thigh_and_trunk_by_hand():
    # shank upright, thigh and trunk horizontal pointing backwards: arms are plain distances
    g2 = G0 * (2.0 * 0.25 + 2.0 * 0.625 + 10.0 * 0.75)
    g3 = G0 * (2.0 * 0.125 + 10.0 * 0.25)
    np.testing.assert_allclose(lm.gravity_torque([0, np.pi / 2, 0]), [g2, g2, g3], rtol=1e-12)


def test_com_upright_and_foot_included():
    m = [1.0, 2.0, 2.0, 10.0]
    y = [0.25, 0.75, 1.125, 1.25]
    x_foot = 0.15
    c = lm.com([0, 0, 0])
    assert c[0] == pytest.approx(0.5 * x_foot / 15.5)
    assert c[1] == pytest.approx(sum(a * b for a, b in zip(m, y, strict=True)) / 15.5)


def test_complete_model_conserves_energy_without_friction():
    params = lm.LegParams(d_joint=0.0)
    leg = get_leg(params)
    traj = passive_leg([-0.1, 0.3, -0.2], [0.5, -0.2, 0.3], 2.0, "complete", params)
    assert traj.success
    energy = np.array([float(leg.kinetic(s, v)) + float(leg.potential(s))
                       for s, v in zip(traj.s, traj.v, strict=True)])
    scale = max(abs(energy[0]), np.ptp([float(leg.kinetic(s, v)) for s, v in zip(traj.s, traj.v, strict=True)]))
    assert np.max(np.abs(energy - energy[0])) / scale < 1e-6


def test_paper_model_is_not_energy_conserving():
    params = lm.LegParams(d_joint=0.0)
    leg = get_leg(params)
    traj = passive_leg([-0.1, 0.3, -0.2], [0.5, -0.2, 0.3], 2.0, "paper", params)
    energy = np.array([float(leg.kinetic(s, v)) + float(leg.potential(s))
                       for s, v in zip(traj.s, traj.v, strict=True)])
    assert np.max(np.abs(energy - energy[0])) / abs(energy[0]) > 1e-4


def test_models_differ_only_by_velocity_squared_terms():
    leg = get_leg()
    paper, complete = leg.dynamics("paper"), leg.dynamics("complete")
    rng = np.random.default_rng(3)
    for q in random_poses(10, seed=4):
        tau = rng.normal(size=3) * 10
        np.testing.assert_allclose(np.array(paper(q, np.zeros(3), tau)),
                                   np.array(complete(q, np.zeros(3), tau)), atol=1e-12)
        qd = rng.normal(size=3)
        diff = np.array(paper(q, qd, tau) - complete(q, qd, tau)).ravel()
        coriolis = np.array(leg.coriolis(q, qd)).ravel()
        np.testing.assert_allclose(diff, np.linalg.solve(lm.mass_matrix(q), coriolis), atol=1e-10)
        # the difference is quadratic in velocity
        diff2 = np.array(paper(q, 2 * qd, tau) - complete(q, 2 * qd, tau)).ravel()
        np.testing.assert_allclose(diff2, 4 * diff, rtol=1e-9, atol=1e-12)
        assert np.linalg.norm(diff) > 0


def test_bad_pose_shape():
    with pytest.raises(ValueError, match="three joint angles"):
        lm.mass_matrix([0, 0])
