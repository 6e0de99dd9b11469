"""Chapter 6 beside the thesis: result records, Tables 6-2 ... 6-7, flags, the thesis's conclusions, the
discrepancy list and the report's index page.

Flow (``make reproduce``):

1. each chapter-6 run (``notebooks/ch6_experiments.ipynb`` with ``params/ch6_experiments/<experiment>.yaml``)
   runs its two SARL methods and reads the PI^BB baseline trials, turns every trial into plain measures
   (:func:`method_record`), writes the experiment's record to ``report/results/<experiment>.json``
   (:func:`save_record`) and its table ``report/tables/table-6-N.csv`` / ``.md`` (:func:`save_results_table`);
2. chapter 7 (``notebooks/ch7_conclusions.ipynb``), which Make runs after every other notebook, reads the
   records (:func:`load_records`), checks the thesis's conclusions (:func:`conclusions`), writes the
   discrepancy list (:func:`discrepancy_table`) and the page ``report/index.html`` (:func:`write_index`).

Table 6-1 is written by chapter 2 (``experiments.table_6_1``, the PI^BB design as used); chapter 7 checks
that every chapter-6 method ran with it.

Records and tables hold only what the trials decide (no wall times, no dates): two cold runs, or runs with one
or two workers, give byte-identical files. Wall times go to the provenance records.

A reproduced mean is *flagged* when it lies outside the thesis's mean ± one standard deviation (the
thesis's trial-to-trial spread); standard-deviation rows are not flagged. The human-expert tables have one
trial per method and no spread, except their PI^BB column, whose spread is that of the corresponding
computer-expert table (the same twenty baseline runs).
"""
from __future__ import annotations

import html
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from sarl_lib import paths
from sarl_lib.runs import trials as experiments

# -- the experiments of chapter 6 ----------------------------------------------------------------------


@dataclass(frozen=True)
class Section:
    """One chapter-6 experiment: a thesis section, its table and its figures.

    Attributes
    ----------
    experiment : name of the run (``params/ch6_experiments/<experiment>.yaml``, ``report/results/<experiment>.json``).
    section : thesis section ("6-3-1").
    title : the section's subject.
    table : the thesis's results table ("table-6-2").
    first_figure : N of the first of its figures: trajectories single (N) and multi (N+1), convergence single
        (N+2) and multi (N+3), reward surfaces of the multi GP (N+4, only without variance features).
    task, variance_features, human : what it runs.
    claim : what the thesis says about it (Markdown).
    """

    experiment: str
    section: str
    title: str
    table: str
    first_figure: int
    task: str
    variance_features: bool
    human: bool
    claim: str

    @property
    def figures(self) -> dict[str, int]:
        """Thesis figure number of each figure kind of this section."""
        n = self.first_figure
        out = {"trajectories-single": n, "trajectories-multi": n + 1, "convergence-single": n + 2,
               "convergence-multi": n + 3}
        if not self.variance_features:
            out["reward-surfaces-multi"] = n + 4
        return out

    def figure_name(self, kind: str) -> str:
        return f"fig-6-{self.figures[kind]}-{kind}"


SECTIONS: dict[str, Section] = {s.experiment: s for s in (
    Section("viapoint_computer", "6-3-1", "Viapoint task, computer expert", "table-6-2", 3, "viapoint", False, False,
            "Both SARL learners teach the viapoint task from ratings alone, approaching the viapoint from above "
            "(the DMP's goal lies below it). The single GP is the better choice here: a smaller average distance "
            "and significantly fewer queries in total, although the multi GP needs fewer *during* learning (its "
            "32 initial segment ratings dominate). Both reward models follow the true return without converging "
            "to it (Figs. 6-5, 6-6), which PI^BB does not mind. In the multi GP, segments 1, 3 and 4 stay zero "
            "functions and all further queries go to segment 2 (Fig. 6-7). PI^BB on the programmed return is "
            "still significantly better."),
    Section("viapoint_human", "6-3-2", "Viapoint task, human expert", "table-6-3", 8, "viapoint", False, True,
            "With the author as expert (lambda_a raised for human rating noise) the viapoint is tracked more "
            "accurately than with the computer expert: the expert's reward has a steeper gradient around the "
            "viapoint (Fig. 6-12). The multi GP needs more queries, mainly for its initial demonstrations, and "
            "tracks slightly better; PI^BB is still an order of magnitude better."),
    Section("viaplane_computer", "6-4-1", "Viapoint + viaplane task, computer expert", "table-6-4", 13,
            "viapoint_viaplane", False, False,
            "With two objectives the multi GP tracks both better than the single GP, whose viapoint spread is "
            "much larger and whose model overestimates returns and needs severe corrections (Fig. 6-15); the "
            "multi GP learns more stably (Fig. 6-16) and its segment 4 shows the viaplane as an optimal line "
            "(Fig. 6-17). The single GP still needs fewer queries in total, the multi GP fewer during learning. "
            "PI^BB tracks best, by an order of magnitude on the viaplane."),
    Section("viaplane_human", "6-4-2", "Viapoint + viaplane task, human expert", "table-6-5", 18,
            "viapoint_viaplane", False, True,
            "A human expert can teach the two-objective task as well; here the single GP gives the better "
            "trajectory and the multi GP needs fewer queries. The multi GP queries segments in batches (first "
            "segment 4, then segment 2). The two trials shown are exceptionally good; there is an element of "
            "chance, and the expert must balance the two objectives' rating scales."),
    Section("viaplane_var_computer", "6-5-1", "Viapoint + viaplane task with variance features, computer expert",
            "table-6-6", 23, "viapoint_viaplane", True, False,
            "Adding each segment's variance of x and y to the features improves the computer-expert results: the "
            "viaplane SSE drops significantly against Section 6-4, the viapoint distance drops too (especially "
            "for the single GP), and the queries increase slightly. The multi GP learns the reward much more "
            "accurately than the single GP, whose GP now has 16 inputs (Figs. 6-25, 6-26)."),
    Section("viaplane_var_human", "6-5-2", "Viapoint + viaplane task with variance features, human expert",
            "table-6-7", 27, "viapoint_viaplane", True, True,
            "With a human expert the variance features do not help: rating flatness as well as closeness to the "
            "plane is hard for a person, tracking and query numbers are worse than in Section 6-4-2, and the multi "
            "GP puts most of its queries in segment 2."),
)}

