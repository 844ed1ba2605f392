"""The package documents itself: every module has a docstring, the public API of
``aw.__init__`` resolves, and every docstring example runs (doctest)."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import aw

MODULES = sorted(m.name for m in pkgutil.walk_packages(aw.__path__, prefix="aw.")
                 if m.name != "aw.__main__")


@pytest.mark.parametrize("name", MODULES)
def test_module_docstring_and_examples(name):
    mod = importlib.import_module(name)
    assert mod.__doc__ and mod.__doc__.strip(), f"{name} has no docstring"
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0


def test_curated_api_resolves():
    for name in aw.__all__:
        obj = getattr(aw, name)
        assert obj.__doc__, f"aw.{name} has no docstring"
    with pytest.raises(AttributeError):
        aw.no_such_name  # noqa: B018


def _numpydoc_gaps(fn, where: str) -> list[str]:
    """What a public function's docstring lacks: a Parameters section when it takes
    arguments, a Returns (or Yields) section unless it returns ``None`` or is a property."""
    import ast

    doc = ast.get_docstring(fn) or ""
    args = [a.arg for a in fn.args.posonlyargs + fn.args.args + fn.args.kwonlyargs
            if a.arg not in ("self", "cls")]
    args += [a.arg for a in (fn.args.vararg, fn.args.kwarg) if a is not None]
    returns_none = isinstance(fn.returns, ast.Constant) and fn.returns.value is None
    prop = any(getattr(d, "id", getattr(d, "attr", None)) in ("property", "cached_property")
               for d in fn.decorator_list)
    gaps = []
    if not doc:
        gaps.append("no docstring")
    elif args and "Parameters" not in doc:
        gaps.append("no Parameters section")
    if doc and not (returns_none or prop) and "Returns" not in doc and "Yields" not in doc:
        gaps.append("no Returns section")
    return [f"{where}:{fn.lineno} {fn.name}: {g}" for g in gaps]


def test_public_functions_of_the_lower_layers_have_numpydoc():
    """Every public function and method of core/, iqc/, sim/ and cli/ (``__all__`` where a
    module has one) documents its parameters and what it returns."""
    import ast
    from pathlib import Path

    root = Path(aw.__file__).parent
    gaps: list[str] = []
    for sub in ("core", "iqc", "sim", "cli"):
        for path in sorted((root / sub).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            public = None
            for node in tree.body:
                if isinstance(node, ast.Assign) and any(
                        getattr(t, "id", None) == "__all__" for t in node.targets):
                    public = set(ast.literal_eval(node.value))
            for node in tree.body:
                if not isinstance(node, ast.FunctionDef | ast.ClassDef) or \
                        node.name.startswith("_") or (public is not None and
                                                      node.name not in public):
                    continue
                where = str(path.relative_to(root))
                if isinstance(node, ast.FunctionDef):
                    gaps += _numpydoc_gaps(node, where)
                    continue
                for item in node.body:
                    if isinstance(item, ast.FunctionDef) and not item.name.startswith("_"):
                        gaps += _numpydoc_gaps(item, f"{where}:{node.name}")
    assert not gaps, "\n".join(gaps)
