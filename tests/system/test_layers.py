"""The house: packages along the data flow, each importing only the layers below it.

Reads every ``import`` of ``src/singscan`` with :mod:`ast` (module level, in functions and
under ``TYPE_CHECKING`` alike) and checks the order written here by hand, from the bottom:
ground modules, helpers, measures, the robot model, sampling, kernels, one configuration,
the singular set, the sweep's mathematics, the engines that run it, trajectories,
clearance, paths, pictures, aspects, reports, the command line.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"

#: Bottom to top.  A module may import its own layer and any layer before it.
LAYERS = [
    "version",
    "exceptions",
    "defaults",
    "_util",
    "measures",
    "model",
    "sampling",
    "kernels",
    "classify",
    "singular_set",
    "sweep",
    "engines",
    "trajectory",
    "clearance",
    "path",
    "plot",
    "aspects",
    "report",
    "cli",
]


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "singscan"


def _imports(path: Path, module: str) -> set[str]:
    tree = ast.parse(path.read_text())
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("singscan")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package
                for _ in range(node.level - 1):
                    base = base.rpartition(".")[0]
                name = f"{base}.{node.module}" if node.module else base
            else:
                name = node.module or ""
            if name.startswith("singscan"):
                found.add(name)
                found |= {f"{name}.{a.name}" for a in node.names}
    return found


def _modules() -> list[tuple[str, Path]]:
    out = []
    for path in sorted((SRC / "singscan").rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out.append((".".join(parts), path))
    return out


def test_every_package_is_a_known_layer() -> None:
    layers = {_layer(m) for m, _ in _modules()} - {"singscan"}
    assert layers <= set(LAYERS), sorted(layers - set(LAYERS))


@pytest.mark.parametrize("module,path", _modules(), ids=[m for m, _ in _modules()])
def test_no_module_imports_a_layer_above_its_own(module: str, path: Path) -> None:
    if module == "singscan":
        return  # the package's front door names everything, lazily
    own = LAYERS.index(_layer(module))
    known = {m for m, _ in _modules()}
    upward = []
    for name in _imports(path, module):
        while name and name not in known:
            name = name.rpartition(".")[0]
        if not name or name == "singscan":
            continue
        if LAYERS.index(_layer(name)) > own:
            upward.append(name)
    assert not upward, f"{module} imports {sorted(upward)}, above its layer {_layer(module)}"
