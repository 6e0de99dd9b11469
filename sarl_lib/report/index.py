"""``report/index.html``: the report's front page, rendered from ``templates/index.html.j2``.

Order: the summary (the "replication at a glance" figure, the verdict counts, the flagged cells, profile,
trials, wall time, commit), the contents, each Table 6-N with its experiment's settings, the thesis's claim,
its figures and its details, chapters 1-5 (figures and tables), the conclusions, the flagged numbers, and
at the end the thesis-vs-code decisions and the provenance (with the recorded sessions and why any is not
used). One renderer per section (:data:`RENDERERS`);
the page only reads ``report/``.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import pandas as pd
from markupsafe import Markup, escape

from sarl_lib import files, paths
from sarl_lib.report import chapter8, chapter9, chapter10, glance, pages, prose
from sarl_lib.report.conclusions import conclusions, verdict_counts
from sarl_lib.report.html import html_table, inline, results_html
from sarl_lib.report.records import METHOD_LABELS, METHODS, load_records, sources
from sarl_lib.report.tables import FLAG, all_flagged, reproduced_column, results_table, table_caption
from sarl_lib.runs import params, provenance, ratings_stamp, runlog
from sarl_lib.thesis import SECTIONS

CHAPTER_TITLES = {
    1: "Introduction",
    2: "Policy learning (PI^BB)",
    3: "Reward learning",
    4: "Active reward learning",
    5: "Segmented active reward learning",
    6: "Experimental results",
    7: "Conclusions",
}
TEMPLATE = Path(__file__).with_name("templates") / "index.html.j2"
#: Settings of a chapter-6 run shown with its table.
SETTINGS = (
    "expert",
    "protocol_single",
    "protocol_multi",
    "n_trials",
    "n_updates",
    "n_initial",
    "tol_single",
    "tol_multi",
    "sigma_single",
    "sigma_multi",
    "noise_single",
    "noise_multi",
    "w_point",
    "w_plane",
    "baseline_w_plane",
    "use_sessions",
)


@dataclass
class Page:
    """What the renderers read: the report folder and everything gathered from it once."""

    report: Path
    records: dict[str, dict]
    thesis: Mapping[str, Any]
    notebooks: dict[str, Path] = field(default_factory=dict)

    @property
    def profiles(self) -> list[str]:
        return sorted({r["parameters"].get("profile", "?") for r in self.records.values()})

    def link(self, path: Path) -> str:
        return path.relative_to(self.report).as_posix()


@dataclass(frozen=True)
class Block:
    """One section of the page: its anchor, heading, body and sub-sections (for the contents)."""

    id: str
    title: str
    body: Markup
    children: tuple["Block", ...] = ()


def figure_chapter(name: str) -> tuple[int, float, str]:
    """Sort key of a figure or table name.

    (chapter, number, name); chapter 99 when the name tells none."""
    m = re.match(r"(?:fig|table)-(\d+)-(\d+)", name)
    if m:
        return int(m.group(1)), float(m.group(2)), name
    m = re.match(r"ch(\d+)-", name)
    return (int(m.group(1)), 1e6, name) if m else (99, 1e6, name)


def _figure(page: Page, png: Path, caption: str) -> str:
    pdf = png.with_suffix(".pdf")
    link = f" <a href='{escape(page.link(pdf))}'>pdf</a>" if pdf.exists() else ""
    return (
        f"<figure><img src='{escape(page.link(png))}' alt='{escape(png.stem)}'>"
        f"<figcaption>{inline(caption)}{link}</figcaption></figure>"
    )


def _notebook_link(page: Page, stem: str) -> str:
    html_page = page.notebooks.get(stem)
    return (
        f"<p class='nb'>Executed notebook: <a href='{escape(page.link(html_page))}'>{escape(stem)}</a></p>"
        if html_page
        else ""
    )


def _csv(path: Path):
    return pd.read_csv(path)


# -- the summary -------------------------------------------------------------------------------------------
def short_measure(measure: str) -> str:
    """ "distance", "SSE" or "queries" for a measure of the thesis's tables (else the measure)."""
    for word, short in (("distance", "distance"), ("SSE", "SSE"), ("queries", "queries")):
        if word.lower() in measure.lower():
            return short
    return measure


