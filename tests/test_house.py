"""The house rules that a change in one room must not break: no import cycles, no reaching
into another module's private helpers."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "runner_usd"


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """Every runner_usd module ``path`` imports, at the top or inside a function."""
    here = _module_name(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            if not mod.startswith("runner_usd"):
                continue
            for a in node.names:  # `from . import x` may name a module
                sub = f"{mod}.{a.name}"
                out.add(sub if _exists(sub) else mod)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("runner_usd"))
    return {m for m in out if _exists(m)}


def _exists(mod: str) -> bool:
    p = PACKAGE.parent.joinpath(*mod.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def test_no_module_imports_itself_through_another():
    graph = {_module_name(p): _imports(p) for p in PACKAGE.rglob("*.py")}
    # a package's __init__ re-exports its children: an edge child -> package is not a cycle
    for mod, deps in graph.items():
        graph[mod] = {d for d in deps if d != mod and not mod.startswith(d + ".")}
    state: dict[str, int] = {}

    def visit(m, stack):
        state[m] = 1
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(d):]
                                                                    + [d]))
            if d not in state:
                visit(d, stack + [d])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])


def test_no_module_uses_another_modules_private_names():
    """``from m import _x`` and ``m._x`` with ``m`` a runner_usd module are both refused."""
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        here = _module_name(path).split(".")
        package = here if path.name == "__init__.py" else here[:-1]
        modules = set()  # local names bound to runner_usd modules
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                base = package[:len(package) - node.level + 1] if node.level else []
                mod = ".".join(base + ([node.module] if node.module else []))
                bad = [a.name for a in node.names
                       if a.name.startswith("_") and not a.name.startswith("__")]
                assert not (bad and mod.startswith("runner_usd")), \
                    f"{path}:{node.lineno}: imports private {bad} from {mod}"
                modules.update(a.asname or a.name for a in node.names
                               if mod.startswith("runner_usd") and _exists(f"{mod}.{a.name}"))
            elif isinstance(node, ast.Import):
                modules.update((a.asname or a.name).split(".")[0] for a in node.names
                               if a.name.startswith("runner_usd"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                    and node.value.id in modules and node.attr.startswith("_") \
                    and not node.attr.startswith("__"):
                raise AssertionError(f"{path}:{node.lineno}: {node.value.id}.{node.attr}")


def test_the_model_finds_joints_by_role_not_by_name():
    # Joint names are what files call joints (Character.joint_names may be a studio's); the
    # model and its metrics look joints up by role: Character.joint / Motion.joint.
    import re

    by_name = re.compile(r"joint_names\.index\(|\bindex\(\s*f?[\"']|=\s*\w+\.index\s*(#.*)?$")
    files = [*sorted((PACKAGE / "model").glob("*.py")),
             *(PACKAGE / n for n in ("gait.py", "realism.py", "fitness.py", "ramp.py"))]
    offenders = [f"{p.name}:{i}" for p in files
                 for i, line in enumerate(p.read_text().splitlines(), 1) if by_name.search(line)]
    assert offenders == []


def test_imports_are_at_the_top_unless_a_heavy_dependency_is_deferred_and_says_so():
    # A function-level import is for a heavy optional dependency (usd-core, pyrender, Dask,
    # OpenImageIO, PyAV, ...) that the module does not load anyway; each run of them says which
    # in the comment above it ("# deferred: ..." or "# optional: ...").
    import ast

    bare = []
    for path in sorted(PACKAGE.rglob("*.py")):
        lines = path.read_text().splitlines()
        for fn in ast.walk(ast.parse("\n".join(lines))):
            if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            for node in ast.walk(fn):
                if not isinstance(node, ast.Import | ast.ImportFrom):
                    continue
                i = node.lineno - 2  # the line above; runs of imports share one comment
                while i >= 0 and (lines[i].strip().startswith(("from ", "import "))
                                  or not lines[i].strip()):
                    i -= 1
                if not lines[i].strip().startswith(("# deferred:", "# optional:")):
                    bare.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno}")
    assert bare == []
