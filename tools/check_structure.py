#!/usr/bin/env python3
"""Check the package structure of ``sea_hil/`` and ``drivers/`` (stdlib only, reads files).

Builds the import graph with ``ast`` and exits 1, one line per violation, on:

- ``circle``: any import circle. Every import counts: at module top, inside functions and
  under ``if TYPE_CHECKING:``. ``import a.b`` and ``from a import b`` (``b`` a submodule) are
  an edge to ``a.b`` only; ``from a import name`` (``name`` not a submodule) is an edge to
  ``a/__init__.py``. Relative imports are resolved.
- ``drivers-standalone``: anything in ``drivers/`` importing ``sea_hil`` (the reverse is fine).
- ``report-runtime``: ``sea_hil/report/`` importing ``sea_hil/runtime/`` or the reverse.
- ``pure``: ``sea_hil/model/``, ``control/``, ``safety/`` importing python-can, sockets,
  files or clocks (:data:`IMPURE`), calling ``open(``, or importing an in-tree module whose
  import pulls one of those in (parent ``__init__.py`` files included, as Python runs them).
- ``module-size``: a module over :data:`MAX_MODULE_LINES` lines.
- ``function-size``: a function over :data:`MAX_FUNCTION_LINES` lines (``def`` line to last
  line, docstring and nested functions included), except those in :data:`LONG_FUNCTIONS`.

When clean it prints a one-line summary (modules, edges, largest module and function).
The layering these rules enforce is described in ARCHITECTURE.md.

Usage: ``tools/check_structure.py [--root DIR]`` (default: the repository holding this file).
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

PACKAGES = ("sea_hil", "drivers")
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 80

PURE_PACKAGES = ("sea_hil.model", "sea_hil.control", "sea_hil.safety")
"""Pure math and logic: no CAN, sockets, files or clocks, directly or through what they import."""

IMPURE: dict[str, str] = {
    "can": "CAN (python-can)",
    "canopen": "CAN (canopen)",
    "socket": "sockets",
    "asyncio": "sockets",
    "selectors": "sockets",
    "os": "files",
    "io": "files",
    "pathlib": "files",
    "shutil": "files",
    "tempfile": "files",
    "time": "clocks",
    "datetime": "clocks",
}
"""Top-level modules the pure packages may not import, and what each stands for."""

LONG_FUNCTIONS: dict[tuple[str, str], str] = {
    ("sea_hil/model/sea.py", "SeaModel.step"): (
        "the plant's RK4 integrator, inlined for speed: it runs 10 substeps per control period "
        "and the bit-exact lockstep/sim equality depends on its exact arithmetic"
    ),
}
"""(path, qualified name) → why it may exceed MAX_FUNCTION_LINES. Keep this list short."""


@dataclass(frozen=True, slots=True)
class Edge:
    """One import statement's edge: ``source`` imports ``target`` at ``path:line``."""

    source: str
    target: str
    path: str
    line: int


@dataclass(frozen=True, slots=True)
class Violation:
    """One broken rule at ``path:line``."""

    path: str
    line: int
    rule: str
    message: str
    details: tuple[str, ...] = ()
    """Extra lines printed indented below the violation (e.g. every edge of a circle)."""

    def __str__(self) -> str:
        head = f"{self.path}:{self.line}: {self.rule}: {self.message}"
        return "\n".join([head, *(f"    {d}" for d in self.details)])


@dataclass(slots=True)
class Module:
    """One parsed ``.py`` file: its dotted name, path relative to the root, and syntax tree."""

    name: str
    path: str
    tree: ast.Module
    lines: int
    is_package: bool
    edges: list[Edge] = field(default_factory=list)
    external: list[Edge] = field(default_factory=list)
    """Imports of modules outside the checked packages (target = dotted name)."""


@dataclass(slots=True)
class Tree:
    """All modules of the checked packages and the import graph between them."""

    modules: dict[str, Module]
    packages: set[str]
    """Dotted names of every package directory (with or without ``__init__.py``)."""

    def edges(self) -> Iterator[Edge]:
        for module in self.modules.values():
            yield from module.edges


