"""The executed notebooks of ``report/`` as HTML pages (nbconvert), for the links of the index page.

``report/<stem>.ipynb`` becomes ``report/notebooks/<stem>.html``; a page is rebuilt only when its notebook is
newer. Only the runs' own notebooks get a page (:func:`sarl_lib.runs.params.executed`), and the folder keeps
no other page. Pages of a run with a profile other than ``full`` carry the same banner as the index.

Pages are converted with nbconvert's sanitising on: every Markdown cell and every HTML or Markdown output
keeps only the markup of :data:`TAGS` and :data:`ATTRIBUTES` (other tags are shown as text, ``<script>``
and ``<style>`` are dropped, event handlers and ``javascript:`` links removed) and no output runs
JavaScript. nbconvert's own list keeps no headings, paragraphs, table headers or line breaks, so the pages
use this one: what Markdown, pandas tables and highlighted code need. Images are PNG outputs, which nbconvert
embeds itself; the banner is added after the conversion.
"""

from __future__ import annotations

from pathlib import Path

from sarl_lib import files
from sarl_lib.runs import params

FOLDER = "notebooks"
#: The tags a page keeps in Markdown and HTML outputs (no ``img``: figures are PNG outputs).
TAGS = frozenset(
    "a abbr b blockquote br caption code col colgroup dd del details div dl dt em h1 h2 h3 h4 h5 h6 hr i kbd "
    "li ol p pre s span strong sub summary sup table tbody td tfoot th thead tr ul".split()
)
#: The attributes a page keeps, per tag ("*": every tag); ``style`` keeps the sanitiser's safe properties.
ATTRIBUTES = {
    "*": frozenset({"class", "id", "title", "style"}),
    "a": frozenset({"href"}),
    "td": frozenset({"colspan", "rowspan"}),
    "th": frozenset({"colspan", "rowspan"}),
}


def notebooks(report: Path) -> list[Path]:
    """The executed notebooks of ``report``, sorted: the runs' targets, no temporary or failed one."""
    return params.executed(report)


def page_path(report: Path, notebook: Path) -> Path:
    """Where the HTML page of ``notebook`` goes."""
    return report / FOLDER / notebook.relative_to(report).with_suffix(".html")


def write_pages(report: Path, banner: str = "") -> dict[str, Path]:
    """Convert every executed notebook whose page is missing or older; ``{notebook stem: page}`` of all.

    ``banner`` (HTML) is put at the top of each page's body. Any other page in the folder (of a notebook
    that is gone, or of a temporary one) is removed."""
    out = {}
    for nb in notebooks(report):
        page = page_path(report, nb)
        stem = nb.relative_to(report).with_suffix("").as_posix()
        if not page.exists() or page.stat().st_mtime < nb.stat().st_mtime:
            files.atomic_write(page, _convert(nb, banner))
        out[stem] = page
    folder, kept = report / FOLDER, set(out.values())
    for stray in sorted(folder.rglob("*.html")) if folder.is_dir() else ():
        if stray not in kept:
            stray.unlink(missing_ok=True)
    return out


def clean_html(html: str) -> str:
    """``html`` with only :data:`TAGS` and :data:`ATTRIBUTES` kept (the pages' sanitiser).

    Other tags are escaped (shown as text), ``script`` and ``style`` dropped with their content, event
    handlers and URLs other than http(s), mailto, relative and ``#fragment`` ones removed."""
    # late: turbohtml (nbconvert's HTML sanitiser) is needed only to write the notebook pages
    from turbohtml.clean import Policy, sanitize

    return sanitize(
        html,
        Policy(
            tags=TAGS,
            attributes=ATTRIBUTES,
            allow_fragment_urls=True,
            remove_with_content=frozenset({"script", "style"}),
        ),
    )


def _convert(notebook: Path, banner: str) -> str:
    # late: nbconvert (with its templates and exporters) is needed only to write the notebook pages
    import nbformat
    from nbconvert import HTMLExporter

    exporter = HTMLExporter(template_name="lab", sanitize_html=True, filters={"clean_html": clean_html})
    exporter.exclude_input_prompt = True
    exporter.exclude_output_prompt = True
    body, _ = exporter.from_notebook_node(nbformat.read(notebook, as_version=4))
    if banner:
        head, sep, rest = body.partition("<body")
        tag_end = rest.index(">") + 1
        body = head + sep + rest[:tag_end] + banner + rest[tag_end:]
    return body
