"""The house's layers: model → solvers → simulate → analysis/studies/report → cli,
the dashboard on top; no import cycle, not even one hidden inside a function; no
module over `MAX_LINES` lines.

Every import statement of the library and the dashboard counts, wherever it stands
(at the top, inside a function, under ``if TYPE_CHECKING``), relative imports
resolved: a cycle that an import inside a function hides still ties the two
modules together (neither can be understood, tested or moved alone).
"""

from __future__ import annotations

import ast
import pathlib

import pytest

from installed import PACKAGES, ROOT, _module_of, from_module

#: the longest module the library or the dashboard may have
MAX_LINES = 800

#: lowest first: a module imports only from its own layer or the ones before it.
#: ``name.*`` is the package ``name`` and everything in it; a plain name is that
#: module alone. A module in none of them fails `test_every_module_has_a_layer`.
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    # the model: spring laws, the two-spring system, its ranges, what a run returns
    ("model", ("flangedyn.springs", "flangedyn.system", "flangedyn.limits",
               "flangedyn.result", "flangedyn.palette")),
    # the ways of solving (and scipy's, the independent reference the tests use)
    ("solvers", ("flangedyn.solvers.*", "flangedyn.reference")),
    # the one entry function
    ("simulate", ("flangedyn.simulate",)),
    # what a run starts from: parameters by name, the article's cases
    ("inputs", ("flangedyn.params", "flangedyn.presets")),
    # what is read off runs, and the studies made of many
    ("analysis", ("flangedyn.dynamics.*", "flangedyn.analysis", "flangedyn.sweep",
                  "flangedyn.studies.*", "flangedyn.fit", "flangedyn.flange",
                  "flangedyn.measured", "flangedyn.compare", "flangedyn.record",
                  "flangedyn.identify", "flangedyn.identify_report",
                  "flangedyn.identify_start", "flangedyn.executor",
                  "flangedyn.bifurcation")),
    # the article's claims judged, its figures, the report; a run drawn as a film
    ("report", ("flangedyn.report.*", "flangedyn.reproduce", "flangedyn.animate")),
    # the public API's re-exports and the command line
    ("interface", ("flangedyn", "flangedyn.cli", "flangedyn.identify_cli", "flangedyn.outfiles",
                   "flangedyn.__main__")),
    # the dashboard
    ("app", ("flangedyn_app.*",)),
]


def _layer_of(module: str) -> int | None:
    """Index in `LAYERS` of ``module`` (the most specific name that covers it)."""
    best, best_len = None, -1
    for i, (_, names) in enumerate(LAYERS):
        for name in names:
            base = name.removesuffix(".*")
            if module == base or (name.endswith(".*") and module.startswith(base + ".")):
                if len(base) > best_len:
                    best, best_len = i, len(base)
    return best


def _sources() -> dict[str, pathlib.Path]:
    """module name -> source file, for every module of the library and the dashboard."""
    return {_module_of(p): p for folder in PACKAGES.values()
            for p in sorted(folder.rglob("*.py"))}


def import_graph(sources: dict[str, pathlib.Path]) -> dict[str, dict[str, int]]:
    """module -> {module of ours it imports: line of the first such import}.

    ``from package import name`` is an import of the sub-module ``package.name``
    when there is one, else of ``package`` itself."""
    graph: dict[str, dict[str, int]] = {}
    for module, path in sources.items():
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        edges: dict[str, int] = {}
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                name = from_module(node, package)
                for a in node.names:
                    sub = f"{name}.{a.name}"
                    targets.append(sub if sub in sources else name)
            for t in targets:
                # `import a.b.c` imports a.b.c; keep the longest prefix that is ours
                while t and t not in sources:
                    t = t.rpartition(".")[0]
                if t and t != module:
                    edges.setdefault(t, node.lineno)
        graph[module] = edges
    return graph


