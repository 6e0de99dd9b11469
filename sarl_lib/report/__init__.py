"""The report: chapter 6 beside the thesis, the conclusions checked, and ``report/index.html``.

Callers import the module that defines a name (``from sarl_lib.report import tables``); this package
re-exports nothing. Modules, in the order ``make reproduce`` uses them:

- :mod:`~sarl_lib.report.records`: a chapter-6 run's record (``report/results/<experiment>.json``);
- :mod:`~sarl_lib.report.tables`: the one "ours beside the thesis" table (``beside_thesis``), Tables
  6-1 ... 6-7 and their flags, and the writers of every chapter's tables;
- :mod:`~sarl_lib.report.chapter1` ... :mod:`~sarl_lib.report.chapter5`: the numbers of the prose of chapters
  1-5 (their "What this run shows"), one small function per cell;
- :mod:`~sarl_lib.report.chapter6`, :mod:`~sarl_lib.report.chapter6_figures`: one chapter-6 run's record,
  tables, verdict text and figures (its trials: :mod:`sarl_lib.runs.chapter6`);
- :mod:`~sarl_lib.report.chapter8`: chapter 8's record, tables and verdicts (its trials:
  :mod:`sarl_lib.runs.chapter8`);
- :mod:`~sarl_lib.report.stats`: Welch's test, the one helper of the conclusions and chapter 8;
- :mod:`~sarl_lib.report.conclusions`: the thesis's conclusions as small checks, ``verdict_counts``;
- :mod:`~sarl_lib.report.prose`: the prose that is data (``params/conclusions.yaml``);
- :mod:`~sarl_lib.report.index`, :mod:`~sarl_lib.report.glance`, :mod:`~sarl_lib.report.pages`,
  :mod:`~sarl_lib.report.html`: the index page, its summary figure, the notebooks as HTML;
- :mod:`~sarl_lib.report.cli`: ``python -m sarl_lib.report``.
"""
