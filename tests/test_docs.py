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
