"""The report's front page in a real browser: Debian's chromium driven by Playwright opens ``index.html`` of a
report that ``make reproduce PROFILE=tiny`` built for this test session (the ``tiny_report`` fixture of
``conftest.py``: a scratch report folder and trial cache) and checks what a reader meets: every image loads,
every contents link lands on a section, the summary figure and the verdict counts are on the page and match
the records, no table is wider than a 1024 px window, and the non-full profile carries the banner. Saves a
screenshot of the top of the page (1440 x 900) to that report's ``figures/index-top.png``.

Every page renders as HTML: the visible text of the index and of each notebook page's Markdown and outputs
holds no tag (``<h3>``, ``<span class=...>``) and no character reference (``&#x27;``, ``&amp;``) -- text
escaped twice, or HTML put into a page as text -- apart from the hostile files' own text, which must show as
typed. Every figure a chapter writes (``figures/*.png``) is on the index, every executed notebook's page is
linked from it, and chapter 8's tables come in their order.

The report was built with a hostile ratings folder (``conftest.hostile_ratings``: HTML and Markdown in a
session file's bytes, a file name and rater names): every page -- the index and each executed notebook's --
is opened, and none may open a dialog or hold an element or attribute the files' text would make.

Only Debian's ``/usr/bin/chromium`` is used (never a browser download); ``.ci/run`` installs it.
"""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest
from conftest import HOSTILE

from sarl_lib import paths
from sarl_lib.report import conclusions, pages, records
from sarl_lib.runs import params

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # slow: it needs a tiny `make reproduce`

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--allow-file-access-from-files",
]
SCREENSHOT = "index-top.png"


@pytest.fixture(scope="module")
def index(tiny_report) -> Path:
    if not CHROMIUM.exists():
        pytest.skip(
            f"Debian's chromium is not installed at {CHROMIUM} (apt-get install chromium; .ci/run does)"
        )
    page = tiny_report.report / "index.html"
    assert page.exists() and records.load_records(tiny_report.report / "results")
    return page


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=ARGS)
        yield b
        b.close()


def _open(browser, index: Path, width: int, height: int = 900):
    page = browser.new_page(viewport={"width": width, "height": height})
    page.goto(index.as_uri(), wait_until="load")
    page.wait_for_function("() => [...document.images].every(i => i.complete)", timeout=60_000)
    return page


def test_every_image_loads(browser, index):
    page = _open(browser, index, 1440)
    broken = page.evaluate(
        "() => [...document.images].filter(i => !(i.naturalWidth > 0)).map(i => i.getAttribute('src'))"
    )
    count = page.evaluate("() => document.images.length")
    assert count >= 10 and broken == [], broken


def test_every_contents_link_and_file_link_resolves(browser, index):
    page = _open(browser, index, 1440)
    anchors = page.evaluate(
        "() => [...document.querySelectorAll('nav.toc a')].map(a => a.getAttribute('href'))"
    )
    assert len(anchors) >= 10
    missing = page.evaluate("(ids) => ids.filter(h => !document.getElementById(h.slice(1)))", anchors)
    assert all(a.startswith("#") for a in anchors) and missing == [], missing
    files = page.evaluate(
        "() => [...document.querySelectorAll('a[href]')].map(a => a.href).filter(h => h.startsWith('file:'))"
    )
    absent = [f for f in files if not Path(unquote(urlparse(f).path)).exists()]
    assert absent == [], absent
    notebooks = [f for f in files if "/notebooks/" in f and f.endswith(".html")]
    assert len(notebooks) >= 7, "the executed notebooks are linked as HTML pages"


def test_summary_figure_and_verdict_counts_are_on_the_top_screen(browser, index):
    page = _open(browser, index, 1440, 900)
    box = page.locator("#glance").bounding_box()
    assert box and box["y"] < 900 and box["width"] > 600, box
    assert page.evaluate("() => document.getElementById('glance').naturalWidth") > 600
    items = page.locator("#verdicts li")
    assert items.count() >= 1 and items.first.bounding_box()["y"] < 900
    shown = {}
    for text in items.all_inner_texts():
        n, verdict = text.strip().split(" ", 1)
        shown[verdict] = int(n)
    expected = conclusions.verdict_counts(records=records.load_records(index.parent / "results"))
    assert shown == expected
    assert sum(shown.values()) == len(conclusions.CHECKS)
    folder = paths.ensure(index.parent / "figures")
    page.screenshot(path=str(folder / SCREENSHOT), clip={"x": 0, "y": 0, "width": 1440, "height": 900})
    assert (folder / SCREENSHOT).stat().st_size > 20_000


def test_no_table_overflows_a_1024_px_window(browser, index):
    page = _open(browser, index, 1024)
    page.evaluate("() => document.querySelectorAll('details').forEach(d => d.open = true)")
    wide = page.evaluate("""() => {
        const limit = document.documentElement.clientWidth;
        return [...document.querySelectorAll('table')].map((t, i) => [
            i, Math.ceil(t.getBoundingClientRect().right), t.closest('section') ? t.closest('section').id : ''
        ]).filter(([i, right]) => right > limit);
    }""")
    assert page.evaluate("() => document.documentElement.scrollWidth <= document.documentElement.clientWidth")
    assert wide == [], wide


def test_a_profile_other_than_full_says_so_on_every_page(browser, index):
    profiles = {r["parameters"]["profile"] for r in records.load_records(index.parent / "results").values()}
    page = _open(browser, index, 1440)
    banner = page.locator(".banner")
    if profiles == {"full"}:
        assert banner.count() == 0
        return
    assert banner.count() == 1 and "not the thesis's settings" in banner.inner_text()
    assert banner.bounding_box()["y"] < 200
    for link in page.evaluate("() => [...document.querySelectorAll('a[href$=\".html\"]')].map(a => a.href)")[
        :3
    ]:
        other = browser.new_page()
        other.goto(link, wait_until="domcontentloaded")
        assert "not the thesis's settings" in other.locator(".banner").first.inner_text()
        other.close()


