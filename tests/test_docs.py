"""Every citation of the facts document resolves, and the document's references into the repository exist.

The code, notebooks, parameter files and docs cite ``docs/original-implementation.md`` as "facts §1.6",
"facts 4.4", "§6.1-6.2", "facts 2.3, 9.2 item 5" or "facts §7.3, 'Manual runs'". The document's headings
have the form ``## §N Title`` or ``### §N.M Title`` (any Markdown heading level, the § number first); the
items of its §9 are bold labels ``**Item N.**``. A citation resolves when its § is a heading, its item
is a label inside that section, and its quoted name occurs inside that section.
"""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FACTS = ROOT / "docs" / "original-implementation.md"
#: Trees and files whose text may cite the facts document.
SCANNED = ("sarl_lib", "notebooks", "tests", "benchmarks", "params", "docs", "mk", "README.md", "Makefile")
SUFFIXES = {".py", ".ipynb", ".md", ".yaml", ".yml", ".urdf", ".txt", ".mk", ".cfg", ".toml", ""}
SKIP_DIRS = {"__pycache__", ".ipynb_checkpoints", ".venv", ".cache"}
#: This file's made-up citations exercise the parser; they are not citations of the document.
SELF = Path(__file__).resolve()

NUM = r"\d+(?:\.\d+)*"
HEADING = re.compile(rf"^#{{1,6}}[ \t]+§({NUM})(?![.\d])", re.M)
#: Where a citation starts: the sign, the word "facts" before a number, or the document's name.
ANCHOR = re.compile(
    rf"§[ \t]?({NUM})|\bfacts[ \t]+({NUM})"
    rf"|original-implementation(?:\.md)?,?[ \t]+section[ \t]+({NUM})",
    re.I,
)
#: What may follow a cited number: an item, a range end, one more dotted number, a quoted name.
ITEM = re.compile(r",?[ \t]*items?[ \t]+(\d+)", re.I)
RANGE = re.compile(r"[ \t]*[-–][ \t]*(\d+\.\d+)(?![.\d])")
MORE = re.compile(r"[ \t]*,[ \t]*(\d+\.\d+)(?![.\d])")
NAME = re.compile(r",[ \t]+[\"'“‘]([A-Za-z][^\"'”’\n]{1,40})[\"'”’]")


def citations(text: str) -> list[tuple[int, str, str | None, str | None]]:
    """``(offset, section, item, name)`` of every citation in ``text``; item and name may be None."""
    out = []
    for m in ANCHOR.finditer(text):
        section, pos = next(g for g in m.groups() if g is not None), m.end()
        out.append([m.start(), section, None, None])
        while True:
            for pattern in (ITEM, RANGE, MORE, NAME):
                follow = pattern.match(text, pos)
                if follow:
                    break
            else:
                break
            if pattern is ITEM:
                out[-1][2] = follow.group(1)
            elif pattern is NAME:
                out[-1][3] = follow.group(1)
            else:
                out.append([follow.start(1), follow.group(1), None, None])
            pos = follow.end()
    return [tuple(c) for c in out]


def sections(doc: str) -> dict[str, str]:
    """§ number -> the text from its heading up to the next § heading."""
    heads = list(HEADING.finditer(doc))
    ends = [h.start() for h in heads[1:]] + [len(doc)]
    return {h.group(1): doc[h.start() : end] for h, end in zip(heads, ends)}


def unresolved(cites, secs: dict[str, str]) -> list[str]:
    """Why each citation that does not resolve fails (empty when all do)."""
    bad = []
    for _, section, item, name in cites:
        body = secs.get(section)
        if body is None:
            bad.append(f"§{section} is not a heading")
        elif item is not None and f"**Item {item}.**" not in body:
            bad.append(f"§{section} has no **Item {item}.**")
        elif name is not None and name.lower() not in body.lower():
            bad.append(f"§{section} does not contain {name!r}")
    return bad


