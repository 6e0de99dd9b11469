"""One home per idea, by name: imports at the top under the module's own name, no retired names.

The rules (docs/design.md, "One home per idea"):

- a ``sarl_lib`` module is imported at module level, never inside a function;
- a late (in-function) import is only for a heavy optional package of :data:`LATE_ALLOWED`, with its
  reason in a comment on the line above it or at the end of the line;
- a ``sarl_lib`` module is never imported under another module's name (``import ... as``), in the library,
  the tests, the benchmarks or the notebooks;
- no retired name (:data:`RETIRED`) appears in code, notebooks or docs;
- every dotted ``sarl_lib.x.y`` name in the README, ``docs/`` and the notebooks names a module (and a
  top-level name of it) that exists;
- an idea has one definition: :data:`ONE_DEFINITION` names, and writes that replace a file go through
  ``files.atomic_write``.
"""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import pytest
from test_docs import _resolve

ROOT = Path(__file__).resolve().parents[1]
LIB = ROOT / "sarl_lib"

#: Packages a function may import late, and why late is worth it.
LATE_ALLOWED = {
    "pybullet": "starts a physics client library on import; only the simulating processes need it",
    "cvxpy": "about a second to import; only the box-constrained steps need it",
    "jinja2": "only the index page needs it",
    "playwright": "only the browser tests and benchmarks need it",
    "papermill": "about a second to import; only the notebook executor needs it",
    "nbformat": "only the notebook executor and the page converter need it",
    "nbconvert": "about a second to import; only the page converter needs it",
    "turbohtml": "nbconvert's HTML sanitiser; only the page converter needs it",
    "dask": "only a run with a scheduler address needs it",
    "IPython": "only a running kernel has it to display with",
    "ipywidgets": "only a running kernel draws widgets",
}

#: Names that left the project, and what replaced them.
RETIRED = {
    r"\bimport .*\bas experiments\b": "from sarl_lib.runs import trials",
    r"\bexperiments\.(?!ipynb)\w": "the module's own name (trials, measures, report.tables)",
    r"\bas plotting\b": "sarl_lib.figures.trajectories, by its name",
    r"\bplotting\.(?!py\b)\w": "sarl_lib.figures.trajectories, by its name",
    r"\breward_plots\b": "the figures module that draws it, by its name",
    r"\bas ch8\b": "sarl_lib.runs.chapter8, by its name",
    r"\bas _cache\b": "sarl_lib.runs.cache, by its name",
    r"\b_plain\b": "sarl_lib.files.plain",
    r"\bRESULT_ROWS\b": "report.tables.thesis_rows",
    r"\bcomparison_table\b": "report.tables.beside_thesis",
    r"\bsarl_lib\.params\b": "sarl_lib.runs.params",
    r"\bsarl_lib\.runs\.tables\b": "sarl_lib.report.tables",
    r"\bsarl_lib\.figures\.reward\b": "the figures module that draws it",
    r"\bsarl_lib\.figures\.chapter8\b": "a figures module named by what it draws",
    r"\bsarl_lib\.sim\.(?:floor|runlog)\b": "sarl_lib.runs (run accounting)",
    r"\bgp_max_iter = 99\b": "LearnerConfig.gp_max_evals",
    r"\.rated\b": "Learner.queries and Learner.rollouts (records by attribute)",
    r"\[\"validation_traj\"\]|\bdict\(q\)": "the record's attribute (Validation.traj, RatedQuery.value)",
}

#: Ideas with one home: a function of this name is defined once in sarl_lib.
ONE_DEFINITION = ("learning_curves", "atomic_write", "markdown_table", "save_table", "beside_thesis")

SKIP = {"__pycache__", ".ipynb_checkpoints"}


def _files(*suffixes: str, trees=("sarl_lib", "tests", "benchmarks", "notebooks")) -> list[Path]:
    out = []
    for tree in trees:
        base = ROOT / tree
        paths = [base] if base.is_file() else base.rglob("*")
        out += [p for p in paths if p.suffix in suffixes and not SKIP & set(p.relative_to(ROOT).parts)]
    return sorted(out)


def _code_cells(path: Path) -> str:
    nb = json.loads(path.read_text(encoding="utf-8"))
    return "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")


def _python(path: Path) -> str:
    """The Python source of a module, or the code cells of a notebook (IPython magics blanked)."""
    if path.suffix == ".ipynb":
        return re.sub(r"^\s*[%!].*$", "", _code_cells(path), flags=re.M)
    return path.read_text(encoding="utf-8")


def late_imports(source: str) -> list[tuple[int, str, bool]]:
    """``(line, module, has_reason_comment)`` of every import inside a function body."""
    lines, out = source.splitlines(), []
    for fn in ast.walk(ast.parse(source)):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                mods = ["." * node.level + (node.module or "")]
            else:
                continue
            # the reason comment may stand above a block of imports
            k = node.lineno - 2
            while k >= 0 and lines[k].strip().startswith(("import ", "from ")):
                k -= 1
            reason = (k >= 0 and lines[k].strip().startswith("#")) or "#" in lines[node.lineno - 1]
            out += [(node.lineno, m, reason) for m in mods]
    return sorted(set(out))


