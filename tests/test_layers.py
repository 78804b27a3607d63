"""Layering: data flows one way (conf -> pipeline -> algos -> envs -> sim; kg and mechanics below
the pipeline; tracking under everything that logs; reports read runs back). The knowledge graph
imports nothing of the command-line, training, simulation or tracking layers, so it loads (and its
CLI runs) without torch, pybullet, MLflow or the learners; every other layer imports nothing above it."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import kgad.kg

KG_DIR = Path(kgad.kg.__file__).resolve().parent

KGAD_DIR = KG_DIR.parent

#: Modules kgad.kg must not import (a name here also forbids its submodules).
FORBIDDEN = (
    "kgad.tools",
    "kgad.run",
    "kgad.pipeline",
    "kgad.tracking",
    "kgad.reports",
    "kgad.envs",
    "kgad.sim",
    "kgad.algos",
    "torch",
    "pybullet",
    "mlflow",
)

#: What each other layer must not import: the layers above it (and the libraries it has no business with).
ABOVE = ("kgad.run", "kgad.tools")
LAYERS: dict[str, tuple[str, ...]] = {
    "sim": (*ABOVE, "kgad.pipeline", "kgad.reports", "kgad.tracking", "kgad.algos", "kgad.envs", "kgad.kg",
            "torch", "mlflow"),
    "envs": (*ABOVE, "kgad.pipeline", "kgad.reports", "kgad.tracking", "kgad.algos", "kgad.kg", "torch", "mlflow"),
    # the learners may name their curves by the run contract, never reach the store or the config layer
    "algos": (*ABOVE, "kgad.pipeline", "kgad.reports", "kgad.tracking.store", "kgad.tracking.server",
              "kgad.tracking.archive", "kgad.kg", "mlflow", "hydra"),
    "tracking": (*ABOVE, "kgad.pipeline", "kgad.reports", "kgad.algos", "kgad.envs", "kgad.sim", "kgad.kg",
                 "torch", "pybullet"),
    "reports": (*ABOVE, "kgad.pipeline", "kgad.algos", "kgad.envs", "kgad.sim", "torch", "pybullet"),
    "pipeline": ABOVE,
    "extract": (*ABOVE, "kgad.pipeline", "kgad.tracking", "kgad.algos", "kgad.envs", "kgad.sim", "pybullet", "mlflow"),
}
#: The shared modules at the top of the package import no layer at all.
SHARED = ("design.py", "facts.py", "mechanics.py", "console.py")


def _forbidden(module: str, forbidden: tuple[str, ...] = FORBIDDEN) -> bool:
    return any(module == name or module.startswith(name + ".") for name in forbidden)


def _package_of(path: Path, root: Path) -> list[str]:
    """The dotted package a module file lives in (``kgad.kg`` for kgad/kg/cli.py and kgad/kg/__init__.py)."""
    return [*_root_package(root), *path.relative_to(root).parent.parts]


def _root_package(root: Path) -> list[str]:
    """``["kgad", "kg"]`` for a layer's folder, ``["kgad"]`` for the package's own."""
    return ["kgad"] if root.name == "kgad" else ["kgad", root.name]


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


def forbidden_imports(root: Path = KG_DIR, forbidden: tuple[str, ...] = FORBIDDEN,
                      paths: list[Path] | None = None) -> list[str]:
    """``"kgad/kg/cli.py:35 imports kgad.tools.probe"`` for every forbidden import under ``root``
    (or in ``paths``, files of that folder)."""
    problems = []
    for path in paths if paths is not None else sorted(root.rglob("*.py")):
        bad = [(line, module) for line, module in imported_modules(path, root) if _forbidden(module, forbidden)]
        for line, module in bad:
            if any(other == line and module.startswith(name + ".") for other, name in bad):
                continue  # `from kgad.tools.probe import x`: the module is named, its .x would repeat it
            where = "/".join([*_root_package(root), path.relative_to(root).as_posix()])
            problems.append(f"{where}:{line} imports {module}")
    return sorted(set(problems))


def test_kg_imports_nothing_of_the_cli_training_or_simulation_layers() -> None:
    modules = sorted(KG_DIR.rglob("*.py"))
    assert len(modules) > 5 and KG_DIR / "cli.py" in modules
    problems = forbidden_imports()
    assert not problems, "kgad.kg must not import the command-line/training/simulation layers:\n" + "\n".join(
        problems
    )


@pytest.mark.parametrize("layer", sorted(LAYERS))
def test_no_layer_imports_a_layer_above_it(layer: str) -> None:
    root = KGAD_DIR / layer
    assert len(list(root.rglob("*.py"))) >= 3
    problems = forbidden_imports(root, LAYERS[layer])
    assert not problems, f"kgad.{layer} must not import {', '.join(LAYERS[layer])}:\n" + "\n".join(problems)


def test_the_shared_modules_import_no_layer() -> None:
    layers = ("kgad.kg", *(f"kgad.{name}" for name in LAYERS), *ABOVE, "torch", "pybullet", "mlflow")
    problems = forbidden_imports(KGAD_DIR, layers, [KGAD_DIR / name for name in SHARED])
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize(
    "source, module",
    [
        ("from kgad.tools.probe import stdout_to_stderr\n", "kgad.tools.probe"),
        ("def f():\n    from kgad.tools.probe import probe\n", "kgad.tools.probe"),
        ("from kgad import tools\n", "kgad.tools"),
        ("from kgad.tracking.contract import RUN\n", "kgad.tracking.contract"),
        ("import torch.nn as nn\n", "torch.nn"),
        ("def f():\n    import pybullet\n", "pybullet"),
        ("from ..pipeline import cell\n", "kgad.pipeline"),
        ("from ..envs.reward import TASK_TERMS\n", "kgad.envs.reward"),
        ("import kgad.tools.bench.learners\n", "kgad.tools.bench.learners"),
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
