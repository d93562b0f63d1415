"""The package's layout as docs/architecture.md states it: rooms import only the floors below
them, no module is part of an import circle, and no source file is over 600 lines.

Imports are read from the source (every ``import`` statement, those inside functions too);
``from package import name`` counts as an import of ``package.name`` when that is a module.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "orientbridge"

#: room -> its floor (docs/architecture.md): a room imports only rooms on lower floors. A new
#: room gets its floor here and in the doc.
FLOORS = {
    **dict.fromkeys(("rotation", "logs", "dynamixel", "extras", "quantiles"), 1),
    **dict.fromkeys(("protocols", "dxlsim"), 2),
    **dict.fromkeys(("imusim", "output"), 3),
    **dict.fromkeys(("ports", "gimbal"), 4),
    **dict.fromkeys(("setup", "ros"), 5),
    **dict.fromkeys(("streaming", "net", "export"), 6),
    **dict.fromkeys(("view", "plot", "testing"), 7),
    "cli": 8,
    "__main__": 9,
}
#: imports that climb, each named with why (docs/architecture.md says the same)
CLIMBS = {
    # detect_port sniffs a port it opens itself
    ("orientbridge.protocols.detect", "orientbridge.ports"),
    # the servo bus opens its port as a pyserial URL, so dxlsim:// works like a device path
    ("orientbridge.dynamixel.port", "orientbridge.ports"),
}
#: first line of a generated file, which may be longer than the limit
GENERATED = "generated"
MAX_LINES = 600


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """The package's modules that ``name`` imports."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            # a name that is a module is that module; any other name comes from ``base`` itself
            targets = [
                f"{base}.{alias.name}" if f"{base}.{alias.name}" in MODULES else base
                for alias in node.names
            ]
        else:
            continue
        for target in targets:
            while target and target not in MODULES:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _room(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "orientbridge"


def test_every_room_is_on_a_floor():
    rooms = {_room(m) for m in MODULES} - {"orientbridge"}
    assert rooms <= set(FLOORS), f"rooms without a floor: {sorted(rooms - set(FLOORS))}"


def test_rooms_import_only_the_floors_below():
    climbing = []
    for module, targets in GRAPH.items():
        room = _room(module)
        for target in targets:
            other = _room(target)
            if other in (room, "orientbridge") or (module, target) in CLIMBS:
                continue  # its own room, the package's version, a named exception
            if FLOORS.get(other, 0) >= FLOORS.get(room, 0):
                climbing.append(f"{module} (floor {FLOORS.get(room)}) -> {target}")
    assert climbing == [], "imports that climb (see docs/architecture.md):\n" + "\n".join(climbing)


def test_no_module_is_in_an_import_circle():
    index, low, on_stack, stack, circles = {}, {}, set(), [], []

    def visit(node):  # Tarjan's strongly connected components
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in GRAPH[node]:
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for node in GRAPH:
        if node not in index:
            visit(node)
    assert circles == []


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_source_file_is_over_the_limit(name):
    lines = MODULES[name].read_text(encoding="utf-8").splitlines()
    if len(lines) > MAX_LINES:
        assert GENERATED in lines[0].lower(), f"{name}: {len(lines)} lines; split it by role"
