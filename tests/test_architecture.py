"""The layers import downhill only, and `import pvfc` stays light."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: layer → the pvfc layers it may import (errors, and the argument, file and JIT helpers on it, are below everything)
ALLOWED = {
    "errors": set(),
    "arguments": {"errors"},
    "files": {"errors"},
    "jit": {"errors", "arguments"},
    "time_limit": {"errors"},
    "model": {"errors", "arguments", "files"},
    "fields": {"errors", "arguments", "files", "jit", "model"},
    "robots": {"errors", "arguments", "model"},
    "control": {"errors", "arguments", "jit", "model", "fields"},
    "simulation": {"errors", "arguments", "files", "jit", "time_limit", "model", "fields", "control"},
    "realtime": {"errors", "arguments", "files", "jit", "model", "fields", "control", "simulation"},
    "viz": {"errors", "arguments", "files", "model", "fields", "simulation"},
    "experiments": {
        "errors",
        "arguments",
        "files",
        "model",
        "fields",
        "robots",
        "control",
        "simulation",
        "realtime",  # `pvfc hardware`'s runs (docs/architecture.md: experiments import all of the above)
        "viz",
    },
    "sweep": {"errors", "arguments", "files", "time_limit", "experiments", "viz"},
    "cli": {"errors", "arguments", "files", "experiments", "sweep"},
}
LIBRARY = ("model", "fields", "robots", "control", "simulation")


def layer_of(path: Path) -> str:
    relative = path.relative_to(ROOT)
    if relative.parts[0] in ("fields", "robots"):
        return relative.parts[0]
    if len(relative.parts) == 2:  # pvfc/errors.py, pvfc/cli.py, pvfc/__init__.py
        return relative.stem if relative.stem != "__init__" else "package"
    return relative.parts[1]


def imported_layers(path: Path) -> set[str]:
    """The pvfc layers a module imports, at any depth of the file (lazy imports count too)."""
    package = path.relative_to(ROOT).with_suffix("").parts
    if package[0] in ("fields", "robots"):
        package = ("pvfc", *package)
    layers = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level]
                target = [*base, *(node.module or "").split(".")] if node.module else list(base)
                names = [[*target, alias.name] for alias in node.names] if not node.module else [target]
            else:
                names = [(node.module or "").split(".")]
        elif isinstance(node, ast.Import):
            names = [alias.name.split(".") for alias in node.names]
        else:
            continue
        for name in names:
            parts = [p for p in name if p]
            if parts[:1] == ["pvfc"] and len(parts) > 1:
                layers.add(parts[1])
    return {layer for layer in layers if not layer.startswith("__")}  # pvfc.__version__, pvfc.__init__


MODULES = sorted(
    [*(ROOT / "pvfc").rglob("*.py"), *(ROOT / "fields").rglob("*.py"), *(ROOT / "robots").rglob("*.py")]
)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_each_module_imports_only_the_layers_below_it(path):
    layer = layer_of(path)
    if layer == "package":  # pvfc/__init__.py re-exports the public names
        assert imported_layers(path) <= {"control", "errors", "model", "fields", "robots"}
        return
    forbidden = imported_layers(path) - ALLOWED[layer] - {layer}
    assert not forbidden, f"{path.relative_to(ROOT)} ({layer}) imports {sorted(forbidden)}"


def test_the_jit_helper_is_imported_from_below_every_layer_that_compiles():
    """`compiled` lives in pvfc.jit: control and simulation take it from there, not through fields."""
    offenders = []
    for path in MODULES:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and any(alias.name == "compiled" for alias in node.names):
                if node.module not in ("pvfc.jit", "jit") and not (node.level and node.module == "jit"):
                    offenders.append(f"{path.relative_to(ROOT)}: from {node.module} import compiled")
    assert offenders == []


def test_no_library_module_imports_experiments_viz_or_cli():
    offenders = [
        str(path.relative_to(ROOT))
        for path in MODULES
        if layer_of(path) in LIBRARY and imported_layers(path) & {"experiments", "viz", "cli"}
    ]
    assert offenders == []


def test_import_pvfc_loads_no_matplotlib_meshcat_or_scipy_integrate():
    probe = (
        "import sys, pvfc, pvfc.fields, pvfc.robots, pvfc.simulation\n"
        "heavy = sorted(m for m in sys.modules if m.split('.')[0] in ('matplotlib', 'meshcat') "
        "or m.startswith('scipy.integrate'))\n"
        "print(heavy)"
    )
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"


def test_test_files_have_unique_names():
    """pytest imports test modules by their base name (no __init__.py): two alike would collide."""
    names = [path.name for path in (ROOT / "tests").rglob("test_*.py")]
    assert len(names) == len(set(names)), sorted(name for name in names if names.count(name) > 1)


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(("pvfc", *parts) if parts[0] in ("fields", "robots") else parts)


def imported_modules(path: Path, modules: set[str]) -> set[str]:
    """The pvfc modules (not packages) a module imports, at any depth of the file."""
    package = (
        module_name(path).split(".")[:-1] if path.name != "__init__.py" else module_name(path).split(".")
    )
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            target = ".".join([*base, *(node.module or "").split(".")]).strip(".")
            found |= {target, *(f"{target}.{alias.name}" for alias in node.names)}
        elif isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
    return found & modules


def test_no_module_imports_itself_back_through_others():
    """No circle among modules (lazy imports count): each is read before the ones that use it."""
    paths = {module_name(path): path for path in MODULES if path.name != "__init__.py"}
    graph = {name: imported_modules(path, set(paths)) - {name} for name, path in paths.items()}
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def circle_from(name: str, trail: list[str]) -> list[str] | None:
        state[name] = 1
        for other in sorted(graph[name]):
            if state.get(other) == 1:
                return [*trail[trail.index(other) :], other] if other in trail else [*trail, other]
            if other not in state and (found := circle_from(other, [*trail, other])):
                return found
        state[name] = 2
        return None

    circles = [found for name in sorted(graph) if name not in state and (found := circle_from(name, [name]))]
    assert circles == []