#: Elements and attributes the hostile files' text would make: images of src "x", javascript: links, and any
#: event-handler attribute.
INJECTED = """() => [...document.querySelectorAll('*')].filter(e =>
    (e.tagName === 'IMG' && e.getAttribute('src') === 'x')
    || (e.tagName === 'A' && (e.getAttribute('href') || '').trim().toLowerCase().startsWith('javascript:'))
    || [...e.attributes].some(a => a.name.toLowerCase().startsWith('on'))
).map(e => e.outerHTML.slice(0, 200))"""


def test_no_script_or_markup_from_a_session_file_reaches_any_page(browser, index, tiny_report):
    pages = [index, *sorted((index.parent / "notebooks").rglob("*.html"))]
    assert len(pages) >= 14, pages
    found = {}
    for path in pages:
        page = browser.new_page()
        dialogs = []
        page.on("dialog", lambda d, seen=dialogs: (seen.append(d.message), d.dismiss()))
        page.route("http*://**", lambda route: route.abort())  # offline: no CDN scripts, no waiting
        page.goto(path.as_uri(), wait_until="load")
        page.wait_for_function("() => [...document.images].every(i => i.complete)", timeout=60_000)
        page.wait_for_timeout(200)
        injected = page.evaluate(INJECTED)
        if dialogs or injected:
            found[path.relative_to(index.parent).as_posix()] = (dialogs, injected)
        if (path.parent.name == "ch6_experiments" and path.stem.endswith("_human")) or path == index:
            text = page.inner_text("body")
            assert HOSTILE["name"] in text, f"{path.name} does not name the refused file as text"
            if path.stem == "viapoint_human":
                assert HOSTILE["rater"] in text and HOSTILE["markdown"] in text
        page.close()
    assert found == {}, found


#: Markup shown as text: a tag (``<h3>``, ``</p>``, ``<span class='x'>``) or a character reference.
LITERAL_MARKUP = re.compile(
    r"</?[A-Za-z][A-Za-z0-9]*(?:\s[^<>]*)?/?>|&(?:[A-Za-z][A-Za-z0-9]*|#[0-9]+|#[xX][0-9A-Fa-f]+);"
)
#: The rendered text of a page: a notebook page's Markdown cells and outputs (its code cells are shown as
#: code, where tags are legitimate text), the whole body of the index; without code spans, which show paths
#: such as ``report/results/<experiment>.json`` as typed.
RENDERED_TEXT = """() => {
    const parts = [...document.querySelectorAll('.jp-RenderedMarkdown, .jp-OutputArea-output')];
    return (parts.length ? parts : [document.body]).map(e => {
        const copy = e.cloneNode(true);
        copy.querySelectorAll('code, script, style').forEach(c => c.remove());
        return copy.textContent;
    }).join('\\n');
}"""


def literal_markup(text: str) -> list[str]:
    """The tags and character references in a page's visible ``text``, the hostile files' own text apart."""
    for value in HOSTILE.values():
        text = text.replace(value, " ")
    return LITERAL_MARKUP.findall(text)


def test_literal_markup_is_what_the_check_finds():
    # the complaints of issue 23: tags and an entity shown as text; plain prose and comparisons pass
    shown = "Table 8-2: x <h3>Table 8-2</h3> GP&#x27;s <span class='simulated'>SIMULATED</span> &amp;"
    assert literal_markup(shown) == [
        "<h3>",
        "</h3>",
        "&#x27;",
        "<span class='simulated'>",
        "</span>",
        "&amp;",
    ]
    assert literal_markup("p < 0.05 and 3 > 2, R&D, AT&T, a->b, mean ± std") == []
    assert literal_markup(f"refused: {HOSTILE['name']}.jsonl") == []


def test_no_page_shows_markup_as_text(browser, index):
    found = {}
    for path in [index, *sorted((index.parent / "notebooks").rglob("*.html"))]:
        page = browser.new_page()
        page.route("http*://**", lambda route: route.abort())
        page.goto(path.as_uri(), wait_until="load")
        shown = literal_markup(page.evaluate(RENDERED_TEXT))
        if shown:
            found[path.relative_to(index.parent).as_posix()] = shown[:10]
        page.close()
    assert found == {}, found


def test_every_figure_of_a_chapter_is_on_the_index_and_every_notebook_linked(browser, index):
    report = index.parent
    page = _open(browser, index, 1440)
    shown = {
        Path(unquote(urlparse(src).path)).resolve()
        for src in page.evaluate("() => [...document.images].map(i => i.src)")
    }
    written = {p.resolve() for p in (report / "figures").glob("*.png") if p.name != SCREENSHOT}
    assert any(p.name.startswith("fig-8-") for p in written)
    assert sorted(p.name for p in written - shown) == []
    linked = {
        Path(unquote(urlparse(href).path)).resolve()
        for href in page.evaluate("() => [...document.querySelectorAll('a[href]')].map(a => a.href)")
    }
    pages_of = {nb: pages.page_path(report, nb).resolve() for nb in params.executed(report)}
    assert len(pages_of) == len(
        params.runs()
    )  # every run executed (13: chapters 1-5, 7, 8, six chapter-6 runs)
    assert sorted(nb.name for nb, html in pages_of.items() if html not in linked) == []
    tables = page.evaluate(
        "() => [...document.querySelectorAll('#chapter8 h3')].map(h => h.innerText.split(':')[0])"
    )
    assert tables == ["Table 8-1", "Table 8-2", "Table 8-3"], tables