METHODS = ("single", "multi", "pibb")
METHOD_LABELS = {"single": "single GP", "multi": "multi GP", "pibb": "PI^BB RL"}
THESIS_COLUMNS = {"single": "single_gp", "multi": "multi_gp", "pibb": "pibb"}
SOURCE_LABELS = {"computer": "", "simulated": " (simulated rater)", "human": " (human expert)", "true": ""}
#: The reproduced summary entry (see :func:`sarl_lib.experiments.measures_summary`) behind each key of a
#: thesis column; the thesis's viaplane SSE is the original summary's 600..800 sum (facts §7.2).
OURS = {
    "viapoint_distance_mean": "viapoint_distance_mean", "viapoint_distance_std": "viapoint_distance_std",
    "viaplane_sse_mean": "viaplane_sse_summary_mean", "viaplane_sse_std": "viaplane_sse_summary_std",
    "n_initial_queries": "n_initial_queries_mean", "n_queries_mean": "n_queries_mean",
    "n_queries_std": "n_queries_std",
    # human-expert tables: one trial per method in the thesis; the mean over this run's trials
    "viapoint_distance": "viapoint_distance_mean", "viaplane_sse": "viaplane_sse_summary_mean",
    "n_queries": "n_queries_mean",
}
#: Where the spread of a human-expert table's PI^BB column comes from (the same baseline runs).
SPREAD_FROM = {"table-6-3": "table-6-2", "table-6-5": "table-6-4", "table-6-7": "table-6-4"}
FLAG = "†"


def results_dir() -> Path:
    """``report/results``: one JSON record per chapter-6 experiment."""
    return paths.report_dir() / "results"


# -- records -----------------------------------------------------------------------------------------------
def method_record(results: Sequence[Any], *, source: str, config: Mapping[str, Any] | None,
                  expert: Mapping[str, Any] | None, sessions: Sequence[str] = ()) -> dict[str, Any]:
    """One method of an experiment: its trials' measures (:func:`sarl_lib.experiments.trial_measures`) and
    their summary. ``source`` is "computer", "simulated" (the simulated rater), "human" (recorded
    sessions, named in ``sessions``) or "true" (PI^BB on the programmed return)."""
    if source not in SOURCE_LABELS:
        raise ValueError(f"source must be one of {', '.join(map(repr, SOURCE_LABELS))}; got {source!r}")
    measures = [experiments.trial_measures(r) for r in results]
    return {"source": source, "config": _plain(config), "expert": _plain(expert), "sessions": list(sessions),
            "trials": measures, "summary": experiments.measures_summary(measures)}


def experiment_record(experiment: str, parameters: Mapping[str, Any], methods: Mapping[str, dict]) -> dict:
    """The record of one chapter-6 run: its parameters and one :func:`method_record` per method."""
    section = SECTIONS[experiment]
    missing = [m for m in METHODS if m not in methods]
    if missing:
        raise ValueError(f"{experiment}: no record for method(s) {', '.join(missing)}")
    return {"experiment": experiment, "section": section.section, "table": section.table,
            "parameters": _plain(dict(parameters)), "methods": {m: methods[m] for m in METHODS}}


def _plain(value: Any) -> Any:
    """JSON-able, with NaN and infinities as None (strict JSON)."""
    value = experiments._plain(value)
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps(record: Mapping[str, Any]) -> str:
    """Canonical JSON text of a record (sorted keys, NaN as null): equal records give equal bytes."""
    return json.dumps(_plain(dict(record)), indent=1, sort_keys=True, allow_nan=False) + "\n"


def save_record(record: Mapping[str, Any], folder: Path | None = None) -> Path:
    """Write ``record`` to ``<folder>/<experiment>.json`` (default ``report/results``), atomically."""
    folder = paths.ensure(Path(folder or results_dir()))
    final = folder / f"{record['experiment']}.json"
    tmp = folder / f".{final.name}.{os.getpid()}.tmp"
    tmp.write_text(dumps(record))
    os.replace(tmp, final)
    return final


def load_records(folder: Path | None = None) -> dict[str, dict]:
    """The records present under ``folder`` (default ``report/results``), in :data:`SECTIONS` order."""
    folder = Path(folder or results_dir())
    out = {}
    for name in SECTIONS:
        path = folder / f"{name}.json"
        if path.exists():
            out[name] = json.loads(path.read_text())
    return out


def _num(value: Any) -> float:
    return float("nan") if value is None else float(value)


# -- Tables 6-2 ... 6-7 ------------------------------------------------------------------------------------
def column_label(method: str, source: str) -> str:
    """Label of a method's columns: "single GP", "multi GP (simulated rater)", "PI^BB RL"."""
    return METHOD_LABELS[method] + SOURCE_LABELS[source]


def flag_status(value: float, thesis: float, spread: float | None) -> str:
    """"outside" if ``value`` lies outside ``thesis`` ± ``spread``, "within" if inside, "" without a spread."""
    if spread is None or not all(map(math.isfinite, (_num(value), _num(thesis), _num(spread)))):
        return ""
    return "outside" if abs(value - thesis) > spread + 1e-12 * max(1.0, abs(thesis)) else "within"


def _spread(table: str, method: str, key: str, thesis_all: Mapping[str, Any]) -> float | None:
    column = thesis_all[table]["columns"][THESIS_COLUMNS[method]]
    if key == "n_initial_queries":
        return 0.0
    if key.endswith("_mean"):
        return column.get(key[: -len("_mean")] + "_std")
    if key.endswith("_std"):
        return None
    if method == "pibb" and table in SPREAD_FROM:  # the same baseline runs as the computer-expert table
        return thesis_all[SPREAD_FROM[table]]["columns"]["pibb"].get(f"{key}_std")
    return None


def results_table(record: Mapping[str, Any], thesis_all: Mapping[str, Any] | None = None):
    """The thesis's table of ``record``'s experiment, reproduced: one row per measure of the thesis's table,
    per method a column with the reproduced value and one with the thesis's.

    Returns ``(table, flags)``: a pandas DataFrame and ``{(measure, method): "within" | "outside" | ""}``.
    """
    import pandas as pd
    from sarl_lib.runs import params as params

    thesis_all = thesis_all or params.thesis_values()
    name = record["table"]
    thesis = thesis_all[name]
    data: dict[str, list] = {"measure": [r[0] for r in thesis["rows"]], "unit": [r[1] for r in thesis["rows"]]}
    flags: dict[tuple[str, str], str] = {}
    for method in METHODS:
        rec = record["methods"][method]
        label = column_label(method, rec["source"])
        column = thesis["columns"][THESIS_COLUMNS[method]]
        ours, theirs = [], []
        for measure, _unit, key in thesis["rows"]:
            value = _num(rec["summary"].get(OURS[key]))
            ours.append(value)
            theirs.append(_num(column.get(key)))
            flags[(measure, method)] = flag_status(value, theirs[-1], _spread(name, method, key, thesis_all))
        data[f"{label}: reproduced"] = ours
        data[f"{METHOD_LABELS[method]}: thesis"] = theirs
    return pd.DataFrame(data), flags


