"""The import contract of docs: one direction of imports. homeo/ (the maths) never imports sim/
(the world), the command line included (it is `sim.cli`); sim/ never imports notebooks/; the
figure modules are leaves that only the experiment registry loads; no import cycle among the
modules of homeo/ and sim/. Read from the source (every import statement, also those inside
functions), not by importing.

An edge a → b is an import statement in a naming b: `import b`, `from b import name`, and for
`from p import b` both p and p.b. The packages Python initialises on the way to a module (p's
__init__ before p.b) are not edges: a package's __init__ importing its own modules points down
(and its `from p import b` names itself: no edge either)."""

import ast
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = "sim.cli"
# The figure modules: each one registered in sim.experiments.registry (which loads them by name).
LEAVES = {
    "sim.experiments.fig2",
    "sim.experiments.fig3",
    "sim.experiments.fig4",
    "sim.experiments.fig5_7",
    "sim.experiments.fig8",
    "sim.experiments.fig9",
    "sim.experiments.direction",
    "sim.experiments.exploration",
    "sim.experiments.guided",
    "sim.experiments.pretraining",
    "sim.experiments.story",
}
REGISTRY = {"sim.experiments.registry", "sim.experiments.reproduce", CLI}


def modules(room):
    """module name → source path of every module in `room` (homeo, sim)."""
    out = {}
    for path in sorted((ROOT / room).rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def imports(path, name):
    """Every module `path` (module `name`) imports, absolute, with the statement's line."""
    found = []
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            found.append((base, node.lineno))
            found += [(f"{base}.{a.name}", node.lineno) for a in node.names]
    return found


ALL = {**modules("homeo"), **modules("sim")}
GRAPH = {name: [(m, line) for m, line in imports(path, name) if m in ALL] for name, path in ALL.items()}


def where(name, line):
    return f"{ALL[name].relative_to(ROOT)}:{line}"


def test_homeo_never_imports_sim():
    bad = [
        f"{where(n, line)} imports {m}"
        for n, path in modules("homeo").items()
        for m, line in imports(path, n)
        if m == "sim" or m.startswith("sim.")
    ]
    assert bad == []


def test_the_command_line_lives_in_sim():
    """The one module that wires every room is in sim/, and the `homeo` console script runs it."""
    assert CLI in ALL and not (ROOT / "homeo" / "cli.py").exists()
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["scripts"]
    assert scripts == {"homeo": f"{CLI}:main"}


def test_sim_never_imports_the_notebooks():
    bad = [
        f"{where(n, line)} imports {m}"
        for n, path in modules("sim").items()
        for m, line in imports(path, n)
        if m.split(".")[0] == "notebooks"
    ]
    assert bad == []


def test_figure_modules_are_leaves():
    assert LEAVES <= set(ALL)
    bad = [
        f"{where(n, line)} imports the figure module {m}"
        for n, deps in GRAPH.items()
        if n not in REGISTRY
        for m, line in deps
        if m in LEAVES and m != n
    ]
    assert bad == []


def test_the_registry_names_every_figure_module():
    from sim.experiments.registry import EXPERIMENTS

    assert {e.module for e in EXPERIMENTS.values()} == LEAVES - {"sim.experiments.story"}


def test_the_sweep_machinery_imports_no_experiment():
    bad = [
        f"{where('sim.sweep', line)} imports {m}"
        for m, line in GRAPH["sim.sweep"]
        if m.startswith("sim.experiments")
    ]
    assert bad == []


def strongly_connected(graph):
    """The strongly connected components of `graph` ({node: [successor, …]}) with more than one
    node (Tarjan's algorithm, iterative), each a sorted list, the list sorted."""
    index, low, on_stack, stack, found = {}, {}, set(), [], []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, successors = work[-1]
            step = next(successors, None)
            if step is not None:
                if step not in index:
                    index[step] = low[step] = len(index)
                    stack.append(step)
                    on_stack.add(step)
                    work.append((step, iter(sorted(graph[step]))))
                elif step in on_stack:
                    low[node] = min(low[node], index[step])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return sorted(found)


def a_cycle(graph, component):
    """One cycle through the first module of `component`, as a list of modules (first = last)."""
    start, members = component[0], set(component)
    paths = {start: [start]}
    queue = [start]
    while queue:
        node = queue.pop(0)
        for m in sorted(graph[node]):
            if m == start:
                return paths[node] + [start]
            if m in members and m not in paths:
                paths[m] = paths[node] + [m]
                queue.append(m)
    raise AssertionError(f"no cycle through {start} in {component}")


def cycles(graph_with_lines, place=where):
    """Each import cycle of a {module: [(imported, line), …]} graph, as one line naming every
    statement on it (`place(module, line)`): 'a (a.py:3) → b (b.py:7) → a'."""
    graph = {n: sorted({m for m, _ in deps if m != n}) for n, deps in graph_with_lines.items()}
    out = []
    for component in strongly_connected(graph):
        loop = a_cycle(graph, component)
        steps = []
        for a, b in zip(loop, loop[1:]):
            line = min(line for m, line in graph_with_lines[a] if m == b)
            steps.append(f"{a} ({place(a, line)})")
        out.append(" → ".join(steps + [loop[0]]))
    return out


def test_no_import_cycle():
    """No module of homeo/ or sim/ reaches itself through imports (function-level ones count)."""
    found = cycles(GRAPH)
    assert found == [], "import cycles:\n" + "\n".join(found)


def test_the_cycle_check_finds_a_lazy_cycle_and_names_its_lines():
    """A planted graph: a → b at module level, b → a inside a function (line 9); c → d → e → c; f
    imports a and c but is on no cycle; g imports itself (a package naming itself: no cycle)."""
    planted = {
        "a": [("b", 1)],
        "b": [("a", 9)],
        "c": [("d", 4)],
        "d": [("e", 5), ("e", 2)],
        "e": [("c", 6)],
        "f": [("a", 2), ("c", 3)],
        "g": [("g", 1)],
    }
    found = cycles(planted, place=lambda name, line: f"{name}.py:{line}")
    assert found == ["a (a.py:1) → b (b.py:9) → a", "c (c.py:4) → d (d.py:2) → e (e.py:6) → c"]
