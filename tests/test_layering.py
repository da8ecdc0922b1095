"""What may import what inside `unsnap` (DESIGN §1), read from the source with `ast`.

Every `import` and `from ... import` of every module under src/unsnap counts: at module
level, inside functions (the code imports lazily) and under `if TYPE_CHECKING:`. A module
belongs to one layer:

- common: `unsnap`, `unsnap.errors`, `unsnap.console`, `unsnap.compiled` (the numba
  wrapper of every kernel); anyone may import them;
- geometry, assembly, affordance, control: the math; perception: the camera and hand
  pipeline (held to the same rule);
- models: the published robot models (iiwa 14 kinematics and limits, the Hand-E's
  geometry, their bare MjSpec builders) that control's kinematics and the simulated cell
  share;
- contract: `unsnap.robots` and `unsnap.robots.base` (Robot/Gripper and their records):
  it imports nothing but common and geometry, so the math may use its value types
  (`ArmState`, `ArmLimits`) without reaching the simulator or hardware;
- cell: `unsnap.robots.cell`, the cell contract (`ArmMount`, `CellBackend`) that the session
  talks to: above models (an arm's default home pose is the iiwa's), below the backends;
- robots: everything else under `unsnap.robots` (sim/, kuka/, robotiq/, the cell file);
- teleop, viz, experiments;
- cli: `unsnap.cli` and every `cli.py` / `*_cli.py` module of a package (the `unsnap ...`
  commands). They wire the layers together, so they may import anything, and nothing but
  a CLI module imports them. This is how `teleop/teleop_cli.py` may start a method from
  `experiments` and open the viewer, and `affordance/grasp_cli.py` may run the simulator's
  grasp shake (`unsnap grasps --physics`).

`ALLOWED` says which other layers each layer may import; the order it encodes is
common <- geometry <- contract <- models <- assembly <- affordance, control; models <- cell;
math, perception, cell <- robots <- teleop <- viz, experiments <- cli (perception beside
the math). `KNOWN` lists the
imports that break it today, each with its reason (`KNOWN_CIRCLES` the circles); an entry
that no longer matches fails too, so the lists only shrink.

No import circles between modules: module-level and lazy imports both count (a lazy import
only delays the circle to the first call), `if TYPE_CHECKING:` imports do not (they never
run). Importing `a.b.c` also runs the packages `a` and `a.b`, so an import is an edge to
each of them too.
"""

from __future__ import annotations

import ast
import itertools
from dataclasses import dataclass
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PKG = SRC / "unsnap"

MATH = {"geometry", "assembly", "affordance", "control"}
BELOW_ROBOTS = MATH | {"perception", "models", "contract", "cell"}
ALLOWED: dict[str, set[str]] = {
    "common": set(),
    "geometry": set(),
    "contract": {"geometry"},
    "models": {"geometry", "contract"},
    "cell": {"geometry", "contract", "models"},
    "perception": {"geometry"},
    "assembly": {"geometry", "models"},
    "affordance": {"geometry", "assembly", "models", "contract"},
    "control": {"geometry", "assembly", "models", "contract"},
    "robots": BELOW_ROBOTS,
    "teleop": BELOW_ROBOTS | {"robots"},
    "viz": BELOW_ROBOTS | {"robots", "teleop"},
    "experiments": BELOW_ROBOTS | {"robots", "teleop"},
    "cli": set(),  # may import anything: see the module docstring
}
CONTRACT = {"unsnap.robots", "unsnap.robots.base"}

# (importing module, imported module): why it is still allowed.
KNOWN: dict[tuple[str, str], str] = {}
# Circles (their modules) still allowed, with the reason.
KNOWN_CIRCLES: dict[frozenset[str], str] = {}


