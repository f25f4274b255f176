"""The import structure of ``ocp/``: no circle, and no import from a lower layer to a higher one.

Every ``import`` and ``from … import`` of every module counts, at module level or inside a
function.  The layers (lowest first) are documented in docs/architecture.md; a new module gets
a line in ``LAYERS``.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "ocp"

# The layers, lowest first: each is a package of ``ocp/`` (or one of its few top-level modules),
# read from the folders; a module's layer is its top-level package.  docs/architecture.md says
# what each owns.  A new package must be placed here (test_every_module_has_a_layer).
LAYERS = ["errors", "core", "arms", "elements", "spec", "model", "results", "methods", "distribution", "pipeline", "outputs",
          "cli", "__main__", ""]  # "": ocp/__init__.py, the public names
# the two methods share the task and import nothing of each other
SIBLINGS = [("methods.book", "methods.collocation")]


def _modules() -> dict[str, Path]:
    out = {}
    for f in ROOT.rglob("*.py"):
        parts = list(f.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    for f in ROOT.glob("*.so"):  # compiled extensions: leaves
        out[f.name.split(".")[0]] = f
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Modules of ``ocp`` that ``name`` imports (relative to ``ocp``)."""
    if path.suffix != ".py":
        return set()
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if name else []
    deps = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            deps |= {a.name.removeprefix("ocp.") for a in node.names if a.name.startswith("ocp.")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here if is_pkg else here[:-1]
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            elif node.module and (node.module == "ocp" or node.module.startswith("ocp.")):
                target = node.module.removeprefix("ocp").removeprefix(".")
            else:
                continue
            for a in node.names:
                cand = f"{target}.{a.name}" if target else a.name
                deps.add(cand if cand in MODULES else target)
    deps.discard(name)
    deps.discard("")
    return deps


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _layer(name: str) -> int | None:
    top = name.split(".")[0] if name else ""
    if top == "_pinbridge":  # the compiled bridge: a leaf that ocp.arms.bridge wraps
        top = "arms"
    return LAYERS.index(top) if top in LAYERS else None


def _label(i: int) -> str:
    return LAYERS[i] or "ocp"


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_reader_sees_real_imports():
    """The import reader itself: known edges of the code base are found (else every test below is vacuous)."""
    assert "model.task" in GRAPH["methods.book.formulation"]
    assert "model.system" in GRAPH["model.task"] and "model.elastic" in GRAPH["model.system"]
    assert {"results.acceptance", "methods"} <= GRAPH["pipeline"]
    assert {"results.columns", "model.task"} <= GRAPH["results.acceptance"]
    assert _upward({"errors": {"cli"}, "cli": {"errors"}}) == ["errors (errors) imports cli (cli)"]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_every_module_has_a_layer():
    missing = sorted(m for m in MODULES if _layer(m) is None)
    assert not missing, f"modules outside the packages of tests/test_layers.py LAYERS: {missing}"


def test_no_import_circle():
    cycles = _cycles(GRAPH)
    assert not cycles, f"import circles: {cycles}"


def _upward(graph):
    bad = []
    for m, deps in sorted(graph.items()):
        lm = _layer(m)
        for d in sorted(deps):
            ld = _layer(d)
            if lm is not None and ld is not None and ld > lm:
                bad.append(f"{m} ({_label(lm)}) imports {d} ({_label(ld)})")
    return bad


def test_no_import_from_a_lower_layer_to_a_higher_one():
    bad = _upward(GRAPH)
    assert not bad, "upward imports: " + "; ".join(bad)


@pytest.mark.parametrize("a,b", SIBLINGS)
def test_the_methods_import_nothing_of_each_other(a, b):
    def inside(m, pkg):
        return m == pkg or m.startswith(pkg + ".")

    bad = [(m, d) for m, deps in GRAPH.items() for d in deps
           if (inside(m, a) and inside(d, b)) or (inside(m, b) and inside(d, a))]
    assert not bad, f"the methods import each other: {bad}"


def test_the_layout_shows_the_layers():
    """ocp/ is its packages and a handful of top-level modules; every module stays short."""
    top = sorted(f.name for f in ROOT.glob("*.py"))
    assert len(top) <= 6, f"modules directly in ocp/ (move them into the package of their layer): {top}"
    assert {p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").exists()} <= set(LAYERS)
    long = sorted(f"{f.relative_to(ROOT)} ({n} lines)" for f in ROOT.rglob("*.py")
                  if (n := len(f.read_text().splitlines())) > 400)
    assert not long, f"modules over 400 lines (split them by idea): {long}"


def test_the_tests_mirror_the_packages():
    """tests/<package>/ holds the tests of ocp/<package>/; the package-wide ones sit in tests/."""
    tests = Path(__file__).resolve().parent
    folders = {p.relative_to(tests).as_posix() for p in tests.rglob("*") if p.is_dir() and p.name != "__pycache__"
               and any(p.glob("test_*.py"))}
    assert {"core", "spec", "model", "methods/book", "methods/collocation", "outputs", "cli"} <= folders
    assert all((ROOT / f / "__init__.py").is_file() for f in folders), sorted(f for f in folders
                                                                            if not (ROOT / f / "__init__.py").is_file())
