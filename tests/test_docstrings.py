"""Docstrings that cannot drift: every public parameter documented, every example run.

The parameter check follows python-control's docstring test: for every public function and
class of every public module of ``hapfid`` (the names in its ``__all__`` defined there), each
parameter of the signature must appear in the numpydoc ``Parameters`` (or ``Other
Parameters``) section, and every name listed there must be a parameter. A class documents its
constructor's parameters in its own docstring (``Parameters``, or ``Attributes`` for a
dataclass's fields); its public methods are checked like functions. A method that overrides a
base-class method with the same parameters inherits that method's documentation of them (as
``inspect.getdoc`` inherits a missing docstring), so one definition documents an interface;
an override of another library's method (a PyYAML loader hook) is that library's to document.
See docs/decisions/0028-every-public-parameter-documented.md.
"""

from __future__ import annotations

import dataclasses
import doctest
import importlib
import inspect
import re
from collections.abc import Callable, Iterator

import pytest
from conftest import ROOT
from package_modules import public_modules

SECTION_RULE = re.compile(r"-{3,}")


def sections(doc: str | None) -> dict[str, list[str]]:
    """Split a numpydoc docstring into its sections (title -> lines)."""
    lines = inspect.cleandoc(doc or "").splitlines()
    out: dict[str, list[str]] = {}
    current = None
    i = 0
    while i < len(lines):
        line = lines[i]
        underlined = i + 1 < len(lines) and SECTION_RULE.fullmatch(lines[i + 1].strip() or "x")
        if line.strip() and not line[0].isspace() and underlined:
            current = line.strip()
            out[current] = []
            i += 2
            continue
        if current is not None:
            out[current].append(line)
        i += 1
    return out


def documented_names(doc: str | None, titles: tuple[str, ...]) -> set[str]:
    """The parameter names a docstring lists (``a, b : float`` lists two; ``**kw`` is kw)."""
    found: set[str] = set()
    parts = sections(doc)
    for title in titles:
        for line in parts.get(title, []):
            if line and not line[0].isspace():
                head = line.split(" : ", 1)[0].strip().rstrip(":")
                found.update(p.strip().lstrip("*") for p in head.split(",") if p.strip())
    return found


def signature_names(func: Callable, bound: bool) -> list[str]:
    params = list(inspect.signature(func).parameters.values())
    if bound and params:
        params = params[1:]
    return [p.name for p in params if not p.name.startswith("_")]


def inherited_names(cls: type, name: str, params: list[str]) -> set[str]:
    """Parameters documented by the overridden method of the nearest base class."""
    for base in cls.__mro__[1:]:
        member = base.__dict__.get(name)
        if member is None:
            continue
        func = getattr(member, "__func__", member)
        if not inspect.isfunction(func):
            return set()
        bound = not isinstance(member, staticmethod)
        if signature_names(func, bound) != params:
            return set()
        return documented_names(func.__doc__, ("Parameters", "Other Parameters")) | (
            inherited_names(base, name, params)
        )
    return set()


def public_callables() -> Iterator[tuple[str, object, list[str], set[str], bool]]:
    """(qualified name, object, signature parameters, documented parameters, is a class)."""
    for modname in public_modules():
        module = importlib.import_module(modname)
        for name in getattr(module, "__all__", []):
            obj = getattr(module, name)
            if getattr(obj, "__module__", None) != modname:
                continue  # re-exported: checked where it is defined
            qual = f"{modname}.{name}"
            if inspect.isfunction(obj):
                doc = documented_names(obj.__doc__, ("Parameters", "Other Parameters"))
                yield qual, obj, signature_names(obj, False), doc, False
            elif inspect.isclass(obj) and not issubclass(obj, BaseException):
                yield from _class_members(qual, obj)


def foreign_hook(cls: type, name: str) -> bool:
    """Whether ``name`` overrides a method of a base class from outside hapfid (a library's
    hook, such as a PyYAML loader's ``construct_mapping``, documented by that library)."""
    return any(name in base.__dict__ and base.__module__ != cls.__module__
               and not base.__module__.startswith("hapfid") for base in cls.__mro__[1:])


