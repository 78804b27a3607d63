"""The modules of kgad.kg import each other without a cycle, and none reaches into another kgad
module's private names (a name starting with "_"): a helper another module needs gets a public name
in the module that owns it.

The import graph is read from the source with ast, imports inside functions included (a deferred
import hides a cycle from the interpreter, not from the design).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import kgad
import kgad.kg

KGAD_ROOT = Path(kgad.__file__).parent
KG_ROOT = Path(kgad.kg.__file__).parent


def _modules(root: Path, package: str) -> dict[str, Path]:
    """Dotted module name -> file, for every .py file under ``root`` (the folder of ``package``)."""
    out: dict[str, Path] = {}
    for path in sorted(root.rglob("*.py")):
        parts = [package, *path.relative_to(root).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _imports(tree: ast.Module, module: str, is_package: bool) -> Iterator[tuple[ast.stmt, str, list[str]]]:
    """(statement, absolute module, imported names) of every import in ``tree``, nested ones included;
    ``import a.b`` gives (stmt, "a.b", [])."""
    for stmt in ast.walk(tree):
        if isinstance(stmt, ast.Import):
            for alias in stmt.names:
                yield stmt, alias.name, []
        elif isinstance(stmt, ast.ImportFrom):
            base = stmt.module or ""
            if stmt.level:
                parts = module.split(".") if is_package else module.split(".")[:-1]
                parts = parts[: len(parts) - (stmt.level - 1)]
                base = ".".join([*parts, base] if base else parts)
            yield stmt, base, [alias.name for alias in stmt.names]


def _known(name: str, modules: dict[str, Path]) -> str | None:
    """The longest prefix of dotted ``name`` that is one of ``modules``."""
    parts = name.split(".")
    for n in range(len(parts), 0, -1):
        candidate = ".".join(parts[:n])
        if candidate in modules:
            return candidate
    return None


def import_graph(root: Path, package: str) -> dict[str, set[str]]:
    """Module -> the modules of ``package`` it imports (``from P.X import``, ``import P.X``,
    ``from P import X``, at any depth of the file)."""
    modules = _modules(root, package)
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), str(path))
        for _, target, names in _imports(tree, name, path.name == "__init__.py"):
            found = {f"{target}.{n}" for n in names if f"{target}.{n}" in modules}
            if len(found) < len(names) or not names:  # some names are not submodules: the module itself
                own = _known(target, modules)
                found |= {own} if own is not None else set()
            graph[name] |= found - {name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` as [a, b, ..., a], or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (cycle := visit(nxt)) is not None:
                return cycle
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (cycle := visit(start)) is not None:
            return cycle
    return None


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def private_imports(root: Path, package: str, kgad_root: Path = KGAD_ROOT) -> list[str]:
    """Where a module under ``root`` imports (or reads as ``module._name``) a private name of a
    kgad module."""
    kgad_modules = _modules(kgad_root, "kgad") | _modules(root, package)
    found: list[str] = []
    for name, path in _modules(root, package).items():
        tree = ast.parse(path.read_text(), str(path))
        where = path.relative_to(root.parent)
        bound: dict[str, str] = {}  # local name -> the kgad module it is bound to
        for stmt, target, _ in _imports(tree, name, path.name == "__init__.py"):
            if target != "kgad" and not target.startswith("kgad."):
                continue
            if isinstance(stmt, ast.Import):
                for alias in (a for a in stmt.names if a.name == target):
                    local = alias.asname or alias.name.split(".")[0]
                    bound[local] = alias.name if alias.asname else local
                continue
            assert isinstance(stmt, ast.ImportFrom)
            for alias in stmt.names:
                if _private(alias.name):
                    found.append(f"{where}:{stmt.lineno} imports {alias.name} from {target}")
                elif f"{target}.{alias.name}" in kgad_modules:
                    bound[alias.asname or alias.name] = f"{target}.{alias.name}"
        for expr in ast.walk(tree):
            if isinstance(expr, ast.Attribute) and _private(expr.attr):
                dotted = _dotted(expr.value)
                if dotted is None or dotted.split(".")[0] not in bound:
                    continue
                head, _, rest = dotted.partition(".")
                module = ".".join(filter(None, [bound[head], rest]))
                if module in kgad_modules:
                    found.append(f"{where}:{expr.lineno} reads {module}.{expr.attr}")
    return found


def _dotted(expr: ast.expr) -> str | None:
    if isinstance(expr, ast.Name):
        return expr.id
    if isinstance(expr, ast.Attribute) and (head := _dotted(expr.value)) is not None:
        return f"{head}.{expr.attr}"
    return None


def test_kg_modules_import_each_other_without_a_cycle():
    graph = import_graph(KG_ROOT, "kgad.kg")
    assert "kgad.kg.graph" in graph and graph["kgad.kg"], graph  # the graph was read
    cycle = find_cycle(graph)
    assert cycle is None, f"import cycle among kgad.kg modules: {' -> '.join(cycle or [])}"


def test_kg_modules_import_no_private_names():
    found = private_imports(KG_ROOT, "kgad.kg")
    assert not found, "private names imported across modules:\n" + "\n".join(found)


def test_the_checks_find_a_deferred_cycle_and_a_private_import(tmp_path):
    # the shape kgad.kg had: experience imported reasoning's private helpers, and reasoning
    # imported experience back inside a function
    root = tmp_path / "kg"
    root.mkdir()
    (root / "__init__.py").write_text("from kgad.kg.reasoning import recommend\n")
    (root / "experience.py").write_text(
        "from kgad.kg import store\nfrom kgad.kg.reasoning import _gripper, object_node\n"
    )
    (root / "reasoning.py").write_text(
        "def recommend():\n    from kgad.kg.experience import recorded\n    return recorded\n"
    )
    (root / "store.py").write_text("from kgad import kg\n\n\ndef f():\n    return kg._hidden\n")
    graph = import_graph(root, "kgad.kg")
    assert graph["kgad.kg.experience"] == {"kgad.kg.store", "kgad.kg.reasoning"}
    assert graph["kgad.kg.store"] == {"kgad.kg"}
    assert find_cycle(graph) == ["kgad.kg.reasoning", "kgad.kg.experience", "kgad.kg.reasoning"]
    assert private_imports(root, "kgad.kg") == [
        "kg/experience.py:2 imports _gripper from kgad.kg.reasoning",
        "kg/store.py:5 reads kgad.kg._hidden",
    ]
    (root / "reasoning.py").write_text("def recommend():\n    return None\n")
    assert find_cycle(import_graph(root, "kgad.kg")) is None
