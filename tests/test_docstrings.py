"""Docstrings of the public API: numpydoc ``Parameters`` match the signatures; ``pilots`` examples run.

Checked: every public function and class (and their public methods and properties) of each
``pilots`` module, and the parts of ``sim`` people script against (:data:`SIM_API`). A
function's ``Parameters`` section must name exactly the parameters of ``inspect.signature``
(``self``/``cls`` aside); a class documents its constructor in its own docstring (or its
``__init__``'s), dataclasses and named tuples may do so under ``Attributes``. The examples
(``>>>``) in ``pilots`` docstrings run as doctests.
"""

from __future__ import annotations

import doctest
import enum
import importlib
import inspect
import io
import pkgutil
import re
from collections.abc import Iterator
from types import ModuleType

import pytest

import pilots

# module -> the names in it that are public API (None: every public name the module defines)
SIM_API: dict[str, list[str] | None] = {
    "scenarios": None,
    "scenarios.schema": None,
    "aircraft": None,
    "sim.engine.spec": ["RunSpec"],
    "sim.engine.run": ["run", "RunResult", "RunRecorder", "Pacer", "InterruptedAfterRun", "RunStopped"],
    "sim.engine.metrics": ["RunMetrics", "PioMetrics", "HasSignals", "deviation"],
    "sim.engine.custom_pilot": None,
    "sim.logs.run_log": None,
    "sim.logs.recorder": None,
    "sim.sweep.runner": None,
    "sim.sweep.worker": None,
    "sim.sweep.config": None,
    "sim.sweep.summary": None,
    "sim.sweep.plots": None,
    "sim.sweep.grid": None,
    "sim.review.recording": None,
    "sim.review.sweep": None,
    "sim.realtime.devices": None,
    "sim.realtime.pilot": None,
    "sim.realtime.pacing": None,
    "sim.realtime.recorder": None,
    "sim.realtime.live": None,
    "sim.realtime.session": None,
    "sim.studies.compare": None,
    "sim.studies.demo": None,
    "sim.studies.linear": None,
    "sim.studies.hq": None,
    "sim.studies.identify": None,
    "sim.studies.convergence": None,
    "sim.studies.sweep_prediction": None,
    "sim.studies.paper": None,
    "sim.studies.paper.figures": None,
    "sim.studies.paper.tables": None,
    "sim.studies.paper.highorder": None,
    "sim.studies.paper.report": None,
}

PILOTS_MODULES = [
    "pilots",
    *sorted(
        m.name
        for m in pkgutil.walk_packages(pilots.__path__, "pilots.")
        if not m.name.rsplit(".", 1)[1].startswith("_")
    ),
]


def sections(doc: str | None) -> dict[str, list[str]]:
    """numpydoc sections of ``doc``: header -> its lines (a header is underlined with dashes)."""
    lines = inspect.cleandoc(doc or "").splitlines()
    heads = [
        i
        for i in range(len(lines) - 1)
        if lines[i].strip() and not lines[i][0].isspace() and re.fullmatch(r"-{3,}", lines[i + 1].strip())
    ]
    return {
        lines[i].strip(): lines[i + 2 : (heads[k + 1] if k + 1 < len(heads) else len(lines))]
        for k, i in enumerate(heads)
    }


def documented_names(doc: str | None, *headers: str) -> set[str]:
    """Names listed under the given sections: ``name : type``, ``a, b : type`` or ``name`` lines."""
    names: set[str] = set()
    for header in headers:
        for line in sections(doc).get(header, []):
            if line.strip() and not line[0].isspace():  # descriptions are indented
                names |= {n.strip().lstrip("*") for n in line.split(" : ")[0].split(",") if n.strip()}
    return names


def signature_names(func) -> list[str]:
    """Parameter names of ``func`` without ``self``/``cls`` (``[]`` if it has no signature)."""
    try:
        params = list(inspect.signature(func).parameters)
    except (TypeError, ValueError):
        return []
    return [p for p in params if p not in ("self", "cls")]


def check_params(where: str, func, doc: str | None, headers=("Parameters",)) -> Iterator[str]:
    """Offences of one callable: no docstring, parameters missing from or extra in ``headers``."""
    if not (doc or "").strip():
        yield f"{where}: no docstring"
        return
    wanted, have = set(signature_names(func)), documented_names(doc, *headers)
    if missing := sorted(wanted - have, key=signature_names(func).index):
        yield f"{where}: parameters not documented: {', '.join(missing)}"
    if extra := sorted(have - wanted):
        yield f"{where}: documented but not parameters: {', '.join(extra)}"