def summary_facts(page: Page) -> dict[str, Any]:
    """The numbers of the summary: verdict counts, flagged cells, profile, trials, wall time, commit."""
    flags = all_flagged(page.records, page.thesis)
    runs = runlog.reproduce_runs(page.report)
    state = provenance.git_state()
    trials = {
        r["table"].replace("table-", "Table "): "/".join(
            str(r["methods"][m]["summary"]["n_trials"]) for m in METHODS
        )
        for r in page.records.values()
    }
    by_table: dict[str, dict[str, list[str]]] = {}
    for _, f in flags.iterrows():
        cells = by_table.setdefault(f["table"].replace("table-", "Table "), {})
        cells.setdefault(f["method"], []).append(short_measure(f["measure"]))
    return {
        "verdicts": verdict_counts(conclusions(page.records)) if page.records else {},
        "n_flags": len(flags),
        "flags": {
            t: "; ".join(f"{m} {', '.join(v)}" for m, v in cells.items()) for t, cells in by_table.items()
        },
        "profiles": page.profiles,
        "trials": trials,
        "wall_time": runs[-1].get("wall_time_s") if runs else None,
        "commit": str(state["commit"] or "?")[:10],
        "dirty": bool(state["dirty"]),
    }


def render_summary(page: Page) -> dict[str, Any]:
    """The summary's context: the glance figure (drawn into report/figures) and :func:`summary_facts`."""
    png = glance.save_glance(page.records, page.report / "figures", page.thesis) if page.records else None
    return {"facts": summary_facts(page), "figure": page.link(png) if png else None}


# -- chapter 6: one block per table ----------------------------------------------------------------------
def _settings(record: Mapping[str, Any]) -> Markup:
    p = record["parameters"]
    rows = [{"setting": k, "value": str(p[k])} for k in SETTINGS if k in p]
    rows.insert(
        0,
        {
            "setting": "trials per method (single, multi, PI^BB)",
            "value": ", ".join(str(record["methods"][m]["summary"]["n_trials"]) for m in METHODS),
        },
    )
    return html_table(pd.DataFrame(rows), css="settings")


def _section_figures(page: Page, name: str) -> list[str]:
    sec, caps = SECTIONS[name], prose.captions()
    out = []
    for kind, number in sec.figures.items():
        png = page.report / "figures" / f"{sec.figure_name(kind)}.png"
        if png.exists():
            simulated = ", SIMULATED rater" if "simulated" in sources(page.records[name]) else ""
            out.append(
                _figure(page, png, f"Fig. 6-{number} (Section {sec.section}{simulated}): {caps[kind]}.")
            )
    curves = page.report / "figures" / f"ch6-{name}-learning-curves.png"
    if curves.exists():
        out.append(
            _figure(page, curves, f"Section {sec.section}: {caps['learning-curves']} (not in the thesis).")
        )
    # a recorded session's ratings against the noise-free reference rater's (chapter6_figures, per session)
    for png in _published(page.report / "figures", f"ch6-{name}-rater-*.png"):
        kind, _, session = png.stem.removeprefix(f"ch6-{name}-rater-").partition("-")
        out.append(
            _figure(
                page,
                png,
                f"Section {sec.section}: the ratings of session {session} ({kind} GP) against the noise-free "
                "reference rater's for the same rollouts and segments (not in the thesis).",
            )
        )
    return out


