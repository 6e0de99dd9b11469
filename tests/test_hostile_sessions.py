"""A hostile session file: its text reaches no page as markup.

Text quoted from a file (a session's bytes in a refusal, file and rater names) is escaped before it becomes
Markdown (:func:`sarl_lib.report.untrusted.markdown_text`), and the notebook pages are converted with a
sanitiser (:func:`sarl_lib.report.pages.clean_html`). The browser test (``tests/test_report_browser.py``)
opens every page of a report built with such files.
"""

from __future__ import annotations

import random
from html.parser import HTMLParser
from pathlib import Path

import nbformat
import pytest
from conftest import HOSTILE
from nbconvert.filters.markdown import markdown2html
from test_report import fake_record

from sarl_lib.rating.records import NAME_PATTERN
from sarl_lib.report import chapter6, pages, tables
from sarl_lib.report.untrusted import markdown_text

#: Texts a file can hold (file names hold anything but "/" and NUL; newlines are refused elsewhere).
TEXTS = (
    *HOSTILE.values(),
    "a & b \"c\" <d> 'e'",
    "<script>alert(1)</script>",
    "`code` *em* **strong** | cell | \\[x\\] under_score",
    "<a href='javascript:alert(1)'>x</a> [a](http://example.com) <http://example.com>",
    "&lt;img src=x onerror=alert(1)&gt; &amp; &#60;",
)


class Parsed(HTMLParser):
    """The tags (with their attributes) and the text of an HTML fragment."""

    def __init__(self, html: str):
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict]] = []
        self.text = ""
        self.feed(html)
        self.close()

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    def handle_data(self, data):
        self.text += data


# -- the one helper for Markdown-safe text ------------------------------------------------------------------
@pytest.mark.parametrize("text", TEXTS)
def test_text_from_a_file_renders_as_that_text_and_no_markup(text):
    parsed = Parsed(markdown2html(markdown_text(text)))
    assert [t for t, _ in parsed.tags] == ["p"], parsed.tags
    assert parsed.text.strip() == text


def test_line_breaks_become_spaces_and_form_no_block():
    parsed = Parsed(markdown2html("before " + markdown_text("a\n# heading\n\n<img src=x onerror=alert(1)>")))
    assert [t for t, _ in parsed.tags] == ["p"] and "# heading <img" in parsed.text


def test_every_valid_session_name_is_unchanged():
    rng = random.Random(0)
    alphabet = "abcXYZ019_.-"
    names = [
        "alice",
        "bob_2",
        "a.b-c",
        "Z9.x_y-",
        *("a" + "".join(rng.choices(alphabet, k=12)) for _ in range(200)),
    ]
    for name in names:
        assert NAME_PATTERN.fullmatch(name)
        assert markdown_text(f"{name}.jsonl") == f"{name}.jsonl"


def test_the_notes_of_a_run_are_text_in_what_it_shows():
    notes = tuple(f"{t}.jsonl: not used ({t})" for t in TEXTS)
    html = markdown2html(chapter6.run_shows(fake_record("viapoint_human", n=1), notes))
    parsed = Parsed(html)
    assert {t for t, _ in parsed.tags} <= {"p", "strong", "code", "ul", "li", "em"}, parsed.tags
    assert all(not attrs for _, attrs in parsed.tags)
    for text in TEXTS:
        assert text in parsed.text


def test_the_caption_names_the_sessions_as_before_and_escapes_any_other_name():
    record = fake_record("viapoint_human", n=1, source="human")
    record["methods"]["single"]["sessions"] = ["alice.jsonl"]
    record["methods"]["multi"]["sessions"] = ["bob_2.jsonl"]
    caption = tables.table_caption(record)
    assert "Human expert: recorded sessions alice.jsonl, bob_2.jsonl (ratings/)." in caption
    record["methods"]["multi"]["sessions"] = [f"{HOSTILE['name']}.jsonl"]
    parsed = Parsed(markdown2html(tables.table_caption(record)))
    assert {t for t, _ in parsed.tags} <= {"p", "code"} and f"{HOSTILE['name']}.jsonl" in parsed.text


