"""The import order of the package: no cycle, and no import that runs up the layers.

Every module's imports of ``mobile_ik`` modules are read with :mod:`ast` — at module level and
inside functions (a lazy import is an import); only ``if TYPE_CHECKING:`` blocks are left out —
and checked against :data:`LAYERS`, the table of ``docs/design.md`` §2.1. A module may import
its own layer and the layers below it, and nothing else: a value type's persistence method
(``Result.save``) finds its format through :mod:`mobile_ik.persistence`, where the package
registered it.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "mobile_ik"

#: The layers, bottom to top (``docs/design.md`` §2.1). A name stands for the module and, if
#: it is a package, its submodules.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "leaves",
        (
            "errors",
            "validate",
            "_io",
            "registry",
            "settings",
            "persistence",
            "_compiling",
            "_lapack",
            "_scipy",
            "_values",
        ),
    ),
    (
        "model",
        (
            "controls",
            "_codegen",
            "platforms",
            "urdf_checks",
            "_calls",
            "_penalty",
            "_joints",
            "_contacts",
            "_rhs",
            "_dop853",
            "_stacked",
            "_kernel",
            "_placement",
            "mesh_files",
            "arm",
            "tasks",
            "limits",
            "visuals",
            "obstacles",
            "linalg",
            "timing",
        ),
    ),
    (
        "kinematics",
        (
            "manipulator",
            "kinematics",
            "maps",
            "engine",
            "_sampled",
            "motion",
            "collisions",
            "collision_penalty",
        ),
    ),
    ("problem", ("problem",)),
    ("result", ("results",)),
    ("solving", ("algorithms",)),
    ("drivers", ("paths", "batch", "reach")),
    ("formats", ("files",)),
    ("showing", ("export", "plots", "viz")),
    ("api", ("",)),  # the package itself: its names resolve lazily, on first use
    ("entry", ("cli", "__main__")),
)


def module_name(path: Path) -> str:
    """``errors``, ``algorithms.auto``, ``algorithms`` (a package), ``""`` (the package)."""
    parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {module_name(path): path for path in sorted(PACKAGE.rglob("*.py"))}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def imports(name: str) -> list[tuple[str, int, bool]]:
    """The ``mobile_ik`` modules ``name`` imports: (module, line, inside a function)."""
    path = MODULES[name]
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    package = [p for p in package if p]
    found: list[tuple[str, int, bool]] = []

    def add(target: str, line: int, nested: bool) -> None:
        if target == "mobile_ik" or target.startswith("mobile_ik."):
            found.append((target.removeprefix("mobile_ik").removeprefix("."), line, nested))

    def visit(node: ast.AST, nested: bool) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child, nested)
            return
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            nested = True
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node.lineno, nested)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join(["mobile_ik", *base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            submodules = [
                f"{module}.{alias.name}"
                for alias in node.names
                if f"{module}.{alias.name}".removeprefix("mobile_ik.") in MODULES
            ]
            for target in submodules:
                add(target, node.lineno, nested)
            if len(submodules) < len(node.names):  # names defined in ``module`` itself
                add(module, node.lineno, nested)
        for child in ast.iter_child_nodes(node):
            visit(child, nested)

    visit(ast.parse(path.read_text(encoding="utf-8")), False)
    return [(target, line, nested) for target, line, nested in found if target != name]


def layer(name: str) -> int:
    """The index in :data:`LAYERS` of a module."""
    for index, (_, members) in enumerate(LAYERS):
        for member in members:
            if name == member or (member and name.startswith(member + ".")):
                return index
    raise AssertionError(f"mobile_ik.{name} has no layer: add it to LAYERS and docs/design.md §2.1")


def owner(name: str) -> str:
    """The entry of :data:`LAYERS` that names ``name`` (a package stands for its submodules)."""
    for _, members in LAYERS:
        for member in members:
            if name == member or (member and name.startswith(member + ".")):
                return member
    raise AssertionError(name)


GRAPH = {name: imports(name) for name in MODULES}


@pytest.mark.parametrize("name", sorted(MODULES))
def test_every_module_has_a_layer(name: str) -> None:
    layer(name)


def test_no_import_runs_up_the_layers() -> None:
    upward = []
    for name, targets in GRAPH.items():
        for target, line, _nested in targets:
            if layer(target) <= layer(name):
                continue
            upward.append(
                f"mobile_ik.{name} (layer {LAYERS[layer(name)][0]}) imports mobile_ik.{target} "
                f"(layer {LAYERS[layer(target)][0]}) at line {line}"
            )
    assert not upward, "\n".join(upward)


def test_a_value_type_imports_no_format() -> None:
    """Importing the value types and their drivers imports no file format; their persistence
    methods find it where the package registered it, in a fresh interpreter."""
    code = (
        "import sys, mobile_ik.results, mobile_ik.paths, mobile_ik.reach, mobile_ik.batch\n"
        "print(sorted(m for m in sys.modules if m.startswith('mobile_ik.files')))\n"
        "from mobile_ik.persistence import format_module\n"
        "print(format_module('result').__name__, format_module('path').__name__)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.splitlines() == ["[]", "mobile_ik.files.result_json mobile_ik.files.path"]


def test_no_import_cycle() -> None:
    """No cycle among the modules, lazy imports included."""
    edges = {name: {target for target, _, _ in targets} for name, targets in GRAPH.items()}
    done: set[str] = set()
    stack: list[str] = []

    def walk(name: str) -> None:
        if name in done:
            return
        if name in stack:
            cycle = [*stack[stack.index(name) :], name]
            raise AssertionError("import cycle: " + " -> ".join(f"mobile_ik.{m}".rstrip(".") for m in cycle))
        stack.append(name)
        for target in sorted(edges[name]):
            walk(target)
        stack.pop()
        done.add(name)

    for name in sorted(edges):
        walk(name)


def test_the_design_document_shows_the_layers() -> None:
    design = (PACKAGE.parent / "docs" / "design.md").read_text(encoding="utf-8")
    for title, members in LAYERS:
        row = next((line for line in design.splitlines() if line.startswith(f"| {title} |")), None)
        assert row is not None, f"docs/design.md has no row for the layer {title!r}"
        for member in members:
            if member:
                assert f"`{member}" in row, f"docs/design.md's {title!r} row does not name {member!r}"