def module_name(rel: Path) -> tuple[str, bool]:
    """Dotted name of a file relative to the root, and whether it is a package ``__init__``."""
    parts = list(rel.with_suffix("").parts)
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def load_tree(root: Path, packages: Sequence[str] = PACKAGES) -> Tree:
    """Parse every ``.py`` file below ``root/<package>`` (raises SyntaxError, OSError)."""
    modules: dict[str, Module] = {}
    dirs: set[str] = set()
    for package in packages:
        base = root / package
        if not base.is_dir():
            continue
        for directory in [base, *sorted(p for p in base.rglob("*") if p.is_dir())]:
            if directory.name != "__pycache__":
                dirs.add(".".join(directory.relative_to(root).parts))
        for file in sorted(base.rglob("*.py")):
            rel = file.relative_to(root)
            text = file.read_text(encoding="utf-8")
            name, is_package = module_name(rel)
            tree = ast.parse(text, filename=str(rel))
            modules[name] = Module(name, rel.as_posix(), tree, len(text.splitlines()), is_package)
    result = Tree(modules, dirs)
    for module in modules.values():
        collect_imports(result, module)
    return result


def resolve_base(module: Module, level: int, target: str | None) -> str:
    """The absolute dotted name a (possibly relative) ``from`` import refers to."""
    if level == 0:
        return target or ""
    parts = module.name.split(".")
    if not module.is_package:
        parts = parts[:-1]
    if level > 1:
        parts = parts[: len(parts) - (level - 1)]
    base = ".".join(parts)
    if target:
        return f"{base}.{target}" if base else target
    return base


def collect_imports(tree: Tree, module: Module) -> None:
    """Fill ``module.edges`` (in-tree) and ``module.external`` from every import in its AST."""
    roots = {name.split(".")[0] for name in tree.packages}

    seen: set[tuple[str, int]] = set()

    def add(target: str, line: int) -> None:
        if (target, line) in seen:
            return  # `from a import b, c` with b, c names of a: one edge
        seen.add((target, line))
        edge = Edge(module.name, target, module.path, line)
        if target.split(".")[0] not in roots:
            module.external.append(edge)
        elif target in tree.modules:
            module.edges.append(edge)
        elif target in tree.packages:
            pass  # a namespace package (no __init__.py): importing it runs no code
        else:
            module.external.append(edge)  # an in-tree name that does not exist: reported

    for node in ast.walk(module.tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node.lineno)
        elif isinstance(node, ast.ImportFrom):
            base = resolve_base(module, node.level, node.module)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                if alias.name != "*" and (sub in tree.modules or sub in tree.packages):
                    add(sub, node.lineno)
                else:
                    add(base, node.lineno)


def in_package(name: str, package: str) -> bool:
    """Whether dotted ``name`` is ``package`` or inside it."""
    return name == package or name.startswith(package + ".")


def where(edge: Edge) -> str:
    return f"{edge.path}:{edge.line}"


# --- rules ----------------------------------------------------------------------------------


def strongly_connected(tree: Tree) -> list[list[str]]:
    """Tarjan's components of the in-tree graph that hold a circle (size > 1 or a self-edge)."""
    graph: dict[str, list[str]] = {name: [] for name in tree.modules}
    for edge in tree.edges():
        graph[edge.source].append(edge.target)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work: list[tuple[str, int]] = [(start, 0)]
        while work:
            node, i = work.pop()
            if i == 0:
                index[node] = low[node] = len(index)
                stack.append(node)
                on_stack.add(node)
            if i < len(graph[node]):
                work.append((node, i + 1))
                succ = graph[node][i]
                if succ not in index:
                    work.append((succ, 0))
                elif succ in on_stack:
                    low[node] = min(low[node], index[succ])
                continue
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component: list[str] = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1 or node in graph[node]:
                    found.append(sorted(component))
    return found