def renamed_imports(source: str) -> list[tuple[int, str, str]]:
    """``(line, imported, alias)`` of every sarl_lib module or name imported under another name."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, a.asname) for a in node.names if a.name.startswith("sarl_lib")]
        elif isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("sarl_lib")):
            out += [(node.lineno, f"{node.module}.{a.name}", a.asname) for a in node.names]
    return [(n, name, alias) for n, name, alias in out if alias and alias != name.rpartition(".")[2]]


def _is_own(module: str) -> bool:
    return module.startswith(".") or module.split(".")[0] == "sarl_lib"


def test_no_sarl_lib_module_is_imported_inside_a_function():
    found = [
        f"{p.relative_to(ROOT)}:{line}: {mod}"
        for p in _files(".py", trees=("sarl_lib",))
        for line, mod, _ in late_imports(_python(p))
        if _is_own(mod)
    ]
    assert not found, "sarl_lib imported inside functions (import it at the top):\n" + "\n".join(found)


def test_late_imports_are_heavy_optional_packages_with_a_reason():
    found = []
    for p in _files(".py", trees=("sarl_lib",)):
        for line, mod, reason in late_imports(_python(p)):
            if _is_own(mod):
                continue
            if mod.split(".")[0] not in LATE_ALLOWED:
                found.append(f"{p.relative_to(ROOT)}:{line}: {mod} is not a heavy optional package")
            elif not reason:
                found.append(f"{p.relative_to(ROOT)}:{line}: late import of {mod} without a reason comment")
    assert not found, "\n".join(found)


def test_no_sarl_lib_module_under_another_name():
    found = [
        f"{p.relative_to(ROOT)}:{line}: {name} as {alias}"
        for p in _files(".py", ".ipynb")
        for line, name, alias in renamed_imports(_python(p))
    ]
    assert not found, "sarl_lib imported under another name:\n" + "\n".join(found)


def _text_of(path: Path) -> str:
    if path.suffix == ".ipynb":
        nb = json.loads(path.read_text(encoding="utf-8"))
        return "\n".join("".join(c["source"]) for c in nb["cells"])
    return path.read_text(encoding="utf-8")


def test_no_retired_name():
    own = Path(__file__).resolve()
    paths = _files(
        ".py",
        ".ipynb",
        ".md",
        ".yaml",
        ".mk",
        trees=("sarl_lib", "tests", "benchmarks", "notebooks", "docs", "params", "mk", "README.md"),
    )
    found = []
    for p in paths:
        if p.resolve() == own:
            continue
        for i, line in enumerate(_text_of(p).splitlines(), 1):
            for pattern, instead in RETIRED.items():
                if re.search(pattern, line):
                    found.append(f"{p.relative_to(ROOT)}:{i}: {line.strip()[:80]!r} (use {instead})")
    assert not found, "retired names:\n" + "\n".join(found)


def test_the_checks_catch_what_they_forbid():
    src = (
        "import os\nfrom sarl_lib.runs import trials as experiments\n"
        "def f():\n    from sarl_lib import gp\n    import pandas\n"
        "    # late: the reason\n    import pybullet\n"
    )
    assert renamed_imports(src) == [(2, "sarl_lib.runs.trials", "experiments")]
    assert late_imports(src) == [(4, "sarl_lib", False), (5, "pandas", False), (7, "pybullet", True)]
    assert renamed_imports("from sarl_lib.runs import trials\nfrom sarl_lib import gp as gp\n") == []
    assert any(re.search(p, "from sarl_lib.runs import trials as experiments") for p in RETIRED)


@pytest.mark.parametrize("name", ONE_DEFINITION)
def test_an_idea_is_defined_once(name):
    homes = [
        f"{p.relative_to(ROOT)}:{node.lineno}"
        for p in _files(".py", trees=("sarl_lib",))
        for node in ast.walk(ast.parse(_python(p)))
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name == name
    ]
    assert len(homes) == 1, f"{name} is defined in {len(homes)} places: {homes}"


def test_one_welch_test():
    homes = sorted(
        {
            str(p.relative_to(ROOT))
            for p in _files(".py", trees=("sarl_lib",))
            for node in ast.walk(ast.parse(_python(p)))
            if isinstance(node, ast.FunctionDef) and "welch" in node.name.lower()
        }
    )
    assert len(homes) == 1, f"Welch tests in {homes}: keep one module"


def test_files_are_replaced_only_by_the_atomic_writer():
    """``os.replace`` / ``mkstemp`` appear in sarl_lib/files.py alone: every write goes through it."""
    found = [
        f"{p.relative_to(ROOT)}:{i}"
        for p in _files(".py", trees=("sarl_lib",))
        if p != LIB / "files.py"
        for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        if re.search(r"\bos\.(?:replace|rename)\(|\bmkstemp\(|NamedTemporaryFile\(", line)
    ]
    assert not found, "files replaced outside files.atomic_write:\n" + "\n".join(found)


def test_dotted_names_on_the_pages_exist():
    """A ``sarl_lib.a.b`` on a page (README, docs/, notebooks, docstrings) names a real module."""
    pages = _files(".md", ".ipynb", ".py", trees=("README.md", "docs", "notebooks", "sarl_lib"))
    found = []
    for p in pages:
        for dotted in sorted(set(re.findall(r"\bsarl_lib(?:\.\w+)+", _text_of(p)))):
            if dotted.endswith((".py", ".md", ".j2", ".urdf")):
                continue
            why = _resolve(dotted)
            if why:
                found.append(f"{p.relative_to(ROOT)}: {dotted}: {why}")
    assert not found, "names that do not exist:\n" + "\n".join(found)