def render_table(page: Page, name: str) -> Block:
    record, sec = page.records[name], SECTIONS[name]
    table, flags = results_table(record, page.thesis)
    cols = [(m, reproduced_column(record, m), f"{METHOD_LABELS[m]}: thesis") for m in METHODS]
    # Markup.replace would escape a plain-str replacement: the tag is Markup too.
    caption = inline(table_caption(record, page.thesis)).replace(
        "SIMULATED", Markup("<span class='simulated'>SIMULATED</span>")
    )
    details = page.report / "tables" / f"ch6-{name}-details.csv"
    body = [
        Markup(f"<p class='caption'>{caption}</p>"),
        results_html(table, flags, cols),
        Markup(f"<p><em>The thesis:</em> {inline(sec.claim)}</p>"),
        Markup("<details><summary>Settings of this run</summary>") + _settings(record) + Markup("</details>"),
        *map(Markup, _section_figures(page, name)),
    ]
    if details.exists():
        body.append(
            Markup("<details><summary>Measures the thesis's table does not give</summary>")
            + html_table(_csv(details), css="wide")
            + Markup("</details>")
        )
    body.append(Markup(_notebook_link(page, f"ch6_experiments/{name}")))
    title = f"{record['table'].replace('table-', 'Table ')}: {sec.title} (Section {sec.section})"
    return Block(record["table"], title, Markup("\n").join(body))


def render_chapter6(page: Page) -> Block:
    t61 = page.report / "tables" / "table-6-1.csv"
    children = [render_table(page, n) for n in page.records]
    intro = (
        "<p>Each reproduced number stands beside the thesis's. A red cell marked "
        f"{FLAG}"
        " lies outside the thesis's mean ± one standard deviation; a green one inside; plain cells have no "
        "spread "
        "to compare with, or equal the thesis's count.</p>"
    )
    if t61.exists():
        children.insert(
            0,
            Block(
                "table-6-1",
                "Table 6-1: design parameters of PI^BB (as used; chapter 2)",
                html_table(_csv(t61)),
            ),
        )
    return Block("chapter-6", "Chapter 6: the thesis's tables, reproduced", Markup(intro), tuple(children))


# -- chapters 1-5 --------------------------------------------------------------------------------------
def _published(folder: Path, pattern: str) -> list[Path]:
    """The files of ``folder`` matching ``pattern`` that the page shows: no dot-file (a temporary one)."""
    return sorted(p for p in folder.glob(pattern) if not p.name.startswith(".")) if folder.is_dir() else []


def chapter_figures(page: Page, ch: int, caption: Callable[[str], str] | None = None) -> list[Markup]:
    """Every figure of chapter ``ch`` in ``report/figures`` (stems ``fig-<ch>-N-...`` or ``ch<ch>-...``), in
    figure order, as HTML; ``caption(stem)`` gives a caption (default: the captions of
    ``params/conclusions.yaml``, else the stem). A chapter's section shows all of them (the browser test
    checks that no figure a chapter writes is missing from the page)."""
    caps, folder = prose.captions(), page.report / "figures"
    caption = caption or (lambda stem: caps.get(stem, stem))
    stems = sorted(
        (p.stem for p in _published(folder, "*.png") if figure_chapter(p.stem)[0] == ch), key=figure_chapter
    )
    return [Markup(_figure(page, folder / f"{stem}.png", caption(stem))) for stem in stems]


def chapter_notebook(page: Page, ch: int) -> Markup:
    """The link to chapter ``ch``'s executed notebook page (``ch<ch>_*``; empty when there is none)."""
    return Markup(_notebook_link(page, next((s for s in page.notebooks if s.startswith(f"ch{ch}_")), "")))