def shortest_circle(tree: Tree, members: list[str]) -> list[Edge]:
    """One shortest circle through ``members[0]`` using only edges inside the component."""
    inside = set(members)
    start = members[0]
    first: dict[tuple[str, str], Edge] = {}
    for edge in tree.edges():
        if edge.source in inside and edge.target in inside:
            first.setdefault((edge.source, edge.target), edge)
    came: dict[str, Edge] = {}
    queue = deque([start])
    while queue:
        node = queue.popleft()
        for (src, dst), edge in sorted(first.items()):
            if src != node:
                continue
            if dst == start:
                path = [edge]
                while path[0].source != start:
                    path.insert(0, came[path[0].source])
                return path
            if dst not in came:
                came[dst] = edge
                queue.append(dst)
    return []  # unreachable for a strongly connected component


def check_circles(tree: Tree) -> list[Violation]:
    found = []
    for members in strongly_connected(tree):
        circle = shortest_circle(tree, members)
        chain = " → ".join(f"{e.source} ({where(e)})" for e in circle) + f" → {members[0]}"
        inside = set(members)
        edges = sorted(
            {f"{e.source} → {e.target} ({where(e)})" for e in tree.edges()
             if e.source in inside and e.target in inside}
        )  # fmt: skip
        found.append(
            Violation(
                circle[0].path,
                circle[0].line,
                "circle",
                f"import circle of {len(members)} modules [{', '.join(members)}]: {chain}",
                ("edges inside the circle (cut one per loop):", *edges),
            )
        )
    return found


def check_directions(tree: Tree) -> list[Violation]:
    """``drivers`` never imports ``sea_hil``; ``report`` and ``runtime`` never each other."""
    found = []
    forbidden = (
        ("drivers", "sea_hil", "drivers-standalone", "drivers/ must not import sea_hil"),
        ("sea_hil.report", "sea_hil.runtime", "report-runtime", "report/ must not import runtime/"),
        ("sea_hil.runtime", "sea_hil.report", "report-runtime", "runtime/ must not import report/"),
    )
    for module in tree.modules.values():
        for edge in module.edges + module.external:
            for source, target, rule, text in forbidden:
                if in_package(edge.source, source) and in_package(edge.target, target):
                    found.append(Violation(edge.path, edge.line, rule, f"{text} ({edge.target})"))
    return found


def impure_import(edge: Edge) -> str | None:
    """What an external import stands for, when it is one the pure packages may not use."""
    return IMPURE.get(edge.target.split(".")[0])


def open_calls(module: Module) -> Iterator[int]:
    """Lines of calls to the builtin ``open`` (``open(...)`` or ``builtins.open(...)``)."""
    for node in ast.walk(module.tree):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        if (isinstance(func, ast.Name) and func.id == "open") or (
            isinstance(func, ast.Attribute)
            and func.attr == "open"
            and isinstance(func.value, ast.Name)
            and func.value.id == "builtins"
        ):
            yield node.lineno


def runs_on_import(tree: Tree, name: str) -> list[str]:
    """``name`` and the in-tree parent packages (with ``__init__.py``) importing it runs."""
    parts = name.split(".")
    parents = [".".join(parts[:i]) for i in range(1, len(parts))]
    return [p for p in parents if p in tree.modules] + [name]


def impurity_chain(tree: Tree, start: str) -> tuple[list[str], Edge] | None:
    """A shortest in-tree import chain from ``start`` to a module with an impure import."""
    came: dict[str, str] = {}
    queue = deque([start])
    seen = {start}
    while queue:
        node = queue.popleft()
        module = tree.modules[node]
        if node != start:
            for edge in module.external:
                if impure_import(edge):
                    chain = [node]
                    while chain[0] != start:
                        chain.insert(0, came[chain[0]])
                    return chain, edge
        for edge in module.edges:
            for nxt in runs_on_import(tree, edge.target):
                if nxt not in seen:
                    seen.add(nxt)
                    came[nxt] = node
                    queue.append(nxt)
    return None


