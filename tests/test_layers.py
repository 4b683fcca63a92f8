"""The layers of contactmip/__init__.py hold: every import (module-level, function-level,
relative) parsed with ``ast`` points down the table below, and no module cycle exists inside a
package."""
import ast
from pathlib import Path

import contactmip

ROOT = Path(contactmip.__file__).parent
# package -> the packages it may import ("root": contactmip's own modules, errors and outcome);
# app -> viz -> lvis -> {footsteps, uav, contact} -> geometry -> mip -> root
BELOW_SIBLINGS = {"geometry", "mip", "root"}
ALLOWED = {
    "app": {"viz", "lvis", "footsteps", "uav", "contact", "geometry", "mip", "root"},
    "viz": {"lvis", "footsteps", "uav", "contact", "geometry", "mip", "root"},
    "lvis": {"footsteps", "uav", "contact", "geometry", "mip", "root"},
    "footsteps": BELOW_SIBLINGS,
    "uav": BELOW_SIBLINGS,
    "contact": BELOW_SIBLINGS,
    "geometry": {"mip", "root"},
    "mip": {"root"},
    "root": set(),
}
DOMAIN = ("mip", "geometry", "contact", "footsteps", "uav", "lvis")


def module_name(path: Path) -> str:
    parts = ("contactmip", *path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in ROOT.rglob("*.py")}


def imported(name: str, path: Path) -> set[str]:
    """The contactmip modules ``name`` imports anywhere in its file; ``from X import y`` counts
    as an import of X.y when y is a module."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(up + ([node.module] if node.module else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base
                       for a in node.names]
        else:
            continue
        found |= {t for t in targets if t == "contactmip" or t.startswith("contactmip.")}
    return found


GRAPH = {name: imported(name, path) for name, path in MODULES.items()}


def layer(module: str) -> str:
    """A module's package; contactmip's own modules are "root", its __main__ is the app's."""
    parts = module.split(".")
    if module == "contactmip.__main__":
        return "app"
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and (ROOT / parts[1]).is_dir()) \
        else "root"


def test_the_graph_is_read_from_real_imports():
    """The parser sees relative, function-level and ``from package import module`` imports."""
    assert "contactmip.app.cli" in GRAPH["contactmip.__main__"]
    assert "contactmip.lvis.evaluate" in GRAPH["contactmip.app.lvis"]  # inside run_eval
    assert "contactmip.viz.lvis" in GRAPH["contactmip.app.lvis"]
    assert "contactmip.errors" in GRAPH["contactmip.mip.errors"]
    assert "contactmip.viz.contact" in GRAPH["contactmip.viz.lvis"]  # from .contact import
    assert set(ALLOWED) == {layer(m) for m in MODULES}


def test_no_domain_package_imports_the_app_or_viz():
    bad = [(m, t) for m, ts in GRAPH.items() for t in ts
           if layer(m) in DOMAIN and layer(t) in ("app", "viz")]
    assert not bad, bad


def test_viz_imports_no_command():
    bad = [(m, t) for m, ts in GRAPH.items() for t in ts if layer(m) == "viz" and layer(t) == "app"]
    assert not bad, bad


def test_package_imports_point_down_the_layers():
    bad = sorted((m, t) for m, ts in GRAPH.items() for t in ts
                 if layer(t) != layer(m) and layer(t) not in ALLOWED[layer(m)])
    assert not bad, bad


def test_the_allowed_table_has_no_cycle():
    """Allowed edges only point down: a topological order of the packages exists."""
    order, left = [], dict(ALLOWED)
    while left:
        ready = [p for p, below in left.items() if below <= set(order)]
        assert ready, f"cycle among {sorted(left)}"
        order += ready
        for p in ready:
            del left[p]


def cycles_in(package: str) -> list[list[str]]:
    """Module cycles among ``package``'s own modules (Tarjan's strongly connected components)."""
    nodes = [m for m in GRAPH if layer(m) == package]
    edges = {m: [t for t in GRAPH[m] if t in nodes and t != m] for m in nodes}
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges[v]:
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

    for v in nodes:
        if v not in index:
            visit(v)
    return out


def test_no_module_cycle_inside_a_package():
    found = {p: cycles_in(p) for p in ALLOWED}
    assert not any(found.values()), {p: c for p, c in found.items() if c}


def test_the_cycle_finder_finds_a_cycle():
    GRAPH["contactmip.mip.errors"].add("contactmip.mip.solve")
    try:
        assert any("contactmip.mip.errors" in c for c in cycles_in("mip"))
    finally:
        GRAPH["contactmip.mip.errors"].discard("contactmip.mip.solve")


def test_the_package_docstring_draws_the_real_graph():
    """contactmip/__init__.py lists, per package, exactly the packages and root modules it
    imports."""
    drawn = {}
    for line in contactmip.__doc__.splitlines():
        name, arrow, targets = line.partition(" -> ")
        if arrow and name.strip() in ALLOWED:
            drawn[name.strip()] = {t.strip() for t in targets.split(",")}
    real = {p: set() for p in ALLOWED if p != "root"}
    for m, ts in GRAPH.items():
        for t in ts:
            if layer(t) != layer(m):
                real[layer(m)].add(t.split(".")[1] if layer(t) == "root" else layer(t))
    assert drawn == real