def render_chapters(page: Page) -> Block:
    tables = {p.stem: p for p in _published(page.report / "tables", "*.csv")}
    children = []
    for ch in range(1, 6):
        figs = chapter_figures(page, ch)
        tabs = sorted((n for n in tables if figure_chapter(n)[0] == ch), key=figure_chapter)
        if not figs and not tabs:
            continue
        body = list(figs)
        body += [Markup(f"<h4>{escape(n)}</h4>") + html_table(_csv(tables[n]), css="wide") for n in tabs]
        body.append(chapter_notebook(page, ch))
        children.append(
            Block(f"chapter-{ch}", f"Chapter {ch}: {CHAPTER_TITLES[ch]}", Markup("\n").join(body))
        )
    return Block("chapters", "Chapters 1-5: the method, step by step", Markup(""), tuple(children))


# -- chapter 7, the flags, decisions, provenance ---------------------------------------------------------
def render_conclusions(page: Page) -> Block:
    if not page.records:
        return Block(
            "conclusions",
            "Chapter 7: the thesis's conclusions, checked",
            Markup("<p>No chapter-6 records yet.</p>"),
        )
    table = conclusions(page.records)
    classes = {(i, "verdict"): "v-" + v.replace(" ", "-") for i, v in enumerate(table["verdict"])}
    return Block(
        "conclusions",
        "Chapter 7: the thesis's conclusions, checked",
        html_table(table, classes, css="wide") + Markup(_notebook_link(page, "ch7_conclusions")),
    )


def render_flags(page: Page) -> Block:
    flags = all_flagged(page.records, page.thesis)
    body = html_table(flags, css="wide") if len(flags) else Markup("<p>None.</p>")
    return Block(
        "flags",
        f"Numbers outside the thesis's spread ({len(flags)})",
        body + Markup(f"<p>{inline(prose.why_different())}</p>"),
    )


#: The decisions table's column of chapter 10's measured effects.
EFFECT_COLUMN = "effect of the other side: largest |Δ| in thesis stds (chapter 10)"


def render_decisions(page: Page) -> Block:
    """The decisions table, with chapter 10's measured effect of each point's other side when it has run."""
    table = prose.discrepancy_table()
    record = chapter10.load_record(page.report / "results")
    note = Markup("")
    if record is not None:
        measured = chapter10.decision_effects(record, page.thesis)
        table[EFFECT_COLUMN] = [measured.get(p, float("nan")) for p in table["point"]]
        link = _notebook_link(page, "ch10_deviations")
        note = Markup(
            "<p>The last column is measured in chapter 10: each point's other side run on chapter 6's seeds "
            "(blank: not ablated, the chapter says why).</p>"
        ) + Markup(link)
    return Block(
        "decisions",
        "Where the thesis and the original code differ, and what this project follows",
        html_table(table, css="wide") + note,
    )


def render_chapter10(page: Page) -> Block:
    """Chapter 10: its verdicts (:func:`sarl_lib.report.chapter10.index_section`, escaped there), Tables
    10-N, its figures and the link to its notebook page."""
    body = [Markup(chapter10.index_section(page.report, page.thesis) or "<p>No chapter-10 record yet.</p>")]
    tables = {p.stem: p for p in _published(page.report / "tables", "table-10-*.csv")}
    for name in sorted(tables, key=figure_chapter):
        body.append(Markup("<h4>{}</h4>").format(name) + html_table(_csv(tables[name]), css="wide"))
    body += chapter_figures(page, 10)
    body.append(chapter_notebook(page, 10))
    return Block(
        "chapter10", "Chapter 10: the thesis-versus-code decisions, ablated", Markup("\n").join(body)
    )


def _provenance_rows(report: Path):
    rows = []
    for path in _published(report, "**/*.provenance.json"):
        try:
            rec = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        exps = rec.get("experiments", {})
        rows.append(
            {
                "notebook": path.relative_to(report).as_posix().replace(".provenance.json", ""),
                "commit": (rec.get("commit") or "?")[:10],
                "dirty": str(rec.get("dirty")),
                "lock sha256": (rec.get("environment_lock_sha256") or "?")[:12],
                "cvxpy solver": rec.get("cvxpy_solver"),
                "wall time [s]": rec.get("wall_time_s"),
                "trials computed": sum(e.get("n_computed", 0) for e in exps.values()),
                "trials cached": sum(e.get("n_cached", 0) for e in exps.values()),
            }
        )
    return pd.DataFrame(rows)