def tangles(graph: dict[str, dict[str, int]]) -> list[set[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative):
    the sets of modules that import each other, directly or not."""
    index, low, on_stack, stack, sccs = {}, {}, set(), [], []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    scc = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        scc.append(w)
                        if w == v:
                            break
                    if len(scc) > 1:
                        sccs.append(set(scc))
    return sccs


def find_cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """One cycle (a → b → … → a) per tangle (`tangles`), in a stable order: the
    shortest one through the tangle's first module."""
    cycles = []
    for scc in tangles(graph):
        start = min(scc)
        # the shortest way back to ``start`` inside the component (breadth first)
        prev, frontier, found = {start: None}, [start], None
        while frontier and found is None:
            nxt = []
            for v in frontier:
                for w in sorted(graph[v]):
                    if w == start:
                        found = v
                        break
                    if w in scc and w not in prev:
                        prev[w] = v
                        nxt.append(w)
                if found is not None:
                    break
            frontier = nxt
        path = [start]
        v = found
        while v != start:
            path.insert(1, v)
            v = prev[v]
        cycles.append(path + [start])
    return sorted(cycles)


def _describe(cycle: list[str], graph) -> str:
    return " → ".join(f"{a} (line {graph[a][b]})" for a, b in zip(cycle, cycle[1:])) + \
        f" → {cycle[-1]}"


SOURCES = _sources()
GRAPH = import_graph(SOURCES)


def test_every_module_has_a_layer():
    missing = sorted(m for m in SOURCES if _layer_of(m) is None)
    assert missing == [], f"add these modules to LAYERS in {__file__}: {missing}"


def test_no_import_cycle():
    found = [f"{_describe(c, GRAPH)}\n  (all of {sorted(t)} import each other)"
             for c, t in zip(find_cycles(GRAPH), sorted(tangles(GRAPH), key=min))]
    assert found == [], "import cycles (imports inside functions count):\n" + "\n".join(
        found)


def test_no_module_imports_from_a_higher_layer():
    wrong = []
    for module, edges in sorted(GRAPH.items()):
        mine = _layer_of(module)
        for target, line in sorted(edges.items()):
            theirs = _layer_of(target)
            if mine is not None and theirs is not None and theirs > mine:
                wrong.append(f"{SOURCES[module].relative_to(ROOT)}:"
                             f"{line}: {module} ({LAYERS[mine][0]}) imports {target} "
                             f"({LAYERS[theirs][0]})")
    assert wrong == [], "imports from a higher layer:\n" + "\n".join(wrong)


def test_no_module_is_too_long():
    long = {m: n for m, p in SOURCES.items()
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert long == {}, f"modules over {MAX_LINES} lines (split them by job): {long}"


# ---- the checks themselves can fail ---------------------------------------------------

def test_a_cycle_through_an_import_inside_a_function_is_found(tmp_path):
    graph = import_graph_of(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/a.py": "from .b import f\n",
        "pkg/b.py": "def f():\n    from . import a\n",
        "pkg/c.py": "from pkg import a\n",
    })
    assert find_cycles(graph) == [["pkg.a", "pkg.b", "pkg.a"]]


@pytest.mark.parametrize("source, target", [
    ("from .sub import base\n", "pkg.sub.base"),        # a module of a sub-package
    ("from .sub import thing\n", "pkg.sub"),            # a name of the package
    ("from ..pkg.sub import base\n", "pkg.sub.base"),   # two levels up and back
    ("import pkg.sub.base\n", "pkg.sub.base"),
    ("import pkg.sub.base.nothing\n", "pkg.sub.base"),  # (an attribute, not a module)
])
def test_imports_resolve_to_our_modules(tmp_path, source, target):
    graph = import_graph_of(tmp_path, {"pkg/__init__.py": "", "pkg/sub/__init__.py": "",
                             "pkg/sub/base.py": "", "pkg/a.py": source})
    assert graph["pkg.a"] == {target: 1}


def import_graph_of(tmp_path, files: dict[str, str]) -> dict[str, dict[str, int]]:
    """`import_graph` of a made-up tree (relative path -> source) written under tmp_path."""
    sources = {}
    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        parts = pathlib.PurePosixPath(rel).with_suffix("").parts
        sources[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return import_graph(sources)