@dataclass(frozen=True)
class Import:
    file: Path
    line: int
    source: str  # the importing module
    target: str  # the imported module (the deepest one that exists)
    text: str  # the import as written
    type_checking: bool

    def where(self) -> str:
        return f"{self.file.relative_to(SRC.parent)}:{self.line}: {self.text}"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES: dict[str, Path] = {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _deepest_module(name: str) -> str | None:
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports_of(module: str, path: Path, source: str | None = None) -> list[Import]:
    source = path.read_text(encoding="utf-8") if source is None else source
    tree = ast.parse(source, filename=str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: list[Import] = []

    def visit(node: ast.AST, type_checking: bool) -> None:
        for child in ast.iter_child_nodes(node):
            tc = type_checking
            if isinstance(node, ast.If) and child in node.body and _is_type_checking(node.test):
                tc = True
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    up = package.split(".")[: len(package.split(".")) - child.level + 1]
                    base = ".".join([*up, base] if base else up)
                names = [f"{base}.{a.name}" for a in child.names]
            else:
                visit(child, tc)
                continue
            for n in names:
                target = _deepest_module(n)
                if target is not None and n.split(".")[0] == "unsnap":
                    text = ast.get_source_segment(source, child) or ""
                    found.append(
                        Import(path, child.lineno, module, target, " ".join(text.split()), tc)
                    )

    visit(tree, False)
    return found


IMPORTS: list[Import] = [i for m, p in MODULES.items() for i in _imports_of(m, p)]


def layer(module: str) -> str:
    parts = module.split(".")
    if module in {"unsnap", "unsnap.errors", "unsnap.console", "unsnap.compiled"}:
        return "common"
    if parts[-1] == "cli" or parts[-1].endswith("_cli"):
        return "cli"
    if module in CONTRACT:
        return "contract"
    if module == "unsnap.robots.cell":
        return "cell"
    return parts[1]


def test_every_module_has_a_layer() -> None:
    unknown = sorted(m for m in MODULES if layer(m) not in ALLOWED)
    assert not unknown, f"modules outside every layer (add their package to ALLOWED): {unknown}"


def test_the_parser_sees_every_kind_of_import() -> None:
    source = """
from typing import TYPE_CHECKING
import unsnap.errors
from unsnap.models import iiwa
from . import hande
if TYPE_CHECKING:
    from unsnap.robots.base import ArmState
def f():
    class C:
        def g(self):
            from unsnap.robots.sim.sim import SimCell, NOT_A_MODULE
"""
    path = PKG / "models" / "example.py"
    found = {
        (i.target, i.type_checking) for i in _imports_of("unsnap.models.example", path, source)
    }
    assert found == {
        ("unsnap.errors", False),
        ("unsnap.models.iiwa", False),
        ("unsnap.models.hande", False),
        ("unsnap.robots.base", True),
        ("unsnap.robots.sim.sim", False),
    }


def test_what_may_import_what() -> None:
    bad: dict[str, None] = {}  # ordered, one line per import statement and module
    used: set[tuple[str, str]] = set()
    for imp in IMPORTS:
        src, dst = layer(imp.source), layer(imp.target)
        if src == dst or dst == "common" or src == "cli" or dst in ALLOWED[src]:
            continue
        if dst == "cli":
            why = "only a CLI module imports a CLI module"
        else:
            why = f"{src} may not import {dst}"
        if (imp.source, imp.target) in KNOWN:
            used.add((imp.source, imp.target))
            continue
        bad[f"{imp.where()}  ({why})"] = None
    stale = sorted(set(KNOWN) - used)
    assert not bad, "imports against DESIGN §1:\n" + "\n".join(bad)
    assert not stale, f"KNOWN entries that match no import any more (delete them): {stale}"


def _edges() -> dict[str, dict[str, Import]]:
    graph: dict[str, dict[str, Import]] = {m: {} for m in MODULES}
    for imp in IMPORTS:
        if imp.type_checking:
            continue
        parts = imp.target.split(".")
        for k in range(1, len(parts) + 1):
            dst = ".".join(parts[:k])
            if dst != imp.source and dst in MODULES and not imp.source.startswith(dst + "."):
                graph[imp.source].setdefault(dst, imp)
    return graph


def _cycles(graph: dict[str, dict[str, Import]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def _shortest_circle(graph: dict[str, dict[str, Import]], comp: list[str]) -> list[str]:
    """The shortest circle from comp[0] back to itself inside the component (BFS)."""
    start, members = comp[0], set(comp)
    came: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in graph[v]:
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(came[path[-1]])
                    return [*reversed(path), start]
                if w in members and w not in came:
                    came[w] = v
                    nxt.append(w)
        frontier = nxt
    raise AssertionError(f"no circle through {start}")


def test_no_import_circles() -> None:
    graph = _edges()
    msgs = []
    found = {frozenset(c) for c in _cycles(graph)}
    stale = sorted(sorted(c) for c in set(KNOWN_CIRCLES) - found)
    for comp in _cycles(graph):
        if frozenset(comp) in KNOWN_CIRCLES:
            continue
        path = _shortest_circle(graph, comp)
        lines = [f"    {graph[a][b].where()}  (-> {b})" for a, b in itertools.pairwise(path)]
        msgs.append(
            f"{' -> '.join(path)} ({len(comp)} modules in its component):\n" + "\n".join(lines)
        )
    assert not msgs, "import circles:\n" + "\n".join(msgs)
    assert not stale, f"KNOWN_CIRCLES entries that are no circle any more (delete them): {stale}"