def check_purity(tree: Tree) -> list[Violation]:
    found = []
    for module in tree.modules.values():
        if not any(in_package(module.name, p) for p in PURE_PACKAGES):
            continue
        for edge in module.external:
            what = impure_import(edge)
            if what:
                text = f"pure layer imports {edge.target} ({what})"
                found.append(Violation(edge.path, edge.line, "pure", text))
        for line in open_calls(module):
            found.append(Violation(module.path, line, "pure", "pure layer calls open() (files)"))
        for edge in module.edges:
            for target in runs_on_import(tree, edge.target):
                if any(in_package(target, p) for p in PURE_PACKAGES):
                    continue  # checked on its own
                hit = impurity_chain(tree, target)
                if hit is None:
                    continue
                chain, bad = hit
                text = (
                    f"pure layer imports {target}, which pulls in {bad.target} "
                    f"({impure_import(bad)}): {' → '.join(chain)} ({where(bad)})"
                )
                found.append(Violation(edge.path, edge.line, "pure", text))
                break
    return found


FunctionNode = ast.FunctionDef | ast.AsyncFunctionDef


def functions(tree: ast.AST, prefix: str = "") -> Iterator[tuple[str, FunctionNode, int]]:
    """(qualified name, node, length in lines) of every function, nested ones included."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            name = prefix + node.name
            yield name, node, (node.end_lineno or node.lineno) - node.lineno + 1
            yield from functions(node, name + ".<locals>.")
        elif isinstance(node, ast.ClassDef):
            yield from functions(node, prefix + node.name + ".")
        else:
            yield from functions(node, prefix)


def check_sizes(tree: Tree) -> list[Violation]:
    found = []
    for module in tree.modules.values():
        if module.lines > MAX_MODULE_LINES:
            text = f"{module.lines} lines (at most {MAX_MODULE_LINES})"
            found.append(Violation(module.path, 1, "module-size", text))
        for name, node, length in functions(module.tree):
            if length > MAX_FUNCTION_LINES and (module.path, name) not in LONG_FUNCTIONS:
                text = f"{name} is {length} lines (at most {MAX_FUNCTION_LINES})"
                found.append(Violation(module.path, node.lineno, "function-size", text))
    return found


def check_missing(tree: Tree) -> list[Violation]:
    """In-tree imports of modules that do not exist (a typo would otherwise hide an edge)."""
    roots = {name.split(".")[0] for name in tree.packages}
    return [
        Violation(edge.path, edge.line, "missing", f"imports {edge.target}, not in the tree")
        for module in tree.modules.values()
        for edge in module.external
        if edge.target.split(".")[0] in roots
    ]


def check(tree: Tree) -> list[Violation]:
    """Every rule's violations, sorted by place."""
    found = (
        check_circles(tree)
        + check_directions(tree)
        + check_purity(tree)
        + check_sizes(tree)
        + check_missing(tree)
    )
    return sorted(found, key=lambda v: (v.path, v.line, v.rule, v.message))


def summary(tree: Tree) -> str:
    """Modules, edges and the largest module and function of a tree."""
    n_edges = len({(e.source, e.target) for e in tree.edges()})
    text = f"{len(tree.modules)} modules, {n_edges} import edges"
    if tree.modules:
        big = max(tree.modules.values(), key=lambda m: (m.lines, m.path))
        text += f"; largest module {big.path} ({big.lines} lines)"
        sizes = [
            (length, m.path, name)
            for m in tree.modules.values()
            for name, _, length in functions(m.tree)
        ]
        longest = max(sizes, default=None)
        if longest:
            length, path, name = longest
            text += f"; longest function {path}:{name} ({length} lines)"
        else:
            text += "; no functions"
    return text


def main(argv: Sequence[str] | None = None) -> int:
    """Check the tree; 0 when clean, 1 on violations (printed one a line), 2 on bad usage."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument(
        "--root",
        type=Path,
        default=Path(__file__).resolve().parent.parent,
        help="repository root holding sea_hil/ and drivers/ (default: this file's repository)",
    )
    args = parser.parse_args(argv)
    root: Path = args.root
    if not any((root / p).is_dir() for p in PACKAGES):
        print(f"check_structure: neither of {', '.join(PACKAGES)} is below {root}", file=sys.stderr)
        return 2
    tree = load_tree(root)
    violations = check(tree)
    for violation in violations:
        print(violation)
    if violations:
        print(f"check_structure: {len(violations)} violation(s); {summary(tree)}")
        return 1
    print(f"check_structure: ok; {summary(tree)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
