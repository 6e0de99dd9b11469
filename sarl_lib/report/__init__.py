"""The report: chapter 6 beside the thesis, the conclusions checked, and ``report/index.html``.

Modules, in the order ``make reproduce`` uses them:

- :mod:`~sarl_lib.report.records`: a chapter-6 run's record (``report/results/<experiment>.json``);
- :mod:`~sarl_lib.report.tables`: the one "ours beside the thesis" table (:func:`beside_thesis`), Tables
  6-2 ... 6-7 and their flags;
- :mod:`~sarl_lib.report.chapter1` ... :mod:`~sarl_lib.report.chapter5`: the numbers of the prose of chapters
  1-5 (their "What this run shows"), one small function per cell;
- :mod:`~sarl_lib.report.chapter6`, :mod:`~sarl_lib.report.chapter6_figures`: the steps of one chapter-6 run;
- :mod:`~sarl_lib.report.conclusions`: the thesis's conclusions as small checks, :func:`verdict_counts`;
- :mod:`~sarl_lib.report.prose`: the prose that is data (``params/conclusions.yaml``);
- :mod:`~sarl_lib.report.index`, :mod:`~sarl_lib.report.glance`, :mod:`~sarl_lib.report.pages`,
  :mod:`~sarl_lib.report.html`: the index page, its summary figure, the notebooks as HTML;
- :mod:`~sarl_lib.report.cli`: ``python -m sarl_lib.report``.

The names below are the public ones the notebooks use.
"""

from sarl_lib.report.chapter1 import (
    DetourFindings,
    InitialPolicyFindings,
    detour_findings,
    initial_policy_findings,
)
from sarl_lib.report.chapter2 import BaselineFindings, Versus, baseline_findings
from sarl_lib.report.chapter3 import FeatureFindings, feature_findings
from sarl_lib.report.chapter4 import (
    EPDFindings,
    FitFindings,
    SearchFindings,
    bound_table,
    epd_findings,
    fit_findings,
    search_findings,
)
from sarl_lib.report.chapter5 import (
    LearnerRun,
    OneRunFindings,
    SegmentEPDFindings,
    one_run_findings,
    segment_epd_findings,
)
from sarl_lib.report.chapter6 import (
    rater_comparisons,
    rater_table,
    record,
    run_shows,
    settings_table,
    trials_table,
    typical,
    write_tables,
)
from sarl_lib.report.chapter6_figures import (
    draw_convergence,
    draw_figures,
    draw_learning_curves,
    draw_rater_comparison,
    draw_reward_surfaces,
    draw_trajectories,
)
from sarl_lib.report.chapter7 import check_pibb_design, gather, overview, reproduction_shows
from sarl_lib.report.cli import REQUIRED_TABLES, finish, missing_tables, verdict_line
from sarl_lib.report.conclusions import CHECKS, conclusions, verdict_counts, welch_t
from sarl_lib.report.index import write_index
from sarl_lib.report.prose import discrepancy_table, why_different
from sarl_lib.report.records import (
    METHOD_LABELS,
    METHODS,
    SOURCE_LABELS,
    THESIS_COLUMNS,
    column_label,
    experiment_record,
    load_records,
    method_record,
    results_dir,
    save_record,
    typical_trial,
)
from sarl_lib.report.tables import (
    BASELINE_ROWS,
    FLAG,
    Column,
    Row,
    all_flagged,
    beside_thesis,
    details_table,
    flag_status,
    flagged,
    in_thesis_stds,
    marked_table,
    method_column,
    results_table,
    save_results_table,
    table_caption,
    thesis_rows,
    versus_thesis,
)
from sarl_lib.thesis import SECTIONS, Section

__all__ = [n for n in dir() if not n.startswith("_")]
