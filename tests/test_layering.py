"""The package's import graph, read from the source of src/bopask (every `import`, also those inside
functions and under TYPE_CHECKING): no module imports a layer above its own, and no modules import each
other in a cycle, across packages or inside one (sim/ had two until issue 16 split it).

Layers, bottom up: io/geometry → perception/world/render → grasp/plan/relations → qa/answers/export/score
→ viz/sim → commands (predict, the model runs, sits with score).
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
from scipy.sparse import coo_array
from scipy.sparse.csgraph import connected_components

SRC = Path(__file__).resolve().parent.parent / "src"

LAYERS = [
    {"bopask", "config", "errors", "geometry", "io", "scale", "progress"},
    {"perception", "world", "render", "scene", "synth"},
    {"grasp", "plan", "relations"},
    {"qa", "answers", "export", "score", "predict"},
    {"viz", "sim"},
    {"commands", "app", "cli", "__main__"},
]
LAYER_OF = {area: i for i, areas in enumerate(LAYERS) for area in areas}

def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Module → the modules it imports (the module itself, or its package when a name is not a module)."""
    modules = {module_name(p): p for p in (SRC / "bopask").rglob("*.py")}

    def resolve(name: str) -> str:
        while name not in modules:
            name = name.rpartition(".")[0]
        return name

    g: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and node.level:
                raise AssertionError(f"{path}: relative import; write bopask.… in full")
            if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "bopask":
                targets = [resolve(f"{node.module}.{a.name}") for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [resolve(a.name) for a in node.names if a.name.split(".")[0] == "bopask"]
            else:
                continue
            g[name].update(t for t in targets if t != name)
    return g


def strong_components(g: dict[str, set[str]]) -> list[set[str]]:
    """The strongly connected components of graph `g` (a module in a cycle shares one with the others)."""
    names = sorted(g)
    index = {n: i for i, n in enumerate(names)}
    edges = [(index[a], index[b]) for a, bs in g.items() for b in bs]
    rows, cols = (np.array(x, dtype=np.int64) for x in zip(*edges, strict=True)) if edges else ([], [])
    adjacency = coo_array((np.ones(len(edges)), (rows, cols)), shape=(len(names), len(names)))
    _, label = connected_components(adjacency, directed=True, connection="strong")
    return [{n for n, lab in zip(names, label, strict=True) if lab == k} for k in sorted(set(label))]


def area(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def test_every_area_has_a_layer() -> None:
    missing = sorted({area(m) for m in import_graph()} - set(LAYER_OF))
    assert not missing, f"add {missing} to LAYERS"


def test_no_upward_import() -> None:
    up = [(a, b) for a, bs in import_graph().items() for b in bs if LAYER_OF[area(b)] > LAYER_OF[area(a)]]
    assert not up, "imports of a higher layer:\n" + "\n".join(f"{a} → {b}" for a, b in sorted(up))


def test_no_import_cycle() -> None:
    cycles = [sorted(c) for c in strong_components(import_graph()) if len(c) > 1]
    assert not cycles, f"import cycles: {cycles}"


def test_sim_imports_bopask_at_module_top() -> None:
    """sim/'s modules import one another (and the rest of bopask) at the top only: an import inside a
    function is how its two former cycles were hidden."""
    inner = []
    for path in sorted((SRC / "bopask" / "sim").glob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        for fn in (n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                names = ([node.module or ""] if isinstance(node, ast.ImportFrom)
                         else [a.name for a in node.names] if isinstance(node, ast.Import) else [])
                inner += [f"{path.name}:{node.lineno} {n}" for n in names if n.split(".")[0] == "bopask"]
    assert not inner, "imports inside functions: " + ", ".join(inner)


def test_the_walk_sees_imports_inside_functions() -> None:
    """viz/report imports the scorer inside a function: the graph holds that edge."""
    g = import_graph()
    assert any(area(b) == "score" for b in g["bopask.viz.report"])
    assert "bopask.app" in g["bopask.cli"]


def test_components_of_a_known_graph() -> None:
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert sorted(map(sorted, strong_components(g))) == [["a", "b", "c"], ["d"], ["e"]]


def test_a_cycle_inside_one_package_is_found() -> None:
    """Two sim modules importing each other (as sim.scene and sim.arm did, one of the imports inside a
    function) are one component, though they share a package and a layer."""
    g = {"bopask.sim.scene": {"bopask.sim.arm", "bopask.sim.config"}, "bopask.sim.arm": {"bopask.sim.scene"},
         "bopask.sim.config": set()}
    assert [sorted(c) for c in strong_components(g) if len(c) > 1] == [["bopask.sim.arm", "bopask.sim.scene"]]
