"""The architecture as a test: imports follow the layer order of docs/design.md, no import cycles, and no
module or function grows past the size a reader takes in at once.

The layer order is read from the ```layers block of docs/design.md (one line per layer, lowest first:
``name: module-or-package ...``). A module may import from its own layer or any lower one; the graph of
imports between sarl_lib modules (lazy imports inside functions included) must have no cycle.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from sarl_lib import paths

DESIGN = paths.ROOT / "docs" / "design.md"
# Counted on ruff-formatted code, which puts one argument per line once a call passes 110 columns: the
# hand-wrapped code had 500 / 60, and the format added about a fifth to every module.
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 75
#: Functions allowed past MAX_FUNCTION_LINES, with the reason (keep this short).
FUNCTION_EXCEPTIONS: dict[str, str] = {}


def layer_order(text: str | None = None) -> dict[str, int]:
    """``{top-level name: layer index}`` from the ```layers block of docs/design.md."""
    text = DESIGN.read_text() if text is None else text
    block = re.search(r"```layers\n(.*?)```", text, re.S)
    assert block, "docs/design.md has no ```layers block"
    order = {}
    for rank, line in enumerate(l for l in block.group(1).splitlines() if l.strip()):
        _, names = line.split(":", 1)
        for name in names.split():
            order[name] = rank
    return order


def modules(lib: Path = paths.LIB) -> dict[str, Path]:
    """``{dotted name relative to sarl_lib: file}`` for every module of the package."""
    out = {}
    for path in sorted(lib.rglob("*.py")):
        rel = path.relative_to(lib).with_suffix("").parts
        if rel[-1] == "__init__":
            rel = rel[:-1]
        out[".".join(rel)] = path
    return out


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """sarl_lib modules (dotted, relative) that ``path`` imports anywhere in its source."""
    is_pkg = path.name == "__init__.py"
    package = name.split(".") if is_pkg else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name[len("sarl_lib.") :] for a in node.names if a.name.startswith("sarl_lib.")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                prefix = ".".join([*base, *([node.module] if node.module else [])])
            elif node.module == "sarl_lib" or (node.module or "").startswith("sarl_lib."):
                prefix = node.module[len("sarl_lib.") :] if node.module != "sarl_lib" else ""
            else:
                continue
            targets = [f"{prefix}.{a.name}".strip(".") for a in node.names] + ([prefix] if prefix else [])
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def graph() -> dict[str, set[str]]:
    mods = modules()
    return {name: imports(name, path, set(mods)) for name, path in mods.items() if name}


def layer_of(name: str, order: dict[str, int]) -> int:
    top = name.split(".")[0]
    assert top in order, f"sarl_lib.{name} is in no layer of docs/design.md: add it to the ```layers block"
    return order[top]


def violations(g: dict[str, set[str]], order: dict[str, int]) -> list[str]:
    return sorted(
        f"sarl_lib.{a} (layer {layer_of(a, order)}) imports sarl_lib.{b} (layer {layer_of(b, order)})"
        for a, targets in g.items()
        for b in targets
        if layer_of(b, order) > layer_of(a, order)
    )


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def test_every_import_follows_the_layer_order():
    found = violations(graph(), layer_order())
    assert not found, "imports against the layer order:\n" + "\n".join(found)


def test_no_import_cycle():
    found = cycles(graph())
    assert not found, f"import cycles: {found}"


def test_the_check_catches_an_import_against_the_order_and_a_cycle():
    order = layer_order()
    g = graph()
    high = next(m for m in sorted(g) if layer_of(m, order) == max(order.values()))
    bad = {**g, "config": g["config"] | {high}}  # a base module importing the report
    assert violations(bad, order) and not violations(g, order)
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize("name", sorted(modules()))
def test_module_size(name):
    lines = len(modules()[name].read_text().splitlines())
    assert lines <= MAX_MODULE_LINES, (
        f"sarl_lib.{name} has {lines} lines (limit {MAX_MODULE_LINES}): split it"
    )


def test_function_size():
    long = []
    for name, path in modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                qual = f"{name}.{node.name}"
                if n > MAX_FUNCTION_LINES and qual not in FUNCTION_EXCEPTIONS:
                    long.append(f"sarl_lib.{qual}: {n} lines")
    assert long == [], f"functions over {MAX_FUNCTION_LINES} lines: {long}"