def render_sessions(report: Path) -> Markup:
    """The recorded sessions this report's last run saw (``logs/ratings.json``): every file, its status
    and why it is not used; empty without a stamp."""
    made = ratings_stamp.load(report / "logs" / ratings_stamp.NAME)
    if made is None:
        return Markup("")
    unused = ratings_stamp.not_used(made)
    intro = Markup(
        f"<h3 id='sessions'>Recorded rating sessions</h3><p>{len(made['sessions'])} session file(s) under "
        f"<code>{escape(made['folder'])}/</code>, {len(unused)} not used (report/logs/ratings.json; the "
        "human-expert runs replay the finished ones recorded with their settings).</p>"
    )
    if not made["sessions"]:
        return intro
    rows = [
        {"file": e["file"], "status": e["status"], "why not used": e.get("reason") or ""}
        for e in made["sessions"]
    ]
    classes = {(i, "status"): "outside" for i, e in enumerate(made["sessions"]) if e.get("reason")}
    return intro + html_table(pd.DataFrame(rows), classes, css="wide sessions")


def render_provenance(page: Page) -> Block:
    body = []
    runs = runlog.reproduce_runs(page.report)
    if runs:
        keys = (
            "started_at",
            "profile",
            "wall_time_s",
            "notebooks",
            "trials_computed",
            "trials_cached",
            "commit",
        )
        table = pd.DataFrame(
            [
                {k: (r.get(k) if k != "commit" else (r.get(k) or "?")[:10]) for k in keys}
                | {"notebooks rebuilt": len(r.get("notebooks_rebuilt", []))}
                for r in runs[-10:]
            ]
        )
        body.append(
            Markup(
                "<h3>make reproduce runs</h3><p>Wall time of the last runs (report/logs/reproduce.jsonl).</p>"
            )
            + html_table(table, css="wide")
        )
    prov = _provenance_rows(page.report)
    if len(prov):
        body.append(
            Markup(
                "<h3>Per notebook</h3><p>Details in <code>report/*.provenance.json</code>: commit, dirty "
                "tree, "
                "lock hash, solver, wall time of the run and trials computed or read from the cache.</p>"
            )
            + html_table(prov, css="wide")
        )
    sessions = render_sessions(page.report)
    if sessions:
        body.append(sessions)
    return Block(
        "provenance", "Provenance", Markup("\n").join(body) or Markup("<p>No provenance records yet.</p>")
    )


def render_chapter8(page: Page) -> Block:
    """Chapter 8: its verdicts and Tables 8-1 ... 8-3 (:func:`sarl_lib.report.chapter8.index_section`), its
    figures (``fig-8-*``) and its notebook page."""
    body = [chapter8.index_section(page.report, page.thesis) or Markup("<p>No chapter-8 record yet.</p>")]
    body += chapter_figures(page, 8, chapter8.figure_caption)
    body.append(chapter_notebook(page, 8))
    return Block(
        "chapter8", "Chapter 8: beyond the thesis (Section 7-3's open questions)", Markup("\n").join(body)
    )


def _chapter9_table(page: Page, key: str, record: Mapping[str, Any]) -> Block | None:
    """Table 9-N from its CSV file (the compact form for the two tasks' tables), with its caption and
    links to both files; None when the file is missing."""
    stem = f"table-9-{chapter9.TABLES[key]}"
    csv = page.report / "tables" / f"{stem}.csv"
    if not csv.exists():
        return None
    df = _csv(csv)
    table = chapter9.compact_table(df) if key in chapter9.TASKS else df
    caption = chapter9.table_caption(record, key)
    links = Markup(
        "<p>Every column: <a href='tables/{0}.csv'>{0}.csv</a>, <a href='tables/{0}.md'>{0}.md</a>.</p>"
    )
    return Block(
        stem,
        f"Table 9-{chapter9.TABLES[key]}: {chapter9.TITLES[key]}",
        Markup("<p class='caption'>{}</p>").format(inline(caption))
        + html_table(table, css="wide")
        + links.format(stem),
    )