def texts():
    """``(label, text)`` of every scanned file; a notebook gives one text per cell."""
    for entry in SCANNED:
        top = ROOT / entry
        files = (
            [top]
            if top.is_file()
            else sorted(p for p in top.rglob("*") if p.is_file())
            if top.is_dir()
            else []
        )
        for path in files:
            rel = path.relative_to(ROOT)
            if SKIP_DIRS & set(rel.parts) or path.suffix not in SUFFIXES or path.resolve() == SELF:
                continue
            try:
                text = path.read_text(encoding="utf-8")
            except UnicodeDecodeError:
                continue
            if path.suffix == ".ipynb":
                for i, cell in enumerate(json.loads(text)["cells"]):
                    yield f"{rel} cell {i}", "".join(cell["source"])
            else:
                yield str(rel), text


def _where(label: str, text: str, offset: int) -> str:
    return f"{label}:{text.count(chr(10), 0, offset) + 1}"


@pytest.fixture(scope="module")
def doc() -> str:
    return FACTS.read_text(encoding="utf-8")


def test_parser_reads_every_citation_form():
    text = (
        '(facts §6.1-6.2) facts 2.3, 9.2 item 5; (facts §9.5, item 14) (facts §0, "manual variants") '
        "§0, §2; facts 4.4\n(original-implementation.md section 10.1) facts 0: viapoint_single "
        "(Section 6-3-1) 12 facts, 2 sections"
    )
    got = [c[1:] for c in citations(text)]
    assert got == [
        ("6.1", None, None),
        ("6.2", None, None),
        ("2.3", None, None),
        ("9.2", "5", None),
        ("9.5", "14", None),
        ("0", None, "manual variants"),
        ("0", None, None),
        ("2", None, None),
        ("4.4", None, None),
        ("10.1", None, None),
        ("0", None, None),
    ]


def test_checker_reports_what_is_missing():
    secs = sections("# Title\n\n## §1 One\n\n### §1.2 Two\n- **Item 3.** text\n**Manual runs**\n")
    assert set(secs) == {"1", "1.2"}
    cites = citations(
        'facts §1.2 item 3, facts §1.2, "Manual runs" §1 §1.3 §1.2 item 4 (facts §1, "nowhere")'
    )
    assert unresolved(cites, secs) == [
        "§1.3 is not a heading",
        "§1.2 has no **Item 4.**",
        "§1 does not contain 'nowhere'",
    ]


def test_every_citation_resolves(doc):
    secs = sections(doc)
    missing, n_cites, cited_from = [], 0, set()
    for label, text in texts():
        for cite in citations(text):
            n_cites += 1
            cited_from.add(label.split("/")[0])
            for why in unresolved([cite], secs):
                missing.append(f"{_where(label, text, cite[0])}: {why}")
    assert not missing, "citations of docs/original-implementation.md that do not resolve:\n" + "\n".join(
        missing
    )
    # the scan itself works: the library and the notebooks do cite the document
    assert {"sarl_lib", "notebooks"} <= cited_from, (n_cites, cited_from)


def test_headings_unique_with_parents(doc):
    numbers = [h.group(1) for h in HEADING.finditer(doc)]
    assert numbers, "no '## §N Title' headings in docs/original-implementation.md"
    assert len(numbers) == len(set(numbers)), sorted(n for n in numbers if numbers.count(n) > 1)
    orphans = [n for n in numbers if "." in n and n.rsplit(".", 1)[0] not in numbers]
    assert not orphans, f"sections without their parent heading: {orphans}"