def constructor_params(cls: type) -> list[str]:
    """What a class's constructor takes, or ``[]`` when it is Python's own (exceptions, enums)."""
    if issubclass(cls, enum.Enum) or getattr(cls, "_is_protocol", False):
        return []
    owner = next((k for k in cls.__mro__ if "__init__" in vars(k) or "__new__" in vars(k)), object)
    return [] if owner.__module__ == "builtins" else signature_names(cls)


def check_class(where: str, cls: type) -> Iterator[str]:
    """The class docstring documents the constructor; each public method and property its own."""
    if not (cls.__doc__ or "").strip():
        yield f"{where}: no docstring"
    else:
        init = vars(cls).get("__init__")
        doc = "\n".join(d for d in (cls.__doc__, getattr(init, "__doc__", None)) if d)
        headers = (
            ("Parameters", "Attributes")
            if hasattr(cls, "__dataclass_fields__") or hasattr(cls, "_fields")
            else ("Parameters",)
        )
        wanted, have = constructor_params(cls), documented_names(doc, *headers)
        if missing := [p for p in wanted if p not in have]:
            yield f"{where}: constructor parameters not documented: {', '.join(missing)}"
    for name, attr in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(attr, property):
            if not (attr.__doc__ or "").strip():
                yield f"{where}.{name}: property without a docstring"
            continue
        func = attr.__func__ if isinstance(attr, (staticmethod, classmethod)) else attr
        if inspect.isfunction(func) and func.__qualname__ == f"{cls.__qualname__}.{name}":  # not an alias
            yield from check_params(f"{where}.{name}", getattr(cls, name), func.__doc__)


def public_objects(module: ModuleType, names: list[str] | None) -> Iterator[tuple[str, object]]:
    """(name, object) of the public functions and classes ``module`` defines (or the ``names``)."""
    if names is not None:
        for name in names:
            yield name, getattr(module, name, None)
        return
    for name, obj in vars(module).items():
        if name.startswith("_") or not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        if obj.__module__ == module.__name__:  # defined here, not imported
            yield name, obj


def offences(module_name: str, names: list[str] | None = None) -> list[str]:
    module = importlib.import_module(module_name)
    found: list[str] = []
    for name, obj in public_objects(module, names):
        where = f"{module_name}.{name}"
        if obj is None:
            found.append(f"{where}: not found")
        elif inspect.isclass(obj):
            found += check_class(where, obj)
        else:
            found += check_params(where, obj, obj.__doc__)
    return found


@pytest.mark.parametrize("module_name", PILOTS_MODULES)
def test_pilots_public_api_documents_its_parameters(module_name):
    found = offences(module_name)
    assert not found, f"{len(found)} docstring offences:\n" + "\n".join(found)


@pytest.mark.parametrize("module_name", list(SIM_API))
def test_sim_user_facing_api_documents_its_parameters(module_name):
    found = offences(module_name, SIM_API[module_name])
    assert not found, f"{len(found)} docstring offences:\n" + "\n".join(found)


def test_the_checker_sees_missing_extra_and_undocumented():
    def documented(a, b, *args, c=1, **kwargs):
        """Do it.

        Parameters
        ----------
        a, b : float
            Two numbers,
            over two lines: not a parameter.
        *args : float
        c : int, optional
        **kwargs
            Passed on.

        Returns
        -------
        float
        """

    def sloppy(a, b, c):
        """Do it.

        Parameters
        ----------
        a : float
        d : float
        """

    class Spec:
        """A spec.

        Parameters
        ----------
        x : float
        """

        def __init__(self, x, y):
            pass

        def method(self):
            pass

    assert list(check_params("documented", documented, documented.__doc__)) == []
    assert list(check_params("sloppy", sloppy, sloppy.__doc__)) == [
        "sloppy: parameters not documented: b, c",
        "sloppy: documented but not parameters: d",
    ]
    assert list(check_class("Spec", Spec)) == [
        "Spec: constructor parameters not documented: y",
        "Spec.method: no docstring",
    ]
    assert constructor_params(ValueError) == [] and constructor_params(Spec) == ["x", "y"]


# -- the examples in pilots docstrings ---------------------------------------------------------
def _doctests(module_name: str) -> list[doctest.DocTest]:
    module = importlib.import_module(module_name)
    return [t for t in doctest.DocTestFinder(exclude_empty=True).find(module, module_name) if t.examples]


@pytest.mark.parametrize("module_name", PILOTS_MODULES)
def test_pilots_docstring_examples_run(module_name):
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    report = io.StringIO()
    for test in _doctests(module_name):
        runner.run(test, out=report.write)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, report.getvalue()


def test_pilots_docstrings_have_examples():
    counts = {name: sum(len(t.examples) for t in _doctests(name)) for name in PILOTS_MODULES}
    assert sum(counts.values()) >= 10, counts  # the examples above are not vacuous
