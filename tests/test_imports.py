"""The import contract of docs: homeo/ (the maths) never imports sim/ (the world) except the command
line entry; sim/ never imports notebooks/; the figure modules are leaves that only the experiment
registry loads; no import circle among the experiments. Read from the source (every import
statement, also those inside functions), not by importing."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = "homeo.cli"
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


def test_homeo_never_imports_sim_except_the_command_line():
    bad = [
        f"{where(n, line)} imports {m}"
        for n, path in modules("homeo").items()
        if n != CLI
        for m, line in imports(path, n)
        if m == "sim" or m.startswith("sim.")
    ]
    assert bad == []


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


def test_no_import_circle_among_the_experiments():
    """Depth-first search for a cycle through sim.experiments (lazy imports count)."""
    experiments = {n for n in ALL if n.startswith("sim.experiments")}

    def cycle_from(start):
        stack = [(start, [start])]
        while stack:
            node, path = stack.pop()
            for m, _ in GRAPH[node]:
                if m == start:
                    return path + [m]
                if m in experiments and m not in path:
                    stack.append((m, path + [m]))
        return None

    cycles = [c for n in sorted(experiments) if (c := cycle_from(n))]
    assert cycles == []


def test_the_sweep_machinery_imports_no_experiment():
    bad = [
        f"{where('sim.sweep', line)} imports {m}"
        for m, line in GRAPH["sim.sweep"]
        if m.startswith("sim.experiments")
    ]
    assert bad == []