def _top_level_names(path: Path) -> dict[str, set[str]]:
    """Names bound at module level -> the names bound in their body (for classes), from the source."""
    names: dict[str, set[str]] = {}
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            names[node.name] = set()
        elif isinstance(node, ast.ClassDef):
            names[node.name] = {
                n.name for n in node.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
            }
            names[node.name] |= {
                t.id
                for n in node.body
                if isinstance(n, (ast.Assign, ast.AnnAssign))
                for t in (n.targets if isinstance(n, ast.Assign) else [n.target])
                if isinstance(t, ast.Name)
            }
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            for t in node.targets if isinstance(node, ast.Assign) else [node.target]:
                names.update({n.id: set() for n in ast.walk(t) if isinstance(n, ast.Name)})
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update({(a.asname or a.name).split(".")[0]: set() for a in node.names})
    return names


def _resolve(dotted: str) -> str | None:
    """None if ``sarl_lib.a.b.C.m`` names a module and (optionally) a top-level name and a class member."""
    parts, path = dotted.split("."), ROOT
    for i, part in enumerate(parts):
        if (path / part).is_dir():
            path = path / part
            continue
        if (path / f"{part}.py").is_file():
            rest, path = parts[i + 1 :], path / f"{part}.py"
            break
        return f"no module {'.'.join(parts[: i + 1])}" if i else "not a package"
    else:
        return None  # a package (regular or namespace)
    if not rest:
        return None
    names = _top_level_names(path)
    if rest[0] not in names:
        return f"{'.'.join(parts[: len(parts) - len(rest)])} defines no {rest[0]}"
    if len(rest) > 1 and names[rest[0]] and rest[1] not in names[rest[0]]:
        return f"{rest[0]} has no member {rest[1]}"
    return None


def _defined_names() -> set[str]:
    """Every name the library defines or uses as a key: functions and their arguments, classes, assigned names
    and attributes, identifier-like string constants; plus the keys of the parameter files."""
    names: set[str] = set()
    for path in (ROOT / "sarl_lib").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                names.add(node.name)
            elif isinstance(node, ast.arg):
                names.add(node.arg)
            elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                names.add(node.id)
            elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
                names.add(node.attr)
            elif isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value.isidentifier():
                names.add(node.value)
    for path in (ROOT / "params").rglob("*.yaml"):
        names |= set(re.findall(r"^[ \t]*([A-Za-z_]\w*):", path.read_text(encoding="utf-8"), re.M))
    return names


def test_names_of_the_project_notes_exist(doc):
    """Every identifier in a backtick span of a "For this project" note is defined in sarl_lib or params/."""
    defined, problems = _defined_names(), []
    for note in re.findall(r"^For this project:.*?(?=\n[ \t]*\n|\Z)", doc, re.S | re.M):
        for span in re.findall(r"`([^`]+)`", note):
            if "/" in span:
                continue  # a path: test_names_and_paths_of_the_project_exist
            span = re.sub(r"\bsarl_lib(?:\.\w+)+", " ", span)  # dotted names: resolved there too
            span = re.sub(r"\"[^\"]*\"|'[^']*'", " ", span)
            key = re.match(r"^\s*(\w+):\s", span)
            for name in [key.group(1)] if key else re.findall(r"\b[A-Za-z_]\w*", span):
                if name not in defined and name not in {"True", "False", "None"}:
                    problems.append(f"{name} (in `{span.strip()}`)")
    assert not problems, (
        "names in docs/original-implementation.md that the project does not define:\n" + "\n".join(problems)
    )


def test_names_and_paths_of_the_project_exist(doc):
    """What the document's 'For this project' notes name in the repository is there."""
    problems = []
    for dotted in sorted(set(re.findall(r"\bsarl_lib(?:\.\w+)+", doc))):
        why = _resolve(dotted)
        if why:
            problems.append(f"{dotted}: {why}")
    for rel in sorted(
        set(re.findall(r"`((?:sarl_lib|params|tests|docs|notebooks|benchmarks)/[^`\s]+)`", doc))
    ):
        if not any(ROOT.glob(rel)):
            problems.append(f"{rel}: no such file")
    assert not problems, "docs/original-implementation.md names what does not exist:\n" + "\n".join(problems)
