"""The runtime documentation: what ``help()`` and ``__doc__`` show for the public API.

Every public class, method, property and function of ``safeplan`` (and of its public library
modules and the application modules) carries a NumPy-style docstring: at least a sentence,
no placeholder, and for a callable with parameters a "Parameters" section naming each of
them. The native classes' docstrings (the ``///`` comments of crates/safeplan-py) are the
same text as ``_core.pyi``'s, and their signatures are visible to ``inspect``. The library
modules never import the application (``safeplan.app``), and no two modules import each
other in a cycle.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import pathlib
import re

import pytest

import safeplan as sp
from safeplan import _core

PACKAGE = pathlib.Path(sp.__file__).parent
STUB = PACKAGE / "_core.pyi"

#: Public modules whose ``__all__`` is documented besides ``safeplan`` itself.
MODULES = [
    "safeplan",
    "safeplan.controller",
    "safeplan.estimator",
    "safeplan.simulation",
    "safeplan.residuals",
    "safeplan.plotting",
    "safeplan.exceptions",
    "safeplan.app.cli",
    "safeplan.app.scenario",
    "safeplan.app.episodes",
    "safeplan.app.report",
    "safeplan.app.demo",
]

#: Library modules (top of the package): they must not import ``safeplan.app``.
LIBRARY = ["controller", "estimator", "simulation", "residuals", "plotting", "exceptions"]

PLACEHOLDERS = re.compile(r"see the stub|\bTODO\b|\bFIXME\b|\bTBD\b|\bXXX\b", re.IGNORECASE)


def _public_api():
    """``(qualified name, object)`` for every public class, method, property and function."""
    seen: dict[int, str] = {}
    items = []
    for modname in MODULES:
        module = importlib.import_module(modname)
        names = getattr(module, "__all__", None)
        assert names is not None, f"{modname} has no __all__"
        for name in names:
            if name.startswith("_"):
                continue
            obj = getattr(module, name)
            if not (inspect.isclass(obj) or callable(obj)) or id(obj) in seen:
                continue
            seen[id(obj)] = f"{modname}.{name}"
            items.append((f"{modname}.{name}", obj))
            if inspect.isclass(obj) and not issubclass(obj, BaseException):
                for member, value in vars(obj).items():
                    if member.startswith("_"):
                        continue
                    if isinstance(value, (staticmethod, classmethod)):
                        value = value.__func__
                    if isinstance(value, property) or callable(value) or inspect.isdatadescriptor(
                        value
                    ):
                        items.append((f"{modname}.{name}.{member}", value))
    return items


API = _public_api()


def _named_parameters(obj) -> list[str]:
    """The parameters a caller names (not ``self``, ``cls``, ``*args`` or ``**kwargs``)."""
    if isinstance(obj, property) or inspect.isdatadescriptor(obj) and not callable(obj):
        return []
    if inspect.isclass(obj) and issubclass(obj, BaseException):
        return []
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        if inspect.isclass(obj) and obj.__module__ == "safeplan._core":
            with pytest.raises(TypeError, match="cannot create"):
                obj()  # a native class without a constructor: made by the library only
            return []
        pytest.fail(f"{obj!r} has no signature that inspect can read")
    names = []
    for i, p in enumerate(sig.parameters.values()):
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        if i == 0 and p.name in ("self", "cls") and not inspect.isclass(obj):
            continue
        names.append(p.name)
    return names


def _section(doc: str, title: str) -> str | None:
    """The body of a NumPy docstring section, or None."""
    pattern = rf"^{title}\n-{{{len(title)}}}\n(.*?)(?=^\S[^\n]*\n-{{3,}}\n|\Z)"
    m = re.search(pattern, doc, re.S | re.M)
    return m.group(1) if m else None


def _documented_names(section: str) -> set[str]:
    """Parameter names of a section: the unindented ``a, b : type`` (or bare ``a``) lines."""
    names = set()
    for line in section.splitlines():
        if not line or line[0].isspace():
            continue
        head = line.split(" : ", 1)[0]
        names.update(n.strip().lstrip("*") for n in head.split(","))
    return names


@pytest.mark.parametrize(("name", "obj"), API, ids=[n for n, _ in API])
def test_public_docstring_is_complete(name, obj):
    doc = inspect.getdoc(obj)
    assert doc, f"{name} has no docstring"
    assert not PLACEHOLDERS.search(doc), f"{name}: placeholder docstring: {doc[:80]!r}"
    summary = doc.split("\n\n", 1)[0]
    assert len(summary.split()) >= 3 and len(summary) >= 15, (
        f"{name}: the summary is shorter than a sentence: {summary!r}"
    )
    params = _named_parameters(obj)
    if not params:
        return
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj):
        section = _section(doc, "Attributes") or _section(doc, "Parameters")
    else:
        section = _section(doc, "Parameters")
    assert section is not None, f"{name} takes {params} but its docstring has no Parameters section"
    missing = set(params) - _documented_names(section)
    assert not missing, f"{name}: parameters not documented: {sorted(missing)}"


def _stub_docstrings() -> dict[str, str]:
    tree = ast.parse(STUB.read_text(encoding="utf-8"))
    docs: dict[str, str] = {}

    def visit(body, prefix):
        for node in body:
            if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
                qual = prefix + node.name
                doc = ast.get_docstring(node)
                if doc and qual not in docs:  # the first overload carries the text
                    docs[qual] = doc
                if isinstance(node, ast.ClassDef):
                    visit(node.body, qual + ".")

    visit(tree.body, "")
    return docs


STUB_DOCS = _stub_docstrings()
#: Operator slots, whose docstrings Python fixes ("Return self==value."); the stub documents them.
SLOTS = ("__eq__", "__call__", "__hash__")
NATIVE = [q for q in STUB_DOCS if not q.startswith("_Planner") and not q.endswith(SLOTS)]


@pytest.mark.parametrize("qual", NATIVE)
def test_native_docstring_equals_the_stub(qual):
    obj = _core
    for part in qual.split("."):
        obj = getattr(obj, part)
    assert inspect.cleandoc(obj.__doc__ or "") == STUB_DOCS[qual], (
        f"_core.{qual}: the native docstring (crates/safeplan-py) differs from _core.pyi"
    )


def test_every_native_public_item_is_in_the_stub():
    missing = []
    for name in _core.__all__:
        if name.startswith("__"):
            continue
        obj = getattr(_core, name)
        if name not in STUB_DOCS:
            missing.append(name)
        if inspect.isclass(obj):
            for member in vars(obj):
                if not member.startswith("_") and f"{name}.{member}" not in STUB_DOCS:
                    missing.append(f"{name}.{member}")
    assert not missing, f"native items without a docstring in _core.pyi: {missing}"


def test_module_docstring_of_the_native_module_equals_the_stub():
    stub = ast.get_docstring(ast.parse(STUB.read_text(encoding="utf-8")))
    assert inspect.cleandoc(_core.__doc__ or "") == stub


def test_help_shows_signatures_and_options():
    assert str(inspect.signature(sp.Planner.solve)) == (
        "(self, /, max_samples=None, time_limit_secs=None, callback=None, progress=False, "
        "until=None)"
    )
    assert "disturbance_bound=None" in str(inspect.signature(sp.Planner))
    assert "**options" in str(inspect.signature(sp.Planner))
    doc = sp.Planner.__doc__
    for option in ("scheme", "nearest_candidates", "theta", "rebuild_growth", "max_sweeps"):
        assert re.search(rf"^\s+{option} : ", doc, re.M), f"option {option} not in help(Planner)"
    text = pydoc_text(sp.Planner)
    assert "time_limit_secs : float, optional" in text
    assert "see the stub" not in text


def pydoc_text(obj) -> str:
    import pydoc

    return pydoc.plaintext.document(obj)


# --- layering ---------------------------------------------------------------------------------


def _imports(path: pathlib.Path, package: str) -> set[str]:
    """Modules of safeplan imported by a file (absolute names), at any depth of the file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.startswith("safeplan"):
                found.add(mod)
                found.update(f"{mod}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("safeplan"))
    return found


def _module_files() -> dict[str, pathlib.Path]:
    files = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        files[".".join(parts)] = path
    return files


def test_the_library_does_not_import_the_app():
    files = _module_files()
    for name in LIBRARY:
        mod = f"safeplan.{name}"
        bad = sorted(m for m in _imports(files[mod], "safeplan") if m.startswith("safeplan.app"))
        assert not bad, f"{mod} imports the application: {bad}"


def test_no_import_cycles():
    files = _module_files()
    graph = {}
    for mod, path in files.items():
        package = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
        graph[mod] = {m for m in _imports(path, package) if m in files and m != mod}
    # The package __init__ files re-export their modules; a cycle through them is not a
    # cycle between modules.
    inits = {m for m, p in files.items() if p.name == "__init__.py"}
    state: dict[str, int] = {}

    def visit(node, stack):
        state[node] = 1
        for nxt in sorted(graph[node] - inits):
            if state.get(nxt) == 1:
                pytest.fail(f"import cycle: {' -> '.join(stack[stack.index(nxt):] + [nxt])}")
            if nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = 2

    for mod in sorted(set(graph) - inits):
        if mod not in state:
            visit(mod, [mod])


# --- the design document ----------------------------------------------------------------------

REPO = pathlib.Path(__file__).resolve().parent.parent


def test_nothing_cites_a_design_file_outside_the_repository():
    assert (REPO / "docs" / "design.md").is_file()
    outside = "DESIGN" + ".md"
    hits = []
    for folder in ("python", "crates", "tests", "benches", "docs", "scripts"):
        for path in (REPO / folder).rglob("*"):
            if path.suffix in (".py", ".pyi", ".rs", ".md", ".toml", ".sh") and path.is_file():
                if outside in path.read_text(encoding="utf-8", errors="replace"):
                    hits.append(str(path.relative_to(REPO)))
    for name in ("README.md", "BENCHMARKS.md", "pyproject.toml"):
        if outside in (REPO / name).read_text(encoding="utf-8"):
            hits.append(name)
    assert not hits, f"files citing {outside}: {hits}"


def test_cli_help_points_at_the_scenario_format(capsys):
    from safeplan.app.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(["run", "--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert "help(safeplan.app.scenario)" in text
    assert "DESIGN" not in text