# -- the pages' sanitiser -----------------------------------------------------------------------------------
def test_the_sanitiser_keeps_the_pages_markup_and_drops_scripts():
    kept = (
        "<h2 id='x'>T<a class='anchor-link' href='#x'>¶</a></h2><p>PI<sup>BB</sup> <code>a</code> "
        "<em>e</em> <strong>s</strong><br></p><table class='dataframe'><thead><tr style='text-align: right;'>"
        "<th colspan='2'>h</th></tr></thead><tbody><tr><td>1</td></tr></tbody></table>"
        "<div class='highlight'><pre><span class='kn'>import</span></pre></div><ul><li>i</li></ul>"
        "<a href='https://example.com/p'>link</a>"
    )
    clean = pages.clean_html(kept)
    assert [t for t, _ in Parsed(clean).tags] == [t for t, _ in Parsed(kept).tags]
    assert 'id="x"' in clean and 'href="#x"' in clean and 'colspan="2"' in clean
    hostile = (
        "<img src=x onerror=alert(1)><script>alert(2)</script><style>body{display:none}</style>"
        "<a href='javascript:alert(3)'>a</a><div onclick='alert(4)'>d</div><iframe src='x'></iframe>"
        "<svg onload='alert(5)'></svg><form action='x'><input></form>"
    )
    parsed = Parsed(pages.clean_html(hostile))
    assert {t for t, _ in parsed.tags} <= {"a", "div"}, parsed.tags
    assert all(not attrs for _, attrs in parsed.tags), parsed.tags
    assert "alert(2)" not in parsed.text and "display:none" not in parsed.text
    assert "<img src" in parsed.text, "a tag that is not kept is shown as text"


def _notebook(path: Path) -> Path:
    """An executed notebook whose outputs carry what a hostile file could put there, beside real ones."""
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_markdown_cell(
            "# Title\n\nProse with `<experiment>` and a | table |\n|---|---|\n| 1 | 2 |"
        ),
        nbformat.v4.new_code_cell(
            "x = 1",
            outputs=[
                nbformat.v4.new_output("display_data", {"text/markdown": f"**notes**: {HOSTILE['rater']}"}),
                nbformat.v4.new_output(
                    "display_data",
                    {
                        "text/html": "<table><thead><tr><th>a</th></tr></thead><tbody><tr><td>1</td></tr>"
                        "</tbody></table><img src=x onerror=alert('html')><script>alert('script')</script>"
                    },
                ),
                nbformat.v4.new_output("display_data", {"application/javascript": "alert('javascript')"}),
                nbformat.v4.new_output("display_data", {"image/png": PNG}),
                nbformat.v4.new_output("stream", name="stdout", text=HOSTILE["bytes"] + "\n"),
            ],
        ),
    ]
    nbformat.write(nb, path)
    return path


#: A 1 x 1 PNG, base64.
PNG = "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQDwAEhQGAhKmMIQAAAABJRU5ErkJggg=="


def test_a_notebook_page_keeps_its_prose_tables_and_figures_and_runs_nothing(tmp_path):
    # a run's own stem: only the runs' notebooks get a page (runs.params.executed)
    _notebook(tmp_path / "ch1_introduction.ipynb")
    written = pages.write_pages(tmp_path, banner="<div class='banner'>tiny</div>")
    page = written["ch1_introduction"].read_text()
    body = page[page.index("<body") :]
    parsed = Parsed(body)
    tags = [t for t, _ in parsed.tags]
    assert {"h1", "p", "code", "table", "thead", "th", "td", "strong"} <= set(tags)
    assert any(t == "img" and a.get("src", "").startswith("data:image/png;base64,") for t, a in parsed.tags)
    assert not [a for t, a in parsed.tags if t == "img" and a.get("src") == "x"]
    assert not [(t, a) for t, a in parsed.tags if any(k.startswith("on") for k in a)]
    assert "alert('script')" not in body and "alert('javascript')" not in body
    assert HOSTILE["rater"] in parsed.text and HOSTILE["bytes"] in parsed.text  # shown as text
    assert "<div class='banner'>tiny</div>" in page
