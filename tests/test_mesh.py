import numpy as np

from legmodel.model.params import ProblemSettings
from legmodel.model.tasks import short_tasks
from legmodel.ocp.mesh import resample
from legmodel.ocp.problem import StageProblem
from legmodel.solve.stages import rigid_guess


def test_resample_keeps_waypoints_and_refines_consistently():
    coarse = StageProblem("rigid", 0, short_tasks(), settings=ProblemSettings(segments=4, T_max=9.0))
    g = rigid_guess(coarse)
    fine = resample(coarse, g, 12)
    assert fine.S.shape == (3, 3 * 12 + 1)
    np.testing.assert_allclose(fine.S[:, ::12], g.S[:, ::4], atol=1e-12)  # task ends stay put
    np.testing.assert_allclose(fine.T, g.T)
    back = resample(StageProblem("rigid", 0, short_tasks(), settings=ProblemSettings(segments=12, T_max=9.0)),
                    fine, 4)
    np.testing.assert_allclose(back.S, g.S, atol=1e-12)  # coarse knots are fine knots
