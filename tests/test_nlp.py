"""The piecewise-built derivatives against CasADi's own on the whole NLP, for every transcription."""

import casadi as ca
import numpy as np
import pytest

from legmodel.model.params import Method, ProblemSettings
from legmodel.model.tasks import short_tasks
from legmodel.ocp.problem import StageProblem


@pytest.mark.parametrize("stage", ["rigid", "fixed", "codesign"])
@pytest.mark.parametrize("formulation", ["separated", "compressed"])
@pytest.mark.parametrize("scheme", ["hermite-simpson", "trapezoidal"])
def test_derivatives_match_casadi_on_the_whole_nlp(stage, formulation, scheme):
    gamma = np.array([5670.0, 21570.0, 0.5 * 6.3e5, 8940.0]) if stage == "fixed" else None
    p = StageProblem(stage, 2, short_tasks(), settings=ProblemSettings(segments=2, T_max=9.0), gamma_fixed=gamma,
                     method=Method(formulation=formulation, scheme=scheme, midpoint_control="mixed"))
    nlp = p.nlp
    rng = np.random.default_rng(0)
    x = rng.uniform(0.1, 0.5, nlp.n_x)
    lam, par = rng.uniform(-1, 1, nlp.n_g), p.parameters(0.7)
    lagrangian = 0.9 * nlp.f + ca.dot(nlp.lam_g, nlp.g)
    h_ref = ca.Function("h", [nlp.x, nlp.p, nlp.lam_g], [ca.triu(ca.hessian(lagrangian, nlp.x)[0])])(x, par, lam)
    h = nlp.hess_lag(x, par, 0.9, lam)
    scale = max(1.0, float(np.abs(h_ref.full()).max()))
    np.testing.assert_allclose(np.array(h.full()), np.array(h_ref.full()), atol=1e-7 * scale)  # rounding only
    j_ref = ca.Function("j", [nlp.x, nlp.p], [ca.jacobian(nlp.g, nlp.x)])(x, par)
    j_ref = j_ref.full()
    np.testing.assert_allclose(nlp.jac_g(x, par)[1].full(), j_ref, rtol=1e-9, atol=1e-12 * np.abs(j_ref).max())
    g_ref = ca.Function("g", [nlp.x, nlp.p], [ca.gradient(nlp.f, nlp.x)])(x, par).full()
    np.testing.assert_allclose(nlp.grad_f(x, par)[1].full(), g_ref, rtol=1e-9, atol=1e-12 * np.abs(g_ref).max())
    assert h.sparsity().is_triu()
