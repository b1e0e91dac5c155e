"""The typed stub ``curvhist/_core.pyi`` matches the compiled extension: the same public names,
and for every function and method the same parameters (names, kinds, defaults), read from the
signatures PyO3 gives the compiled functions (``__text_signature__``)."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

import curvhist
from curvhist import _core

STUB = Path(curvhist.__file__).with_name("_core.pyi")


def _stub() -> ast.Module:
    return ast.parse(STUB.read_text())


def _public(names) -> set[str]:
    return {n for n in names if not n.startswith("_") or n == "__version__"}


def _stub_names(tree: ast.Module) -> set[str]:
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
    return _public(names)


def _stub_parameters(function: ast.FunctionDef, method: bool) -> list[tuple]:
    """(name, kind, default) per parameter; default is None, a literal, or EMPTY."""
    args = function.args
    positional = args.posonlyargs + args.args
    if method:
        positional = positional[1:]  # self / cls
    padded = [inspect.Parameter.empty] * (len(positional) - len(args.defaults)) + [
        ast.literal_eval(d) for d in args.defaults
    ]
    out = [(a.arg, inspect.Parameter.POSITIONAL_OR_KEYWORD, d) for a, d in zip(positional, padded)]
    out += [
        (
            a.arg,
            inspect.Parameter.KEYWORD_ONLY,
            inspect.Parameter.empty if d is None else ast.literal_eval(d),
        )
        for a, d in zip(args.kwonlyargs, args.kw_defaults)
    ]
    return out


def _runtime_parameters(obj) -> list[tuple]:
    parameters = inspect.signature(obj).parameters.values()
    kinds = {inspect.Parameter.POSITIONAL_ONLY: inspect.Parameter.POSITIONAL_OR_KEYWORD}
    return [(p.name, kinds.get(p.kind, p.kind), p.default) for p in parameters]


def _functions(tree: ast.Module) -> dict[str, ast.FunctionDef]:
    return {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}


def _classes(tree: ast.Module) -> dict[str, ast.ClassDef]:
    return {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}


def test_stub_names_match_the_module():
    assert _stub_names(_stub()) == _public(dir(_core))


@pytest.mark.parametrize("name", sorted(_functions(_stub())))
def test_function_parameters_match(name):
    stub = _stub_parameters(_functions(_stub())[name], method=False)
    assert _runtime_parameters(getattr(_core, name)) == stub


def test_core_mesh_methods_match():
    stub = _classes(_stub())["CoreMesh"]
    methods = {n.name: n for n in stub.body if isinstance(n, ast.FunctionDef)}
    runtime = _public(name for name in vars(_core.CoreMesh))
    assert set(_public(methods)) == runtime
    for name in runtime:
        compiled = getattr(_core.CoreMesh, name)  # unbound: its first parameter is self
        assert _runtime_parameters(compiled)[1:] == _stub_parameters(methods[name], True), name
    constructor = _stub_parameters(methods["__new__"], method=True)
    assert _runtime_parameters(_core.CoreMesh) == constructor


def test_stub_catches_a_difference():
    # The comparison itself can fail: a parameter renamed in the stub is noticed.
    stub = _functions(_stub())["kde"]
    renamed = ast.parse(ast.unparse(stub).replace("bandwidth", "width")).body[0]
    assert _runtime_parameters(_core.kde) != _stub_parameters(renamed, method=False)


def test_defaults_are_the_wrappers_defaults():
    # The Python wrappers take their defaults from the core: one source.
    defaults = _core.defaults()
    segment = inspect.signature(curvhist.segment).parameters
    for name, value in defaults["segmentation"].items():
        expected = tuple(value) if name == "range" else value
        assert segment[name].default == expected, name
    primitives = inspect.signature(curvhist.primitives).parameters
    for name in ("mode", "min_faces", "max_fit_points", "min_inlier_share", "model_f_critical"):
        assert primitives[name].default == defaults["primitives"][name], name
    histogram = inspect.signature(curvhist.histogram).parameters
    assert histogram["bins"].default == defaults["histogram"]["bins"] == 1001
    assert histogram["window"].default == defaults["analysis"]["window"]
    curvature = inspect.signature(curvhist.curvature).parameters
    assert curvature["rings"].default == defaults["curvature"]["rings"]
