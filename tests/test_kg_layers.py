"""Layering of kgad.kg: the knowledge graph imports nothing of the command-line, training or simulation
layers, so it loads (and its CLI runs) without torch, pybullet or the learners."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import kgad.kg

KG_DIR = Path(kgad.kg.__file__).resolve().parent

#: Modules kgad.kg must not import (a name here also forbids its submodules); ``kgad.bench`` also
#: covers ``kgad.bench_learners``, ``kgad.bench_sweep``, ... (see :func:`_forbidden`).
FORBIDDEN = (
    "kgad.probe",
    "kgad.run",
    "kgad.cell",
    "kgad.sweep",
    "kgad.bench",
    "kgad.envs",
    "kgad.sim",
    "kgad.algos",
    "torch",
    "pybullet",
)


def _forbidden(module: str) -> bool:
    for name in FORBIDDEN:
        if module == name or module.startswith(name + "."):
            return True
        if name == "kgad.bench" and module.startswith("kgad.bench"):  # kgad.bench*
            return True
    return False


def _package_of(path: Path, root: Path) -> list[str]:
    """The dotted package a module file lives in (``kgad.kg`` for kgad/kg/cli.py and kgad/kg/__init__.py)."""
    return ["kgad", "kg", *path.relative_to(root).parent.parts]


def imported_modules(path: Path, root: Path = KG_DIR) -> list[tuple[int, str]]:
    """(line, module) of every import in the file, at any depth (functions included): ``import a.b``
    gives ``a.b``; ``from a import b`` gives ``a`` and ``a.b``; relative imports are resolved; a
    constant ``importlib.import_module("a.b")`` / ``__import__("a.b")`` gives ``a.b``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                package = _package_of(path, root)
                base = package[: len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.append((node.lineno, module))
            found.extend((node.lineno, f"{module}.{alias.name}") for alias in node.names if alias.name != "*")
        elif isinstance(node, ast.Call):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if name in ("import_module", "__import__") and node.args:
                arg = node.args[0]
                if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                    found.append((node.lineno, arg.value))
    return found


def forbidden_imports(root: Path = KG_DIR) -> list[str]:
    """``"kgad/kg/cli.py:35 imports kgad.probe"`` for every forbidden import under ``root``."""
    problems = []
    for path in sorted(root.rglob("*.py")):
        bad = [(line, module) for line, module in imported_modules(path, root) if _forbidden(module)]
        for line, module in bad:
            if any(other == line and module.startswith(name + ".") for other, name in bad):
                continue  # `from kgad.probe import x`: kgad.probe is named, kgad.probe.x would repeat it
            problems.append(f"kgad/kg/{path.relative_to(root).as_posix()}:{line} imports {module}")
    return sorted(set(problems))


def test_kg_imports_nothing_of_the_cli_training_or_simulation_layers() -> None:
    modules = sorted(KG_DIR.rglob("*.py"))
    assert len(modules) > 5 and KG_DIR / "cli.py" in modules
    problems = forbidden_imports()
    assert not problems, "kgad.kg must not import the command-line/training/simulation layers:\n" + "\n".join(
        problems
    )


@pytest.mark.parametrize(
    "source, module",
    [
        ("from kgad.probe import stdout_to_stderr\n", "kgad.probe"),
        ("def f():\n    from kgad.probe import probe\n", "kgad.probe"),
        ("from kgad import probe\n", "kgad.probe"),
        ("import torch.nn as nn\n", "torch.nn"),
        ("def f():\n    import pybullet\n", "pybullet"),
        ("from .. import cell\n", "kgad.cell"),
        ("from ..envs.reward import TASK_TERMS\n", "kgad.envs.reward"),
        ("import kgad.bench_learners\n", "kgad.bench_learners"),
        ("import importlib\nimportlib.import_module('kgad.sim.robot')\n", "kgad.sim.robot"),
    ],
)
def test_the_check_finds_every_form_of_import(tmp_path: Path, source: str, module: str) -> None:
    root = tmp_path / "kg"
    root.mkdir()
    (root / "bad.py").write_text(source, encoding="utf-8")
    (root / "fine.py").write_text(
        "import rdflib\nfrom kgad.kg.graph import KGAD\nfrom kgad.console import x\n"
    )
    problems = forbidden_imports(root)
    assert any(p.startswith("kgad/kg/bad.py:") and p.endswith(f"imports {module}") for p in problems), (
        problems
    )
    assert not any("fine.py" in p for p in problems)
