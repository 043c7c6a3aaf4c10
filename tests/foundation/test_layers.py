"""The house plan: every package of lfd sits in a layer and imports only its own layer or lower
ones, and the package import graph has no cycle. Computed from the source (ast), nothing is imported.

A unit is a package (``lfd.analysis``, every module under it) or a top-level module (``lfd.config``);
imports inside functions count like those at the top.
"""

import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "lfd"

# bottom to top (docs/concepts.md, "Map of the code", shows the same table)
LAYERS: dict[int, tuple[str, ...]] = {
    1: (
        "lfd.types",
        "lfd.errors",
        "lfd.safe_io",
        "lfd.config_code",
        "lfd.geometry",
        "lfd.artefacts",
        "lfd.artefact_codec",
        "lfd.plotting",
        "lfd.sandbox",
        "lfd.rundir",
        "lfd.run_lock",
        "lfd.owned_folder",
        "lfd.limits",
        "lfd.validation",
        "lfd.plugin_checks",
        "lfd.plugin_deadline",
        "lfd.progress",
        "lfd.summary_table",
        "lfd.summary_keys",
    ),
    2: ("lfd.registry", "lfd.kinds", "lfd.config", "lfd.stage", "lfd.pipeline"),
    3: ("lfd.world",),
    4: (
        "lfd.mocap",
        "lfd.stats",
        "lfd.kinematics",
        "lfd.placement",
        "lfd.control",
        "lfd.sim",
        "lfd.synth",
        "lfd.calibration",
        "lfd.analysis",
    ),
    5: ("lfd.stages",),
    # the root package re-exports the Python API (lfd.compose, ...) on first use: it is the API's facade
    6: (
        "lfd",
        "lfd.api",
        "lfd.app",
        "lfd.multirun_report",
        "lfd.exit_guard",
        "lfd.composition",
        "lfd.argv",
        "lfd.cli_help",
        "lfd.__main__",
        "lfd.viz",
        "lfd.export",
        "lfd.studies",
        "lfd.testing",
    ),
}

UNIT_OF = {name: layer for layer, names in LAYERS.items() for name in names}


def modules() -> dict[str, Path]:
    out = {}
    for f in sorted(PKG.rglob("*.py")):
        parts = list(f.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = f
    return out


def unit(mod: str) -> str:
    """The package a module belongs to (``lfd.analysis.haptics`` -> ``lfd.analysis``), or the top-level
    module itself (``lfd.config``, the root ``lfd``)."""
    return ".".join(mod.split(".")[:2])


def imports(mod: str, path: Path, known: set[str]) -> set[str]:
    """Every lfd module ``mod`` imports, at the top or inside functions."""
    tree = ast.parse(path.read_text(), str(path))
    pkg = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "lfd"}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                head = pkg.split(".")[: len(pkg.split(".")) - (node.level - 1)]
                base = ".".join(head + ([base] if base else []))
            if base.split(".")[0] != "lfd":
                continue
            for a in node.names:  # ``from lfd.x import y``: the module lfd.x.y where y is one
                out.add(f"{base}.{a.name}" if f"{base}.{a.name}" in known else base)
    return out


def graph():
    mods = modules()
    edges: dict[tuple[str, str], list[str]] = defaultdict(list)  # (unit, unit) -> importing modules
    for mod, path in mods.items():
        for target in imports(mod, path, set(mods)):
            a, b = unit(mod), unit(target)
            if a != b:
                edges[(a, b)].append(f"{mod} -> {target}")
    return mods, edges


def test_every_module_has_a_layer():
    mods, _ = graph()
    unplaced = sorted({unit(m) for m in mods} - set(UNIT_OF))
    assert unplaced == [], "packages in no layer (add them to LAYERS): " + ", ".join(unplaced)


def test_no_module_imports_a_higher_layer():
    _, edges = graph()
    bad = []
    for (a, b), where in sorted(edges.items()):
        la, lb = UNIT_OF[a], UNIT_OF[b]
        if lb > la:
            bad.append(f"{a} (layer {la}) imports {b} (layer {lb}): {', '.join(sorted(where))}")
    assert bad == [], "\n".join(bad)


def _cycles(edges) -> list[list[str]]:
    """Strongly connected components with more than one unit (Tarjan)."""
    adj = defaultdict(set)
    for a, b in edges:
        adj[a].add(b)
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in adj[v]:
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

    for v in list(adj):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle_between_packages():
    _, edges = graph()
    cycles = _cycles(edges)
    detail = [
        " <-> ".join(c) + ": " + "; ".join(w for (a, b), ws in edges.items() if a in c and b in c for w in ws)
        for c in cycles
    ]
    assert cycles == [], "\n".join(detail)


def test_the_checks_see_a_cycle_and_an_upward_import():
    """The graph is read right: a study importing the stages is an edge up from layer 6 to 5 (allowed),
    a stage module importing the metrics one down; a made-up back edge closes a cycle."""
    _, edges = graph()
    assert ("lfd.studies", "lfd.stages") in edges and ("lfd.stages", "lfd.analysis") in edges
    assert _cycles({**edges, ("lfd.analysis", "lfd.studies"): ["made up"]}) != []


MAX_MODULE_LINES = 400  # docs/concepts.md, "Map of the code": past this a module is split by concept


def test_no_module_is_over_400_lines():
    long = {m: n for m, p in modules().items() if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert long == {}, f"modules over {MAX_MODULE_LINES} lines (split them by concept): {long}"
