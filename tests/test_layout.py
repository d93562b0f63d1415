"""The package's layout as docs/architecture.md states it: rooms import only the floors below
them (and the page's table names what each imports), no module is part of an import circle, the
protocol families keep to their own packages, and no source file is over 600 lines.

Imports are read from the source (every ``import`` statement, those inside functions too);
``from package import name`` counts as an import of ``package.name`` when that is a module.
"""

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "orientbridge"
ARCHITECTURE = PACKAGE.parent / "docs" / "architecture.md"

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
#: the flat module paths of the layout before the family packages, kept for users' imports
COMPAT = {
    f"orientbridge.protocols.{n}"
    for n in ("bno055_sim", "bno08x_rvc", "bno08x_shtp", "mavlink_messages", "tlog")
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


#: every source file of the package: its Python modules and the view's page
SOURCES = sorted(
    p for p in PACKAGE.rglob("*") if p.suffix in (".py", ".js", ".html", ".css") and p.is_file()
)


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_source_file_is_over_the_limit(path):
    lines = path.read_text(encoding="utf-8").splitlines()
    if len(lines) > MAX_LINES:
        assert GENERATED in lines[0].lower(), f"{path.name}: {len(lines)} lines; split it by role"


def _doc_rows(heading: str) -> list[list[str]]:
    """The cells of the first table after the line ``heading`` of docs/architecture.md."""
    lines = ARCHITECTURE.read_text(encoding="utf-8").splitlines()
    rows = []
    for line in lines[lines.index(heading) + 1 :]:
        if line.startswith("|"):
            rows.append([cell.strip() for cell in line.strip("|").split("|")])
        elif rows:
            break
    return rows[1:]  # past the rule under the header


def _ticked(cell: str) -> list[str]:
    return re.findall(r"`([^`]+)`", cell)


def test_the_architecture_page_names_each_room_with_its_floor_and_imports():
    imported = {}
    for module, targets in GRAPH.items():
        room = imported.setdefault(_room(module), set())
        room.update(_room(t) for t in targets if _room(t) not in (_room(module), "orientbridge"))
    rows = _doc_rows("| floor | room | imports (today) |")
    page = {
        _ticked(room)[0].removesuffix("/").removesuffix(".py"): (int(floor), imports)
        for floor, room, imports in rows
    }
    assert {room: floor for room, (floor, _) in page.items()} == FLOORS
    wrong = {
        room: sorted(imported.get(room, ()))
        for room, (_, cell) in page.items()
        if cell != "any room below" and set(_ticked(cell)) != imported.get(room, set())
    }
    assert wrong == {}, f"docs/architecture.md: the imports of these rooms are today {wrong}"


def _protocols_files(package: Path) -> set[str]:
    return {p.stem for p in package.glob("*.py")} - {"__init__"}


def test_the_architecture_page_lists_every_module_of_protocols():
    protocols = PACKAGE / "protocols"
    shared = {
        n.removesuffix(".py")
        for row in _doc_rows("| module | what it is |")
        for n in _ticked(row[0])
    }
    flat = _protocols_files(protocols) | {"__init__"}
    assert shared == flat - {c.rpartition(".")[2] for c in COMPAT}
    families = {p.parent.name for p in protocols.glob("*/__init__.py")}
    listed = {}
    for names, _, modules in _doc_rows("| family package | protocols | modules |"):
        for family in _ticked(names):
            listed[family.removesuffix("/")] = set(_ticked(modules))
    assert listed == {f: _protocols_files(protocols / f) for f in families}


def test_each_family_keeps_to_its_own_package():
    """A family's modules import shared modules and their own family's, never another family
    nor their own ``__init__``; a parser none of its family's driver, sim or set-up; a shared
    module no family (the old flat paths excepted: they re-export a family's names)."""
    prefix = "orientbridge.protocols."
    families = {
        m
        for m in MODULES
        if m.startswith(prefix) and m.count(".") == 2 and MODULES[m].name == "__init__.py"
    }

    def family(module):
        head = ".".join(module.split(".")[:3])
        return head if head in families else None

    wrong = []
    for module, targets in GRAPH.items():
        if not module.startswith(prefix) or module in COMPAT:
            continue
        mine = family(module)
        for target in targets:
            theirs = family(target)
            if mine is None and theirs is not None and module != "orientbridge.protocols":
                wrong.append(f"shared {module} -> {target}")
            elif mine and theirs and theirs != mine:
                wrong.append(f"{module} -> another family's {target}")
            elif mine and target == mine and module != mine:
                wrong.append(f"{module} -> its own package's face")
            elif (
                mine
                and mine == theirs
                and target.rpartition(".")[2] in ("driver", "sim", "setup")
                and GRAPH_PARSERS.get(module)
            ):
                wrong.append(f"parser {module} -> {target}")
    assert wrong == []


def _defines_a_parser(path: Path) -> bool:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return any(
        isinstance(node, ast.ClassDef) and node.name.endswith("Parser") for node in tree.body
    )


GRAPH_PARSERS = {name: _defines_a_parser(path) for name, path in MODULES.items()}
