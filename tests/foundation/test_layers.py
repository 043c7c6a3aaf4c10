"""The house plan: every module of lfd sits in a layer and imports only its own layer or lower
ones, with no import cycle between packages. Computed from the source (ast), nothing is imported."""
import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "lfd"

# bottom to top; a module belongs to the longest prefix listed here
LAYERS: dict[int, tuple[str, ...]] = {
    1: ("lfd", "lfd.types", "lfd.errors", "lfd.geometry", "lfd.artefacts", "lfd.plotting", "lfd.sandbox",
        "lfd.rundir", "lfd.limits", "lfd.validation", "lfd.plugin_checks", "lfd.progress"),
    2: ("lfd.registry", "lfd.config", "lfd.stage"),
    3: ("lfd.world",),
    4: ("lfd.mocap", "lfd.stats", "lfd.kinematics", "lfd.placement", "lfd.control", "lfd.sim", "lfd.synth",
        "lfd.calibration", "lfd.analysis", "lfd.analysis.bootstrap", "lfd.analysis.attribution",
        "lfd.analysis.signatures", "lfd.analysis.alignment", "lfd.analysis.phases", "lfd.analysis.seating",
        "lfd.analysis.outcomes", "lfd.analysis.outcomes_md", "lfd.analysis.pooled_outcomes", "lfd.sim.tool_pose",
        "lfd.analysis.insertion", "lfd.analysis.adaptation_plots", "lfd.analysis.evaluation_table"),
    5: ("lfd.stages",),
    6: ("lfd.pipeline", "lfd.app", "lfd.viz", "lfd.analysis.aggregate", "lfd.analysis.robots_study", "lfd.testing",
        "lfd.__main__", "lfd.api", "lfd.export", "lfd.analysis.haptic_floor", "lfd.studies"),
}

# Known exceptions: none. A module or an edge added here must say why it cannot follow the plan.
PENDING_UNITS: dict[str, int] = {}
ALLOWED_EDGES: dict[tuple[str, str], str] = {
    ("lfd", "lfd.api"): "the package re-exports the Python API on first use (module __getattr__), so import lfd stays light",
}

UNIT_OF = {name: layer for layer, names in LAYERS.items() for name in names} | PENDING_UNITS


def modules() -> dict[str, Path]:
    out = {}
    for f in sorted(PKG.rglob("*.py")):
        parts = list(f.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = f
    return out


def unit(mod: str) -> str | None:
    """The table entry a module belongs to: the longest listed prefix (the root ``lfd`` only for itself)."""
    parts = mod.split(".")
    for i in range(len(parts), 1, -1):
        if ".".join(parts[:i]) in UNIT_OF:
            return ".".join(parts[:i])
    return "lfd" if mod == "lfd" else None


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
            if a and b and a != b:
                edges[(a, b)].append(f"{mod} -> {target}")
    return mods, edges


def test_every_module_has_a_layer():
    mods, _ = graph()
    unplaced = [m for m in mods if unit(m) is None]
    assert unplaced == [], "modules in no layer (add their package to LAYERS): " + ", ".join(unplaced)


def test_no_module_imports_a_higher_layer():
    _, edges = graph()
    bad = []
    for (a, b), where in sorted(edges.items()):
        la, lb = UNIT_OF[a], UNIT_OF[b]
        if lb > la and (a, b) not in ALLOWED_EDGES:
            bad.append(f"{a} (layer {la}) imports {b} (layer {lb}): {', '.join(sorted(where))}")
    assert bad == [], "\n".join(bad)


def _cycles(edges) -> list[list[str]]:
    """Strongly connected components with more than one unit (Tarjan)."""
    adj = defaultdict(set)
    for (a, b) in edges:
        if (a, b) not in ALLOWED_EDGES:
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
    detail = [" <-> ".join(c) + ": " + "; ".join(w for (a, b), ws in edges.items() if a in c and b in c for w in ws)
              for c in cycles]
    assert cycles == [], "\n".join(detail)
