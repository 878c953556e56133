"""The package's architecture, checked over its import graph: layers import only downwards, no
private name crosses a subpackage, tests use public names, and the size limits of the guide hold."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "legmodel"
TESTS = Path(__file__).resolve().parent

#: The layers, lowest first: a module may import from its own layer and the ones below it.
LAYERS = (("runtime",), ("model",), ("ocp",), ("results",), ("solve",), ("search",), ("studies", "course"),
          ("report",), ("book",), ("cli", "commands", "study_commands", "__main__", "__init__"))
RANK = {name: i for i, names in enumerate(LAYERS) for name in names}
#: The guide's limits (lines).
MAX_MODULE, MAX_FUNCTION, MAX_CLASS = 400, 80, 260


def _modules() -> dict[str, Path]:
    """Dotted name (``legmodel.ocp.problem``) -> file, every module of the package."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def _imports(name: str, source: str, package: bool = False) -> list[tuple[str, str | None, int]]:
    """(module imported, name imported from it or None, line) of every import in ``source`` (module
    ``name``), function-local ones included, relative ones resolved."""
    here = name if package else name.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(a.name, None, node.lineno) for a in node.names if a.name.startswith("legmodel")]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = here.split(".")[: len(here.split(".")) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            if base.startswith("legmodel"):
                out += [(base, a.name, node.lineno) for a in node.names]
    return out


def _layer(module: str) -> str:
    """The layer name of a dotted module: its subpackage, or the top-level module's own name."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _upward(name: str, source: str, modules: dict[str, Path], package: bool = False) -> list[str]:
    """The imports of module ``name`` that reach a higher layer (``from legmodel.ocp import ipopt``
    reaches ``legmodel.ocp.ipopt``; the version is everybody's)."""
    out = []
    for module, imported, line in _imports(name, source, package):
        target = f"{module}.{imported}" if imported is not None and f"{module}.{imported}" in modules else module
        if not (target == "legmodel" and imported == "__version__") and RANK[_layer(target)] > RANK[_layer(name)]:
            out.append(f"line {line} imports {target}")
    return out


def _leaks(name: str, source: str, package: bool = False) -> list[str]:
    """The imports of module ``name`` that take a private name from another subpackage."""
    out = []
    for module, imported, line in _imports(name, source, package):
        crosses = _layer(module) != _layer(name) or module == "legmodel"
        private = [p for p in module.split(".")[1:] + [imported or ""] if p.startswith("_") and not p.startswith("__")]
        if crosses and private:
            out.append(f"line {line} imports {module}.{imported}")
    return out


def test_every_module_is_in_a_layer():
    unknown = sorted({_layer(m) for m in _modules()} - set(RANK))
    assert not unknown, f"subpackages or top-level modules in no layer: {unknown}; add them to LAYERS"


def test_no_layer_imports_a_higher_one():
    modules = _modules()
    wrong = [f"{path.relative_to(PACKAGE.parent)}: {w}" for name, path in modules.items()
             for w in _upward(name, path.read_text(), modules, _is_package(path))]
    assert not wrong, "a lower layer imports a higher one:\n" + "\n".join(wrong)


def test_no_private_name_crosses_a_subpackage():
    wrong = [f"{path.relative_to(PACKAGE.parent)}: {w}" for name, path in _modules().items()
             for w in _leaks(name, path.read_text(), _is_package(path))]
    assert not wrong, "private names used across subpackages:\n" + "\n".join(wrong)


def _private_uses(tree: ast.AST) -> list[tuple[int, str]]:
    """Private names a test takes from the package: imported, read off a module it imported, or
    named in a string (a monkeypatch target)."""
    aliases, out = set(), []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("legmodel"):
            for a in node.names:
                if a.name.startswith("_") and not a.name.startswith("__"):
                    out.append((node.lineno, f"{node.module}.{a.name}"))
                aliases.add(a.asname or a.name)
        elif isinstance(node, ast.Import):
            aliases |= {a.asname or a.name.split(".")[0] for a in node.names if a.name.startswith("legmodel")}
        elif (isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value.startswith("legmodel.")
              and any(p.startswith("_") and not p.startswith("__") for p in node.value.split("."))):
            out.append((node.lineno, node.value))
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                and node.attr.startswith("_") and not node.attr.startswith("__")):
            out.append((node.lineno, f"{node.value.id}.{node.attr}"))
    return sorted(out)


def test_tests_use_public_names():
    wrong = [f"{p.name}:{line} {what}" for p in sorted(TESTS.glob("test_*.py")) if p.name != Path(__file__).name
             for line, what in _private_uses(ast.parse(p.read_text()))]
    assert not wrong, "tests reach private names:\n" + "\n".join(wrong)


def test_the_checks_catch_what_they_are_for():
    """Not vacuous: a made-up low module that imports upwards and privately is caught, and so is a
    test that reaches a private name three ways; a clean module passes."""
    modules = _modules()
    bad = "from ..book.build import defaults\nfrom legmodel.search import jobs\nfrom ..studies.holds import _mark\n"
    assert len(_upward("legmodel.ocp.fake", bad, modules)) == 3
    assert _leaks("legmodel.ocp.fake", bad) == ["line 3 imports legmodel.studies.holds._mark"]
    good = "from ..model.params import Weights\nfrom .layout import Guess\nfrom .. import __version__\n"
    assert _upward("legmodel.ocp.fake", good, modules) == [] == _leaks("legmodel.ocp.fake", good)
    leaky = ("import legmodel.search.driver as rep\nfrom legmodel.search.jobs import _fit_time\nrep._refine(1)\n"
             "m.setattr('legmodel.search.jobs._say', 1)\n")
    assert [line for line, _ in _private_uses(ast.parse(leaky))] == [2, 3, 4]


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_the_size_limits_hold(path):
    lines = path.read_text().count("\n")
    assert lines <= MAX_MODULE, f"{path.name}: {lines} lines (at most {MAX_MODULE})"
    for node in ast.walk(ast.parse(path.read_text())):
        size = (node.end_lineno or node.lineno) - node.lineno + 1 if hasattr(node, "lineno") else 0
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            assert size <= MAX_FUNCTION, f"{path.name}: function {node.name} has {size} lines (at most {MAX_FUNCTION})"
        elif isinstance(node, ast.ClassDef):
            assert size <= MAX_CLASS, f"{path.name}: class {node.name} has {size} lines (at most {MAX_CLASS})"