def render_chapter9(page: Page) -> Block:
    """Chapter 9's section: its verdicts, Tables 9-N and figures, and the link to the chapter's notebook.

    Every text read from the record or the table files is escaped (``Markup.format``, :func:`inline`,
    :func:`html_table`)."""
    title = "Chapter 9: ratings or comparisons, which feedback buys the most accuracy per query"
    record = chapter9.load_record(page.report / "results")
    if record is None:
        return Block("chapter9", title, Markup("<p>No chapter-9 record yet.</p>"))
    items = Markup("").join(Markup("<li>{}</li>").format(v) for v in chapter9.verdicts(record))
    verdicts = Block("chapter9-verdicts", "Chapter 9: the answers", Markup("<ul>{}</ul>").format(items))
    blocks = [b for b in (_chapter9_table(page, k, record) for k in chapter9.TABLES) if b is not None]
    figures = [
        Markup(_figure(page, page.report / "figures" / f"{name}.png", f"Fig. 9-{i}: {caption}."))
        for i, (name, caption) in enumerate(chapter9.FIGURES.items(), 1)
        if (page.report / "figures" / f"{name}.png").exists()
    ]
    if figures:
        blocks.append(Block("chapter9-figures", "Chapter 9: figures", Markup("\n").join(figures)))
    intro = Markup(_notebook_link(page, "ch9_feedback"))
    return Block("chapter9", title, intro, (verdicts, *blocks))


#: The sections of the page after the summary, in order.
RENDERERS: tuple[Callable[[Page], Block], ...] = (
    render_chapter6,
    render_chapters,
    render_conclusions,
    render_chapter8,
    render_chapter9,
    render_chapter10,
    render_flags,
    render_decisions,
    render_provenance,
)


def banner(profiles: list[str]) -> str:
    """The banner of a report built with another profile than full.

    The "not the thesis's settings" banner (HTML) for a report built with a profile other than full."""
    other = [p for p in profiles if p != "full"]
    if not other:
        return ""
    style = "background:#fff3cd;border:1px solid #e0b400;padding:.45em .8em;margin:.4em 0;border-radius:4px"
    return (
        f"<div class='banner' role='note' style='{style}'><strong>Profile {escape(', '.join(other))}: not "
        "the "
        "thesis's settings.</strong> Fewer trials and updates than the thesis: these numbers check the "
        "pipeline, "
        "they do not test the thesis (<code>make reproduce PROFILE=full</code> does).</div>"
    )


def _template():
    # late: jinja2 is needed only to render the page, not by the modules that import this one
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATE.parent),
        autoescape=True,
        trim_blocks=True,
        lstrip_blocks=True,
        undefined=jinja2.StrictUndefined,
    )
    return env.get_template(TEMPLATE.name)


def render(page: Page) -> str:
    """The page's HTML."""
    top = Markup(banner(page.profiles))
    return _template().render(
        banner=top, **render_summary(page), blocks=[r(page) for r in RENDERERS], inline=inline, flag=FLAG
    )


def write_index(
    report: Path | None = None, thesis_all: Mapping[str, Any] | None = None, *, notebooks: bool = True
) -> Path:
    """Write ``report/index.html`` (and, with ``notebooks``, the executed notebooks' HTML pages it links to).
    Only reads report/; written atomically."""
    report = Path(report or paths.report_dir())
    page = Page(report, load_records(report / "results"), thesis_all or params.thesis_values())
    if notebooks:
        page.notebooks = pages.write_pages(report, banner(page.profiles))
    return files.atomic_write(report / "index.html", render(page))
