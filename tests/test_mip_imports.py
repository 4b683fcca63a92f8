"""The mip package has no import cycle, counting imports inside functions too (read with ast,
so a lazy import that closes a cycle is found as well as a top-level one)."""
import ast
from pathlib import Path

import contactmip.mip

ROOT = Path(contactmip.mip.__file__).resolve().parent


def module_name(path: Path) -> str:
    parts = ("contactmip", "mip") + path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path, name: str, known: set[str]) -> set[str]:
    """The mip modules ``path`` imports anywhere in its body (relative imports resolved)."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")
            base = base[:len(base) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        else:
            continue
        out |= {t for t in targets if t in known and t != name}
    return out


def graph() -> dict[str, set[str]]:
    files = {module_name(p): p for p in ROOT.rglob("*.py")}
    return {name: imports(p, name, set(files)) for name, p in files.items()}


def cycle(g: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``g`` (a package's ``__init__`` importing its own submodules does
    not count: importing a submodule runs its package first, by design)."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(u):
        state[u] = 1
        stack.append(u)
        for v in sorted(g[u]):
            if u.startswith(v + "."):     # a module and its own package
                continue
            if state.get(v) == 1:
                return stack[stack.index(v):] + [v]
            if v not in state and (found := visit(v)):
                return found
        state[u] = 2
        stack.pop()
        return None
    for u in sorted(g):
        if u not in state and (found := visit(u)):
            return found
    return None


def test_scanner_finds_a_cycle():
    assert cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert cycle({"a": {"b"}, "b": set()}) is None


def test_scanner_reads_function_level_imports():
    g = graph()
    assert "contactmip.mip.convex" in g["contactmip.mip.backends.scip"]   # inside solve()


def test_mip_has_no_import_cycle():
    assert cycle(graph()) is None