def _class_members(qual: str, cls: type) -> Iterator[tuple[str, object, list[str], set[str], bool]]:
    own_init = "__init__" in cls.__dict__ or dataclasses.is_dataclass(cls)
    params = signature_names(cls.__init__, True) if own_init else []
    titles = ("Parameters", "Other Parameters", "Attributes")
    yield qual, cls, params, documented_names(cls.__doc__, titles), True
    for name, member in cls.__dict__.items():
        if name.startswith("_"):
            continue
        func = getattr(member, "__func__", member)
        if not inspect.isfunction(func) or foreign_hook(cls, name):
            continue  # properties, constants; hooks of another library's class
        names = signature_names(func, not isinstance(member, staticmethod))
        doc = documented_names(func.__doc__, ("Parameters", "Other Parameters"))
        yield f"{qual}.{name}", func, names, doc | inherited_names(cls, name, names), False


def undocumented() -> dict[str, tuple[list[str], list[str]]]:
    """Qualified name -> (parameters not documented, documented names that are no parameter)."""
    problems = {}
    for qual, _, params, doc, is_class in public_callables():
        missing = [p for p in params if p not in doc]
        stale = [] if is_class else sorted(d for d in doc if d not in params)
        if missing or stale:
            problems[qual] = (missing, stale)
    return problems


def test_every_public_parameter_is_documented_and_no_documented_one_is_gone():
    problems = undocumented()
    lines = [
        f"{qual}: undocumented {missing}" + (f", documented but not a parameter {stale}"
                                             if stale else "")
        for qual, (missing, stale) in sorted(problems.items())
    ]
    assert not problems, (
        f"{len(problems)} public callables need their numpydoc Parameters (or, for a dataclass,"
        " Attributes) section completed (docs/decisions/0028):\n" + "\n".join(lines)
    )


def test_the_check_sees_a_missing_a_stale_and_an_inherited_parameter():
    def documented(a: int, b: int) -> None:
        """Do.

        Parameters
        ----------
        a, b : int
            Two.
        gone : int
            Removed long ago.
        """

    class Base:
        def run(self, x: int) -> None:
            """Run.

            Parameters
            ----------
            x : int
                One.
            """

    class Child(Base):
        def run(self, x: int) -> None:
            """Run faster."""

    assert documented_names(documented.__doc__, ("Parameters",)) == {"a", "b", "gone"}
    assert signature_names(documented, False) == ["a", "b"]
    assert inherited_names(Child, "run", ["x"]) == {"x"}
    assert inherited_names(Child, "run", ["y"]) == set()
    assert not foreign_hook(Child, "run")

    class Loader(dict):
        def update(self, other) -> None:  # a dict method: dict documents it
            """Update."""

    assert foreign_hook(Loader, "update")


def test_public_callables_are_found():
    names = {qual for qual, *_ in public_callables()}
    assert "hapfid.characterize.mbk.fit_mbk" in names
    assert "hapfid.scene.Scene.with_values" in names
    assert len(names) > 150


def doctest_modules() -> list[str]:
    found = []
    finder = doctest.DocTestFinder()
    for modname in public_modules():
        module = importlib.import_module(modname)
        if any(t.examples for t in finder.find(module, modname)):
            found.append(modname)
    return found


@pytest.mark.dispatch
@pytest.mark.parametrize("modname", doctest_modules())
def test_examples_in_docstrings_run(modname, tmp_path, monkeypatch):
    # Examples use repository-relative paths (config/scenes/..., examples/...) and may write
    # files: they run in a scratch directory that links to the repository's inputs.
    for name in ("config", "examples", "data"):
        if (ROOT / name).exists():
            (tmp_path / name).symlink_to(ROOT / name)
    monkeypatch.chdir(tmp_path)
    module = importlib.import_module(modname)
    flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    result = doctest.testmod(module, optionflags=flags, verbose=False, report=False)
    assert result.failed == 0, f"{modname}: {result.failed} of {result.attempted} examples failed"


def test_some_examples_exist_and_run():
    assert len(doctest_modules()) >= 3
