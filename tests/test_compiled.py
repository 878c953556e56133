"""Compiled derivatives: the virtual machine's numbers bit for bit, compiled once, and a plain fallback."""

import casadi as ca
import numpy as np
import pytest

from legmodel.model.params import Method, ProblemSettings
from legmodel.model.tasks import short_tasks
from legmodel.ocp import compiled
from legmodel.ocp.problem import StageProblem


def _function(name: str = "f") -> ca.Function:
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    out = ca.vertcat(ca.sin(x[0]) * ca.exp(p[0] * x[1]) / (1 + x[2] ** 2), ca.sqrt(ca.fabs(x[0] * p[1]) + 0.1) - x[1],
                     ca.fmax(x[2], p[0]) * ca.cos(x[0] + x[1] * x[2]) + x[0] * x[1] * x[2] * p[1])
    return ca.Function(name, [x, p], [out])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LEGMODEL_COMPILED", str(tmp_path))
    compiled.reset()
    yield tmp_path
    compiled.reset()


def test_compiled_equals_the_virtual_machine_bit_for_bit(cache):
    f = _function()
    (g,) = compiled.compile_all([f])
    assert g.class_name() == "External"
    rng = np.random.default_rng(1)
    for _ in range(20):
        x, p = rng.normal(size=3) * 3, rng.normal(size=2)
        assert np.array_equal(f(x, p).full(), g(x, p).full())


def test_a_library_is_compiled_once(cache, monkeypatch):
    compiled.compile_all([_function()])
    libs = sorted(cache.glob("*.so"))
    assert len(libs) == 1 and not list(cache.glob("*.c"))

    def no_compiler(*args, **kwargs):
        raise AssertionError("compiled again")

    monkeypatch.setattr(compiled, "_start", no_compiler)
    (g,) = compiled.compile_all([_function()])
    assert g.class_name() == "External" and sorted(cache.glob("*.so")) == libs


def test_off_gives_the_functions_back(cache, monkeypatch):
    monkeypatch.setenv("LEGMODEL_COMPILED", "off")
    f = _function()
    assert compiled.compile_all([f])[0] is f and not compiled.enabled()


@pytest.mark.parametrize("cc", ["false", "no-such-compiler-here"])
def test_a_failing_or_missing_compiler_warns_once_and_evaluates_as_before(cache, monkeypatch, cc):
    monkeypatch.setenv("CC", cc)
    monkeypatch.setattr(compiled, "_compiler", lambda: None if cc.startswith("no-") else "false")
    f = _function()
    with pytest.warns(RuntimeWarning, match="virtual machine"):
        assert compiled.compile_all([f])[0] is f
    assert not compiled.enabled() and not list(cache.glob("*.so*")) and not list(cache.glob("*.c"))
    assert compiled.compile_all([f])[0] is f  # not tried again


def test_a_library_that_does_not_load_is_built_again(cache):
    compiled.compile_all([_function()])
    [lib] = cache.glob("*.so")
    lib.write_bytes(b"not a library")  # truncated, or built on another machine
    (g,) = compiled.compile_all([_function()])
    assert g.class_name() == "External" and lib.stat().st_size > 100 and compiled.enabled()


@pytest.mark.slow
@pytest.mark.parametrize(("stage", "formulation"), [("codesign", "separated"), ("fixed", "compressed"),
                                                   ("rigid", "separated")])
def test_the_nlp_compiled_or_not_gives_the_same_derivatives(cache, monkeypatch, stage, formulation):
    gamma = np.array([5670.0, 21570.0, 3.15e5, 8940.0]) if stage == "fixed" else None

    def build():
        return StageProblem(stage, 2, short_tasks(), settings=ProblemSettings(segments=2, T_max=9.0),
                            gamma_fixed=gamma, method=Method(formulation=formulation)).nlp

    fast = build()
    monkeypatch.setenv("LEGMODEL_COMPILED", "off")
    plain = build()
    rng = np.random.default_rng(0)
    x, lam = rng.uniform(0.1, 0.5, fast.n_x), rng.uniform(-1, 1, fast.n_g)
    par = np.concatenate([[0.7], rng.uniform(0.5, 2, fast.n_p - 1)])
    assert np.array_equal(fast.hess_lag(x, par, 0.9, lam).full(), plain.hess_lag(x, par, 0.9, lam).full())
    for name in ("jac_g", "grad_f"):
        a, b = getattr(fast, name)(x, par), getattr(plain, name)(x, par)
        assert all(np.array_equal(u.full(), v.full()) for u, v in zip(a, b, strict=True))