def marked_table(table, flags: Mapping[tuple[str, str], str], record: Mapping[str, Any], digits: int = 3):
    """``table`` as text with :data:`FLAG` after each reproduced value outside the thesis's spread."""
    out = table.astype(object).copy()
    for method in METHODS:
        col = f"{column_label(method, record['methods'][method]['source'])}: reproduced"
        for i, measure in enumerate(table["measure"]):
            text = experiments.format_number(table.loc[i, col], digits)
            out.loc[i, col] = f"{text} {FLAG}" if flags.get((measure, method)) == "outside" else text
    return out


def table_caption(record: Mapping[str, Any], thesis_all: Mapping[str, Any] | None = None) -> str:
    """The caption of a reproduced table: the thesis's, what was run, what the marks mean. Deterministic."""
    from sarl_lib.runs import params as params

    thesis_all = thesis_all or params.thesis_values()
    name = record["table"]
    number = name.split("-", 1)[1]
    p = record["parameters"]
    parts = [f"Table {number} (thesis Section {record['section']}): {thesis_all[name]['caption']}",
             f"Reproduced with profile `{p.get('profile', '?')}`: "
             + "; ".join(f"{METHOD_LABELS[m]} {record['methods'][m]['summary']['n_trials']} trial(s)" for m in METHODS)
             + f"; {p.get('n_updates', '?')} policy updates."]
    sources = {record["methods"][m]["source"] for m in ("single", "multi")}
    if "simulated" in sources:
        parts.append("SIMULATED: no recorded human session, so a simulated rater stands in for the person "
                     "(sarl_lib.experts.SimulatedHumanExpert: its own 0-10 scale, monotone in the true return, "
                     f"judgement noise sigma = {p.get('sigma_single', '?')}); the thesis's column is one session of its author.")
    if "human" in sources:
        names = sorted({s for m in ("single", "multi") for s in record["methods"][m]["sessions"]})
        parts.append(f"Human expert: recorded sessions {', '.join(names)} (ratings/).")
    parts.append(f"{FLAG} = reproduced mean outside the thesis's mean ± one standard deviation (its trial-to-trial "
                 "spread; rows without a thesis spread are not marked).")
    if any(r[2].startswith("viaplane") for r in thesis_all[name]["rows"]):
        parts.append("Viaplane SSE over samples 600-800, the original summary's sum that the thesis reports "
                     "(the expert sums 601-800); the thesis prints its unit as m, it is m^2.")
    parts.append("Expert queries include the initial demonstrations, as the thesis counts them.")
    return " ".join(parts)


def save_results_table(record: Mapping[str, Any], folder: Path | None = None,
                       thesis_all: Mapping[str, Any] | None = None) -> list[Path]:
    """Write ``report/tables/table-6-N.csv`` (numbers only) and ``.md`` (marked) for ``record``."""
    table, flags = results_table(record, thesis_all)
    return experiments.save_table(table, record["table"], folder=folder, caption=table_caption(record, thesis_all),
                                  markdown=marked_table(table, flags, record))


