"""The package's layering: no import circles, and no import from a lower layer into a higher one.

Every ``import`` statement of every module is read with :mod:`ast` (function-level imports
included: a lazy import is still a dependency; imports under ``if TYPE_CHECKING:`` are left out,
they never run), resolved to the package's own modules, and checked against the one layer order
below. A module's own parent packages are not counted: Python imports them before any submodule.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = "wholebody_cwc"
ROOT = Path(__file__).resolve().parent.parent / PACKAGE

#: The layers in the order data flows, lowest first; the layer order is written only here. A
#: module may import from its own layer (without circles) and from any layer below it.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("exceptions", "validation", "fileio"),  # core: used by everyone
    ("geometry",),
    ("contact",),  # robot-agnostic: a contact is a frame, a polygon and a friction coefficient
    ("robot",),  # the robot produces contacts (Humanoid.sole_contact)
    ("regions",),
    ("solvers",),
    ("planning",),
    ("wholebody",),
    ("sim",),  # physics: executes the whole-body motion in MuJoCo
    ("viz",),
    ("walk", "experiments", "physics_experiments", "sweep", "benchmark", "cli", "testing",
     "pytest_plugin", "__init__",
     "__main__"),  # the application, and the assertions and fixtures for users' tests
)

#: Narrower rules inside the order: the visualization draws plans and motions but never reaches
#: into the planner's internals, only into the plan's public type.
ALLOWED_FROM_HIGHER_STAGE = {"viz": {"planning": {"planning.plan"}}}


def module_name(path: Path) -> str:
    """Dotted name below the package: ``contact.surface``, ``contact`` for ``contact/__init__``."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def layer_of(module: str) -> int:
    head = module.split(".")[0]
    for index, layer in enumerate(LAYERS):
        if head in layer:
            return index
    raise AssertionError(
        f"{PACKAGE}.{module} belongs to no layer; add its folder or name to LAYERS in {__file__}"
    )


def imports_of(module: str, path: Path, known: set[str]) -> set[str]:
    """The package modules that ``module`` imports (resolved to the longest known module)."""
    is_package = path.name == "__init__.py"
    package = module.split(".") if is_package else module.split(".")[:-1]
    if module == "__init__":
        package = []
    found: set[str] = set()
    ancestors = {".".join(module.split(".")[:i]) for i in range(1, module.count(".") + 1)}
    tree = ast.parse(path.read_text(), str(path))
    type_only = {
        id(inner)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for stmt in node.body
        for inner in ast.walk(stmt)
    }
    for node in ast.walk(tree):
        if id(node) in type_only:
            continue
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [
                a.name[len(PACKAGE) + 1:] for a in node.names if a.name.startswith(PACKAGE + ".")
            ]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
                stem = ".".join([*base, node.module] if node.module else base)
            elif node.module and node.module.startswith(PACKAGE + "."):
                stem = node.module[len(PACKAGE) + 1:]
            elif node.module == PACKAGE:
                stem = ""
            else:
                continue
            # `from .pkg import name` may name a submodule
            targets = [f"{stem}.{a.name}" if stem else a.name for a in node.names] + [stem]
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != module and target not in ancestors:
                found.add(target)
    return found


def import_graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods) - {"__init__"}
    return {m: imports_of(m, p, known) for m, p in mods.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` as a closed path, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt):], nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_every_module_has_a_layer():
    for module in modules():
        layer_of(module)


def test_no_import_circles():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import circle: " + " -> ".join(f"{PACKAGE}.{m}" for m in cycle)


def test_no_import_from_a_lower_layer_into_a_higher_one():
    bad = []
    for module, targets in import_graph().items():
        if module == "__init__":
            continue
        for target in targets:
            if layer_of(target) > layer_of(module):
                bad.append(f"{module} imports {target}")
    assert not bad, "imports upward (lower layer -> higher layer): " + "; ".join(sorted(bad))


def test_narrow_rules():
    bad = []
    for module, targets in import_graph().items():
        stage = module.split(".")[0]
        for other, allowed in ALLOWED_FROM_HIGHER_STAGE.get(stage, {}).items():
            for target in targets:
                if target.split(".")[0] == other and target not in allowed:
                    bad.append(f"{module} imports {target} (only {sorted(allowed)} allowed)")
    assert not bad, "; ".join(bad)


# ----------------------------------------------------------------------------- the checker itself
def test_checker_finds_a_circle_and_an_upward_import(tmp_path):
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}
    assert find_cycle(graph) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None
    assert layer_of("contact.surface") < layer_of("planning.planner")
    with pytest.raises(AssertionError, match="no layer"):
        layer_of("nowhere.module")


def test_resolution_of_relative_and_absolute_imports(tmp_path):
    known = {"contact", "contact.surface", "planning", "planning.plan", "planning.zmp",
             "exceptions", "robot", "robot.humanoid"}
    source = (
        "from ..exceptions import X\n"
        "from .plan import CentroidalPlan\n"
        "import numpy as np\n"
        "from . import zmp\n"
        "if TYPE_CHECKING:\n"
        "    from ..robot.humanoid import Humanoid\n"
        "def f():\n"
        "    from wholebody_cwc.contact.surface import ContactSurface\n"
        "    import wholebody_cwc.contact\n"
    )
    path = tmp_path / "probe.py"
    path.write_text(source)
    found = imports_of("planning.probe", path, known)
    assert found == {"exceptions", "planning.plan", "planning.zmp", "contact.surface", "contact"}
