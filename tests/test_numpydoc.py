"""Every public function and method of the layers ``core``, ``iqc``, ``sim`` and ``cli`` has a
numpydoc docstring: a ``Parameters`` section when it takes arguments and a ``Returns`` (or
``Yields``) section when it returns something.

Public means named in its module's ``__all__`` (and defined there), with the public methods
and properties of a public class defined on that class. The rule is read from the signature:
arguments besides ``self``/``cls``, and a return annotation other than ``None``.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

LAYERS = ("aw.core", "aw.iqc", "aw.sim", "aw.cli")
SECTION = re.compile(r"^\s*(Parameters|Returns|Yields|Raises|Examples|Attributes|Notes)\s*\n"
                     r"\s*-{3,}\s*$", re.M)


def _modules() -> list[str]:
    out = []
    for layer in LAYERS:
        pkg = importlib.import_module(layer)
        out.append(layer)
        out += [m.name for m in pkgutil.walk_packages(pkg.__path__, layer + ".")]
    return sorted(out)


def _public(module: str):
    mod = importlib.import_module(module)
    for name in getattr(mod, "__all__", ()):
        obj = getattr(mod, name, None)
        if getattr(obj, "__module__", None) != module:
            continue
        if inspect.isfunction(obj):
            yield f"{module}.{name}", obj
        elif inspect.isclass(obj):
            for key, member in vars(obj).items():
                if key.startswith("_"):
                    continue
                fn = member.fget if isinstance(member, property) else member
                if isinstance(fn, staticmethod | classmethod):
                    fn = fn.__func__
                if inspect.isfunction(fn):
                    yield f"{module}.{name}.{key}", fn


def missing(fn) -> list[str]:
    """The numpydoc sections ``fn``'s signature asks for and its docstring lacks."""
    doc = inspect.getdoc(fn) or ""
    found = set(SECTION.findall(doc))
    sig = inspect.signature(fn)
    args = [p for p in sig.parameters.values() if p.name not in ("self", "cls")]
    need = []
    if args and "Parameters" not in found:
        need.append("Parameters")
    ret = sig.return_annotation
    returns = ret is not inspect.Signature.empty and ret not in (None, "None")
    if returns and not found & {"Returns", "Yields"}:
        need.append("Returns")
    return need


def test_the_rule_reads_a_docstring():
    def good(x: int) -> int:
        """Twice.

        Parameters
        ----------
        x : int

        Returns
        -------
        int
        """
        return 2 * x

    def bad(x: int) -> int:
        """Twice."""
        return 2 * x

    assert missing(good) == [] and missing(bad) == ["Parameters", "Returns"]


@pytest.mark.parametrize("module", _modules())
def test_public_functions_have_numpydoc_sections(module):
    bad = {name: need for name, fn in _public(module) if (need := missing(fn))}
    assert not bad, bad