def flagged(record: Mapping[str, Any], thesis_all: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:
    """The reproduced numbers of ``record``'s table outside the thesis's spread, one dict each."""
    from sarl_lib.runs import params as params

    thesis_all = thesis_all or params.thesis_values()
    table, flags = results_table(record, thesis_all)
    keys = {r[0]: r[2] for r in thesis_all[record["table"]]["rows"]}
    out = []
    for (measure, method), status in flags.items():
        if status == "outside":
            label = column_label(method, record["methods"][method]["source"])
            row = table[table["measure"] == measure].iloc[0]
            ours, theirs = float(row[f"{label}: reproduced"]), float(row[f"{METHOD_LABELS[method]}: thesis"])
            spread = _num(_spread(record["table"], method, keys[measure], thesis_all))
            out.append({"table": record["table"], "measure": measure, "method": label, "reproduced": ours,
                        "thesis": theirs, "thesis std": spread,
                        "difference / thesis std": (ours - theirs) / spread if spread > 0 else float("nan"),
                        "difference / standard error of the thesis's 20-run mean":
                            (ours - theirs) / (spread / math.sqrt(20)) if spread > 0 else float("nan")})
    return out


#: Why a reproduced number can differ from the thesis's (shown with the flags in chapter 7 and the index).
WHY_DIFFERENT = (
    "A reproduced mean can leave the thesis's mean ± std for reasons that are not sampling: "
    "(1) the arm is simulated by pybullet with correct physics, while the original integrated its own equations "
    "of motion with a factor-2 gravity term and used a quirky controller and a 1 mm-step IK (facts §9.3, §10.1; "
    "the initial rollout differs in the 4th digit, the learners adapt to whichever plant they get); "
    "(2) the GP hyperparameters are searched to the optimum within documented bounds, while the original ran gpml's "
    "conjugate-gradient minimize for at most 100 evaluations with only a lower clamp (facts §6.3): different "
    "models ask different queries; (3) the query loop follows the thesis's Algorithms 2/3 (stop when the best "
    "candidate is already rated), the original continued with the next candidate (facts §5.3); "
    "(4) the thesis's columns are themselves samples of 20 runs (or of 2, facts §5.7), so a mean differs from "
    "another 20-run mean by about std/sqrt(10) by chance alone; the last column of the list compares the "
    "difference with the standard error of the thesis's mean.")


def typical_trial(trials: Sequence[Mapping[str, Any]]) -> int:
    """Index of the trial with the median viapoint distance (the lower median for an even number): the
    typical run whose convergence and reward surfaces the figures show."""
    order = sorted(range(len(trials)), key=lambda i: (trials[i]["viapoint_distance"], i))
    return order[(len(order) - 1) // 2]


def details_table(record: Mapping[str, Any]):
    """Measures of an experiment that the thesis's table lacks: the expert's 601-800 SSE, queries during
    learning and per segment, rollouts per trial, the final model-vs-true return gap."""
    import pandas as pd

    rows = []
    for method in METHODS:
        rec = record["methods"][method]
        s, trials = rec["summary"], rec["trials"]
        by_seg = [t["active_by_segment"] for t in trials if t["active_by_segment"] is not None]
        gaps = [t["final_model_return"] - t["final_true_return"] for t in trials if t["final_model_return"] is not None]
        rows.append({
            "method": column_label(method, rec["source"]), "trials": int(s["n_trials"]),
            "SSE viaplane 601-800 mean [m^2]": s["viaplane_sse_mean"], "SSE viaplane 601-800 std [m^2]": s["viaplane_sse_std"],
            "queries during learning, mean": s["n_active_queries_mean"],
            "queries during learning, std": s["n_active_queries_std"],
            **{f"queries in segment {k + 1}, mean": (float(np.mean([b[k] for b in by_seg])) if by_seg else float("nan"))
               for k in range(4)},
            "trials with more than 50 queries": sum(t["n_queries"] > 50 for t in trials),
            "rollouts per trial": int(max(t["n_rollouts"] for t in trials)),
            "final model - true return, mean": float(np.mean(gaps)) if gaps else float("nan"),
        })
    return pd.DataFrame(rows)


# -- the thesis's conclusions, checked --------------------------------------------------------------------
def welch_t(a: Sequence[float], b: Sequence[float]) -> float:
    """Welch's t statistic of mean(a) - mean(b) (NaN when a variance cannot be estimated)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or len(b) < 2:
        return float("nan")
    se = math.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b))
    return float((a.mean() - b.mean()) / se) if se > 0 else float("nan")


def _values(record, method, key):
    return [t[key] for t in record["methods"][method]["trials"]]


def _mean(record, method, key):
    return float(np.mean(_values(record, method, key)))


def _fmt(x: float, digits: int = 2) -> str:
    return experiments.format_number(float(x), digits)


COMPUTER = ("viapoint_computer", "viaplane_computer", "viaplane_var_computer")
HUMAN = ("viapoint_human", "viaplane_human", "viaplane_var_human")
#: Largest mean viapoint distance of a SARL method in the thesis's computer-expert tables [m]: what the thesis
#: itself calls "reasonable accuracy" (Table 6-4, single GP).
REASONABLE_DISTANCE = 4.18e-2


def conclusions(records: Mapping[str, dict]):
    """The thesis's conclusions (Sections 6-3 ... 6-5, 7-1, 7-2, 7-3), each with the numbers measured here,
    the rule applied and a verdict: "holds", "partly", "does not hold", "not testable" or "missing" (a run
    the check needs has no record). Deterministic given the records."""
    import pandas as pd

    rows = []

    def add(claim, where, measured, rule, verdict):
        rows.append({"claim": claim, "thesis": where, "measured": measured, "rule": rule, "verdict": verdict})

    have = lambda *names: all(n in records for n in names)  # noqa: E731
    sarl = [(n, m) for n in (*COMPUTER, *HUMAN) if n in records for m in ("single", "multi")]

    # 1. reasonable accuracy
    claim = "SARL teaches end-effector tasks with reasonable accuracy"
    if have(*COMPUTER):
        means = {(n, m): _mean(records[n], m, "viapoint_distance") for n in COMPUTER for m in ("single", "multi")}
        initial = float(np.mean([t["initial_viapoint_distance"] for n in COMPUTER
                                 for t in records[n]["methods"]["single"]["trials"]]))
        worst = max(means.values())
        add(claim, "7-2", f"mean viapoint distance {_fmt(min(means.values()))}-{_fmt(worst)} m over the six computer-expert "
            f"methods (initial policy: {_fmt(initial)} m)",
            f"every mean <= {REASONABLE_DISTANCE:g} m, the largest SARL mean of the thesis's computer tables",
            "holds" if worst <= REASONABLE_DISTANCE else "does not hold")
    else:
        add(claim, "7-2", "", "", "missing")

    # 2. queries rarely above 50
    claim = "The number of expert queries rarely exceeds 50"
    if sarl:
        counts = [t["n_queries"] for n, m in sarl for t in records[n]["methods"][m]["trials"]]
        over = sum(c > 50 for c in counts)
        per = ", ".join(f"{n.replace('_', ' ')} {m}: {sum(t['n_queries'] > 50 for t in records[n]['methods'][m]['trials'])}"
                        f"/{len(records[n]['methods'][m]['trials'])}" for n, m in sarl)
        add(claim, "7-2", f"{over} of {len(counts)} SARL trials above 50 ({per}); most {max(counts)}",
            "'rarely': at most a quarter of all SARL trials above 50", "holds" if over <= len(counts) / 4 else "does not hold")
    else:
        add(claim, "7-2", "", "", "missing")

    # 3. rollouts
    claim = "Fewer than 250 rollouts for every experiment"
    if sarl:
        sarl_max = max(t["n_rollouts"] for n, m in sarl for t in records[n]["methods"][m]["trials"])
        pibb = [t["n_rollouts"] for n in records for t in records[n]["methods"]["pibb"]["trials"]]
        init = max(t["n_initial_queries"] for n, m in sarl if m == "single" for t in records[n]["methods"][m]["trials"])
        measured = (f"SARL {sarl_max} rollouts per trial ({init} initial demonstrations + {sarl_max - init} for the "
                    f"policy updates); PI^BB {max(pibb) if pibb else '-'}")
        verdict = "holds" if sarl_max <= 250 else ("partly" if sarl_max - init <= 250 else "does not hold")
        add(claim, "6-2, 7-2", measured, "at most 250 rollouts per trial; 'partly' if only without the initial "
            "demonstrations", verdict)
    else:
        add(claim, "6-2, 7-2", "", "", "missing")

    # 4. single vs multi on the viapoint task
    claim = "Viapoint task: the single GP is as accurate with significantly fewer queries than the multi GP"
    if have("viapoint_computer"):
        r = records["viapoint_computer"]
        tq = welch_t(_values(r, "multi", "n_queries"), _values(r, "single", "n_queries"))
        td = welch_t(_values(r, "single", "viapoint_distance"), _values(r, "multi", "viapoint_distance"))
        measured = (f"queries single {_fmt(_mean(r, 'single', 'n_queries'), 3)} vs multi {_fmt(_mean(r, 'multi', 'n_queries'), 3)} "
                    f"(t = {tq:.1f}); distance single {_fmt(_mean(r, 'single', 'viapoint_distance'))} vs multi "
                    f"{_fmt(_mean(r, 'multi', 'viapoint_distance'))} m (t = {td:.1f})")
        fewer, similar = tq > 2, abs(td) < 2 or td < 0
        verdict = "holds" if fewer and similar else ("partly" if fewer or similar else "does not hold")
        add(claim, "6-3-1, 7-2", measured, "Welch t > 2 for fewer queries; distance not significantly worse "
            "(t < 2)", verdict if not math.isnan(tq) else "not testable")
    else:
        add(claim, "6-3-1, 7-2", "", "", "missing")

    # 5. complex tasks: similar accuracy
    claim = "Two-objective task: rating segments performs similarly to rating whole trajectories"
    if have("viaplane_computer", "viaplane_var_computer"):
        parts, similar = [], []
        for n in ("viaplane_computer", "viaplane_var_computer"):
            r = records[n]
            for key, unit in (("viapoint_distance", "m"), ("viaplane_sse_summary", "m^2")):
                t = welch_t(_values(r, "single", key), _values(r, "multi", key))
                similar.append(abs(t) < 2 if not math.isnan(t) else None)
                parts.append(f"{n.replace('_', ' ')} {key.split('_')[0]}: single {_fmt(_mean(r, 'single', key))} vs "
                             f"multi {_fmt(_mean(r, 'multi', key))} {unit} (t = {t:.1f})")
        verdict = ("not testable" if None in similar else "holds" if all(similar) else
                   "partly" if any(similar) else "does not hold")
        add(claim, "7-2", "; ".join(parts), "|Welch t| < 2 for every measure", verdict)
    else:
        add(claim, "7-2", "", "", "missing")

    # 6. overall: single less accurate, fewer queries
    claim = "Overall the single GP tracks less accurately but uses fewer queries than the multi GP"
    if have(*COMPUTER):
        acc = [_mean(records[n], "single", "viapoint_distance") > _mean(records[n], "multi", "viapoint_distance") for n in COMPUTER]
        q = [_mean(records[n], "single", "n_queries") < _mean(records[n], "multi", "n_queries") for n in COMPUTER]
        add(claim, "7-1", f"single GP farther from the viapoint in {sum(acc)} of 3 computer experiments; fewer queries "
            f"in {sum(q)} of 3", "both in all three", "holds" if all(acc) and all(q) else
            ("partly" if any(acc) or any(q) else "does not hold"))
    else:
        add(claim, "7-1", "", "", "missing")

    # 7. during learning the multi GP asks less
    claim = "During learning (initial demonstrations aside) the multi GP asks fewer queries than the single GP"
    if have(*COMPUTER):
        parts, ok = [], []
        for n in COMPUTER:
            s, m = _mean(records[n], "single", "n_active_queries"), _mean(records[n], "multi", "n_active_queries")
            ok.append(m < s)
            parts.append(f"{n.replace('_', ' ')}: single {_fmt(s, 3)} vs multi {_fmt(m, 3)}")
        add(claim, "6-3-1, 6-4-1", "; ".join(parts), "multi mean < single mean in every computer experiment",
            "holds" if all(ok) else ("partly" if any(ok) else "does not hold"))
    else:
        add(claim, "6-3-1, 6-4-1", "", "", "missing")

    # 8. PI^BB better
    claim = "PI^BB on the programmed return tracks better than either SARL method"
    if have(*COMPUTER):
        ok, parts = [], []
        for n in COMPUTER:
            r = records[n]
            keys = ("viapoint_distance",) + (("viaplane_sse_summary",) if SECTIONS[n].task != "viapoint" else ())
            for key in keys:
                b = _mean(r, "pibb", key)
                ok.append(all(b < _mean(r, m, key) for m in ("single", "multi")))
            parts.append(f"{n.replace('_', ' ')}: PI^BB {_fmt(_mean(r, 'pibb', 'viapoint_distance'))} m vs "
                         f"{_fmt(_mean(r, 'single', 'viapoint_distance'))} / {_fmt(_mean(r, 'multi', 'viapoint_distance'))} m")
        add(claim, "6-3-1, 6-4-1", "; ".join(parts), "PI^BB mean below both SARL means on every measure",
            "holds" if all(ok) else ("partly" if any(ok) else "does not hold"))
    else:
        add(claim, "6-3-1, 6-4-1", "", "", "missing")

    # 9. variance features help the computer expert
    claim = "Variance features lower the viaplane SSE and the viapoint distance (computer expert)"
    if have("viaplane_computer", "viaplane_var_computer"):
        a, b = records["viaplane_computer"], records["viaplane_var_computer"]
        ok, parts = [], []
        for m in ("single", "multi"):
            for key in ("viaplane_sse_summary", "viapoint_distance"):
                ok.append(_mean(b, m, key) < _mean(a, m, key))
            parts.append(f"{m} GP: SSE {_fmt(_mean(a, m, 'viaplane_sse_summary'))} -> {_fmt(_mean(b, m, 'viaplane_sse_summary'))} m^2, "
                         f"distance {_fmt(_mean(a, m, 'viapoint_distance'))} -> {_fmt(_mean(b, m, 'viapoint_distance'))} m")
        wa, wb = a["parameters"].get("w_plane"), b["parameters"].get("w_plane")
        note = "" if wa == wb else f" (expert's plane weight {wa:g} -> {wb:g}, as in the original's runs: not the features alone)"
        add(claim, "6-5-1", "; ".join(parts) + note, "lower means for both methods on both measures",
            "holds" if all(ok) else ("partly" if any(ok) else "does not hold"))
    else:
        add(claim, "6-5-1", "", "", "missing")

    # 10. the multi GP's acquisition focuses on one segment
    claim = "The segmented acquisition function focuses on one segment and ignores others"
    names = [n for n in ("viaplane_computer", "viaplane_var_computer") if n in records]
    if names:
        shares = []
        for n in names:
            for t in records[n]["methods"]["multi"]["trials"]:
                seg = t["active_by_segment"]
                if seg and sum(seg) > 0:
                    shares.append(max(seg) / sum(seg))
        share = float(np.mean(shares)) if shares else float("nan")
        add(claim, "6-5-2, 7-3", f"the most-queried segment takes {share:.0%} of a multi-GP trial's active queries on "
            "average (two-objective computer experiments)", "share >= 75 %",
            "not testable" if not shares else ("holds" if share >= 0.75 else "does not hold"))
    else:
        add(claim, "6-5-2, 7-3", "", "", "missing")

    # 11-12. claims about people
    for claim, where, name in (("A human expert outperforms the computer expert on the viapoint task", "6-3-2, 7-2",
                                "viapoint_human"),
                               ("Variance features do not help a human expert", "6-5-2", "viaplane_var_human")):
        if name not in records:
            add(claim, where, "", "", "missing")
            continue
        r = records[name]
        sources = {r["methods"][m]["source"] for m in ("single", "multi")}
        d = ", ".join(f"{m} {_fmt(_mean(r, m, 'viapoint_distance'))} m" for m in ("single", "multi"))
        if sources != {"human"}:
            add(claim, where, f"simulated rater: viapoint distance {d}", "needs recorded sessions of a person",
                "not testable")
        else:
            add(claim, where, f"recorded sessions: viapoint distance {d}", "compare with the computer-expert table",
                "see tables")
    table = pd.DataFrame(rows)
    table.insert(0, "#", range(1, len(table) + 1))
    return table


# -- thesis vs original code --------------------------------------------------------------------------
@dataclass(frozen=True)
class Discrepancy:
    """A point where the thesis's text and the original code (facts §9) differ, and what this project does."""

    point: str
    thesis: str
    original: str
    follows: str  # "thesis", "original code", "both agree", "neither"
    detail: str


DISCREPANCIES: tuple[Discrepancy, ...] = (
    Discrepancy("Trials per experiment", "twenty attempts (6-3-1)", "2 at HEAD, 20 in March 2017 (facts §5.7)",
                "thesis", "n_trials = 20 in every computer-expert run and in the PI^BB baselines"),
    Discrepancy("Viapoint term of the return", "Euclidean distance -||x_t - x_v|| (6-1-1)",
                "squared distance -||p_300 - v||^2 (facts §2.3)", "original code",
                "tasks.true_return; the tables report the plain distance, as the thesis"),
    Discrepancy("Rating noise of the viapoint single-GP expert", "zero-mean Gaussian (6-1-1)",
                "sigma * U(0, 1), biased, mean sigma/2 (facts §2.3, §9.2 item 5)", "original code",
                "noise_single: uniform in viapoint_computer; Gaussian in all other computer experts"),
    Discrepancy("Noise level of the multi-GP two-objective experts", "not given",
                "sigma = 0.0032 per objective term, 0.004 elsewhere (facts §0)", "original code",
                "sigma_multi = 0.0032 in viaplane_computer and viaplane_var_computer"),
    Discrepancy("Segments without an objective", "not stated", "rated exactly 0, no noise (facts §2.3, §9.2 item 6)",
                "original code", "experts.ComputerExpert"),
    Discrepancy("Objective weights, two-objective computer expert", "a weight parameter per objective, values not given (6-4-1)",
                "w_point = w_plane = 1 at HEAD (facts §2.3)", "original code", "w_point = w_plane = 1 in viaplane_computer"),
    Discrepancy("Plane weight of the variance-feature experiments", "the 6-4 computer expert is reused (6-5-1)",
                "the advancedx-var results were produced with w_plane = 2 (facts §9.1 item 3)", "original code",
                "w_plane = 2 in viaplane_var_computer, so Table 6-6 is compared with what produced it; the 6-4 vs 6-6 "
                "comparison then changes the weight as well as the features (chapter 7, check 9)"),
    Discrepancy("PI^BB baseline of the two-objective task", "PI^BB with the computer expert as return (6-3-1)",
                "StaticVPAdvancedRewardModel: w_plane = 3, per-segment penalty (facts §2.4, §9.1 item 4)",
                "original code", "baseline_w_plane = 3 (the chapter-2 runs, reused)"),
    Discrepancy("Exploration noise", "variance Sigma_eps = diag(100, 100) (Table 6-1)", "standard deviation 100 (facts §4.1)",
                "original code", "PIBBConfig.std = 100"),
    Discrepancy("EPD threshold lambda_a", "only 'increased' for the human expert (6-3-2)",
                "1e-1, 1e-1, 8e-3, 1e-2, 1e-2, 1e-2 (computer); 1e-1, 1e-1, 1e-1, 3e-2, 1e-1, 5e-2 (manual) (facts §0)",
                "original code", "tol_single / tol_multi of each params/ch6_experiments file"),
    Discrepancy("Number of expert queries", "'Initial number' and 'Average number' rows (Tables 6-2 ...)",
                "the summary counts the initial demonstrations in (facts §7.2, §9.5 item 12)", "both agree",
                "n_queries includes the 8 (single) / 32 (multi) initial ratings"),
    Discrepancy("Viaplane SSE of the tables", "sum over tau_plane, the plane samples (6-1-1)",
                "the summary sums samples 600-800 (201), the expert 601-800 (facts §7.2, §9.5 item 13)", "original code",
                "tables: 600-800; the expert and the per-experiment details table: 601-800"),
    Discrepancy("EPD sigma points", "posterior mean +- 'variance' (4-4-1)",
                "predictive std including the likelihood noise (facts §5.4, §9.4 item 10)", "original code",
                "reward_models.SegmentGP.hypothetical_means"),
    Discrepancy("Query loop", "arg max over the batch; stop when it is already in D or below lambda_a (Alg. 2/3 lines 11-17)",
                "the queried candidate is removed and the loop continues with the rest (facts §5.3)", "thesis",
                "learner.Learner._nominee_loop"),
    Discrepancy("'Already in D' for the multi GP", "tau_+^(i) not in D^(i): per segment (Alg. 3 line 12)",
                "in any segment's D: a rollout is never queried for a second segment (facts §5.6)", "thesis",
                "learner.Learner._in_demonstrations"),
    Discrepancy("GP kernel", "squared exponential (4-3)", "covSEard; the protocols' 'quadratic' is dead (facts §9.1 item 1)",
                "both agree", "gp: ARD squared exponential, hyperparameters re-initialised from the data before every fit"),
    Discrepancy("Plant", "a 2-link arm (1-1)", "own equations of motion with a factor-2 gravity term (facts §9.3 item 7)",
                "neither", "pybullet with correct physics (the bug cannot be kept); 4 sub-steps"),
    Discrepancy("Controller and IK", "not described",
                "C~(1,2) with sin q1; IK in fixed 1 mm Jacobian steps (facts §1.5, §1.6, §9.3)", "neither",
                "ArmConfig(controller_quirk=False, ik='analytic'); both quirks are options"),
    Discrepancy("Singularity penalty", "not described", "-10 once per trajectory (single) or per segment (multi) (facts §2.3)",
                "original code", "tasks.true_return / true_segment_returns"),
    Discrepancy("Policy updates", "'250 rollouts or less' (6-2)", "49 updates: 10 + 48 x 5 = 250 rollouts, plus 8 initial "
                "demonstrations for SARL = 258 (facts §4.4)", "original code", "PIBBConfig.n_updates = 49; chapter 7 check 3"),
    Discrepancy("Time of sample k", "viapoint at t = 3 s", "stored after step k, plotted at (k - 1) dt (facts §9.3 item 9)",
                "neither", "plotting: sample k at k dt (the viapoint sample 300 at 3.00 s)"),
    Discrepancy("Human expert", "the author, one session per method (6-3-2 ...)", "manual rating windows (facts §8)",
                "neither", "recorded sessions (ratings/) when present, else a simulated rater, labelled 'simulated'"),
)


def discrepancy_table():
    """:data:`DISCREPANCIES` as a DataFrame."""
    import pandas as pd

    return pd.DataFrame([{"point": d.point, "thesis": d.thesis, "original code": d.original,
                          "project follows": d.follows, "how": d.detail} for d in DISCREPANCIES])


# -- the index page ------------------------------------------------------------------------------------
CHAPTER_TITLES = {1: "Introduction", 2: "Policy learning (PI^BB)", 3: "Reward learning", 4: "Active reward learning",
                  5: "Segmented active reward learning", 6: "Experimental results", 7: "Conclusions",
                  8: "Beyond the thesis"}

_CSS = """body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.5em 0 1.5em;font-size:.85em}td,th{border:1px solid #ccc;padding:.25em .5em}
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}td.thesis{color:#555;background:#fafafa}
td.outside{background:#fde2e2;font-weight:bold}td.within{background:#e6f4e6}figure{margin:1em 0}img{max-width:100%}
figcaption{font-size:.85em;color:#555}.simulated{color:#a15c00;font-weight:bold}code{background:#f3f3f3}"""


def figure_chapter(name: str) -> tuple[int, float, str]:
    """Sort key of a figure or table name: (chapter, number, name); chapter 99 when the name tells none."""
    m = re.match(r"(?:fig|table)-(\d+)-(\d+)", name)
    if m:
        return int(m.group(1)), float(m.group(2)), name
    m = re.match(r"ch(\d+)-", name)
    if m:
        return int(m.group(1)), 1e6, name
    return 99, 1e6, name


def _cell(value: Any, cls: str = "") -> str:
    text = experiments.format_number(value) if not isinstance(value, str) else value
    numeric = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    classes = " ".join(c for c in (cls, "num" if numeric else "") if c)
    return f"<td class='{classes}'>{html.escape(text)}</td>" if classes else f"<td>{html.escape(text)}</td>"


def html_table(df, cell_classes: Mapping[tuple[int, str], str] | None = None) -> str:
    """``df`` as an HTML table; ``cell_classes[(row, column)]`` adds a CSS class to a cell."""
    cell_classes = cell_classes or {}
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    body = []
    for i, row in enumerate(df.itertuples(index=False)):
        cells = []
        for col, value in zip(df.columns, row):
            cls = cell_classes.get((i, col), "thesis" if str(col).endswith(": thesis") else "")
            cells.append(_cell(value, cls))
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def _results_html(record, thesis_all) -> str:
    table, flags = results_table(record, thesis_all)
    classes = {}
    for method in METHODS:
        col = f"{column_label(method, record['methods'][method]['source'])}: reproduced"
        for i, measure in enumerate(table["measure"]):
            if flags.get((measure, method)):
                classes[(i, col)] = flags[(measure, method)]
    caption = html.escape(table_caption(record, thesis_all))
    caption = caption.replace("SIMULATED", "<span class='simulated'>SIMULATED</span>")
    return f"<p>{caption}</p>" + html_table(table, classes)


def _provenance_rows(report: Path):
    import pandas as pd

    rows = []
    for path in sorted(report.glob("**/*.provenance.json")):
        try:
            rec = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        exps = rec.get("experiments", {})
        rows.append({"notebook": path.relative_to(report).as_posix().replace(".provenance.json", ""),
                     "commit": (rec.get("commit") or "?")[:10], "dirty": rec.get("dirty"),
                     "lock sha256": (rec.get("environment_lock_sha256") or "?")[:12],
                     "cvxpy solver": rec.get("cvxpy_solver"), "wall time [s]": rec.get("wall_time_s"),
                     "trials computed": sum(e.get("n_computed", 0) for e in exps.values()),
                     "trials cached": sum(e.get("n_cached", 0) for e in exps.values())})
    return pd.DataFrame(rows)


def write_index(report: Path | None = None, thesis_all: Mapping[str, Any] | None = None) -> Path:
    """``report/index.html``: the chapter-6 tables beside the thesis's (flags marked), the conclusions, the
    discrepancy list, every figure and table of report/ by chapter, links to the executed notebooks and
    the provenance of each. Only reads report/; written atomically."""
    import pandas as pd
    from sarl_lib.runs import params as params
    from sarl_lib.runs import provenance as provenance

    report = Path(report or paths.report_dir())
    thesis_all = thesis_all or params.thesis_values()
    records = load_records(report / "results")
    tables_dir, figures_dir = report / "tables", report / "figures"
    out = ["<!doctype html><html><head><meta charset='utf-8'><title>sarl: Segmented active reward learning, "
           f"reproduced</title><style>{_CSS}</style></head><body>",
           "<h1>Segmented active reward learning, reproduced</h1>"]
    state = provenance.git_state()
    profiles = sorted({r["parameters"].get("profile", "?") for r in records.values()})
    out.append(f"<p>Built from commit <code>{html.escape(str(state['commit']))}</code>"
               f"{' (working tree dirty)' if state['dirty'] else ''}; profile {', '.join(profiles) or '-'}. Each reproduced "
               "number stands beside the thesis's; a red cell lies outside the thesis's mean ± one standard deviation, a "
               "green one inside. Executed notebooks: "
               + ", ".join(f"<a href='{html.escape(p.relative_to(report).as_posix())}'>{html.escape(p.stem)}</a>"
                           for p in sorted(report.glob("**/*.ipynb")) if "params" not in p.parts) + ".</p>")
    flags = [f for r in records.values() for f in flagged(r, thesis_all)]
    out.append("<h2>Chapter 6: results tables</h2>")
    t61 = tables_dir / "table-6-1.csv"
    if t61.exists():
        out.append("<h3>Table 6-1: design parameters of PI^BB (as used; chapter 2)</h3>" + html_table(pd.read_csv(t61)))
    for name, record in records.items():
        sec = SECTIONS[name]
        out.append(f"<h3 id='{record['table']}'>{html.escape(record['table'].replace('table-', 'Table '))}: {html.escape(sec.title)} "
                   f"(Section {sec.section})</h3>" + _results_html(record, thesis_all))
        out.append(f"<p><em>The thesis:</em> {html.escape(sec.claim)}</p>")
    out.append(f"<h3>Numbers outside the thesis's spread ({len(flags)})</h3>")
    out.append(html_table(pd.DataFrame(flags)) if flags else "<p>None.</p>")
    out.append(f"<p>{html.escape(WHY_DIFFERENT)}</p>")
    conc = tables_dir / "ch7-conclusions.csv"
    if conc.exists():
        out.append("<h2>Chapter 7: the thesis's conclusions, checked</h2>" + html_table(pd.read_csv(conc)))
    from sarl_lib.report import chapter8  # chapter 8's verdicts and tables (its own module)
    out.append(chapter8.index_section(report, thesis_all))
    out.append("<h2>Where the thesis and the original code differ, and what this project follows</h2>"
               + html_table(discrepancy_table()))
    out.append("<h2>Figures</h2>")
    figures = sorted((p for p in figures_dir.glob("*.png")), key=lambda p: figure_chapter(p.stem)) if figures_dir.exists() else []
    chapter = None
    for fig in figures:
        ch = figure_chapter(fig.stem)[0]
        if ch != chapter:
            chapter = ch
            out.append(f"<h3>Chapter {ch}: {html.escape(CHAPTER_TITLES.get(ch, ''))}</h3>" if ch != 99 else "<h3>Other</h3>")
        label = fig.stem
        if ch == 6:
            sec = next((s for s in SECTIONS.values() if label.split("-")[2].isdigit()
                        and int(label.split("-")[2]) in s.figures.values()), None)
            if sec is not None and sec.experiment in records:
                src = {records[sec.experiment]["methods"][m]["source"] for m in ("single", "multi")}
                label += f" (Section {sec.section}" + (", SIMULATED rater" if "simulated" in src else "") + ")"
        pdf = fig.with_suffix(".pdf")
        link = f" <a href='figures/{html.escape(pdf.name)}'>pdf</a>" if pdf.exists() else ""
        out.append(f"<figure><img src='figures/{html.escape(fig.name)}' alt='{html.escape(fig.stem)}'>"
                   f"<figcaption>{html.escape(label)}{link}</figcaption></figure>")
    out.append("<h2>Other tables</h2>")
    skip = {"table-6-1"} | {r["table"] for r in records.values()} | {"ch7-conclusions"} | set(chapter8.TABLE_STEMS)
    for csv in sorted(tables_dir.glob("*.csv"), key=lambda p: figure_chapter(p.stem)) if tables_dir.exists() else []:
        if csv.stem in skip:
            continue
        out.append(f"<h3>{html.escape(csv.stem)}</h3>" + html_table(pd.read_csv(csv)))
    runs = provenance.reproduce_runs(report)
    if runs:
        keys = ("started_at", "profile", "wall_time_s", "notebooks", "trials_computed", "trials_cached", "commit", "dirty", "cpu_count")
        table = pd.DataFrame([{k: (r.get(k) if k != "commit" else (r.get(k) or "?")[:10]) for k in keys} | 
                              {"notebooks rebuilt": len(r.get("notebooks_rebuilt", []))} for r in runs[-10:]])
        out.append("<h2>make reproduce runs</h2><p>Wall time of the last runs (report/logs/reproduce.jsonl).</p>"
                   + html_table(table))
    prov = _provenance_rows(report)
    if len(prov):
        out.append("<h2>Provenance</h2><p>Per notebook (details in <code>report/*.provenance.json</code>): commit, "
                   "dirty tree, lock hash, solver, wall time of the run and of each experiment's trials.</p>"
                   + html_table(prov))
    out.append("</body></html>\n")
    final = report / "index.html"
    tmp = report / f".index.html.{os.getpid()}.tmp"
    paths.ensure(report)
    tmp.write_text("\n".join(out))
    os.replace(tmp, final)
    return final


#: The tables ``make reproduce`` must leave in report/tables (a contract with the users of the report).
REQUIRED_TABLES = tuple(f"table-6-{n}" for n in range(1, 8))


def missing_tables(folder: Path | None = None) -> list[str]:
    """Files of :data:`REQUIRED_TABLES` (``.csv`` and ``.md``) missing from ``folder`` (report/tables)."""
    folder = Path(folder or paths.tables_dir())
    return [f"{t}.{ext}" for t in REQUIRED_TABLES for ext in ("csv", "md") if not (folder / f"{t}.{ext}").exists()]


def finish(started: float, profile: str) -> dict[str, Any]:
    """End of ``make reproduce``: record its wall time (:func:`sarl_lib.provenance.record_reproduce`), check
    that every required table exists, and rewrite the index page (which shows the run records)."""
    from sarl_lib.runs import provenance as provenance

    rec = provenance.record_reproduce(started, profile)
    missing = missing_tables()
    if missing:
        raise SystemExit(f"error: make reproduce left no {', '.join(missing)} in {paths.relative(paths.tables_dir())}")
    write_index()
    return rec


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sarl_lib.report tables | index | finish --started T --profile P``."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m sarl_lib.report")
    sub = parser.add_subparsers(dest="what", required=True)
    sub.add_parser("tables", help="rewrite Tables 6-2 ... 6-7 from report/results")
    sub.add_parser("index", help="rewrite report/index.html")
    fin = sub.add_parser("finish", help="record a make reproduce run, check the tables, rewrite the index")
    fin.add_argument("--started", type=float, required=True)
    fin.add_argument("--profile", required=True)
    args = parser.parse_args(argv)
    if args.what == "tables":
        for record in load_records().values():
            for path in save_results_table(record):
                print(paths.relative(path))
    elif args.what == "index":
        print(paths.relative(write_index()))
    else:
        rec = finish(args.started, args.profile)
        print(f"reproduce ({args.profile}): {rec['wall_time_s']:.0f} s, {len(rec['notebooks_rebuilt'])} of "
              f"{rec['notebooks']} notebooks rebuilt, {rec['trials_computed']} trials computed, "
              f"{rec['trials_cached']} from the cache; report/index.html")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
