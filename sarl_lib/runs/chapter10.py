"""Chapter 10's trials: every thesis-versus-code decision that can move a number, ablated.

A *cell* is one chapter-6 computer-expert experiment and SARL method ("viapoint_computer single"). An
*ablation* changes one decision of the project (the report's table "Where the thesis and the original code
differ", ``params/conclusions.yaml``, or one of the reasons a mean can move that it names: the search, the
query loop, the plant) to the other side, or to a documented alternative, and nothing else: its config and
expert differ from chapter 6's in the one field of :data:`ABLATIONS` (the tests check this). Each runs with
chapter 6's seeds on the cells it affects; the baseline of every comparison is chapter 6's own trials (same
config, expert and seeds: read from the trial cache).

Which ablations run on which cells with how many trials is the run's parameters' (``params/
ch10_deviations.yaml``): the flagged cells get every ablation that affects them, the others fewer.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

from sarl_lib import deviations, thesis
from sarl_lib.learner import LearnerConfig
from sarl_lib.runs import trials

#: One ablation: its decision (the ``point`` of the decisions table, or the reason of ``why_different``
#: it tests, in parentheses), what the other side is, which methods and tasks it can affect, and the change.
Change = Callable[[LearnerConfig, Any, Mapping[str, Any]], tuple[LearnerConfig, Any]]


@dataclass(frozen=True)
class Ablation:
    """One decision switched to its other side.

    Attributes
    ----------
    name : key (parameters, tables, record).
    point : the decisions table's ``point`` it tests (``params/conclusions.yaml``), or a reason of its
        ``why_different`` paragraph in parentheses.
    label : what the variant does, for tables.
    kinds : the SARL methods it can change ("single", "multi").
    tasks : the tasks it can change ("viapoint", "viapoint_viaplane").
    experiments : only these chapter-6 experiments (empty: every one of the tasks).
    also : further decisions-table points the one change covers (the original's plant is its integration,
        controller and IK together).
    change : ``(cfg, expert, parameters) -> (cfg, expert)``, the one change.
    """

    name: str
    point: str
    label: str
    kinds: tuple[str, ...]
    tasks: tuple[str, ...]
    change: Change
    experiments: tuple[str, ...] = ()
    also: tuple[str, ...] = ()

    def affects(self, experiment: str, task: str, kind: str) -> bool:
        return (
            kind in self.kinds
            and task in self.tasks
            and (not self.experiments or experiment in self.experiments)
        )


BOTH, ALL_TASKS = ("single", "multi"), ("viapoint", "viapoint_viaplane")


def _loop(**changes) -> Change:
    def change(cfg, expert, p):
        return dataclasses.replace(cfg, deviations=dataclasses.replace(cfg.deviations, **changes)), expert

    return change


def _search(method: str) -> Change:
    return lambda cfg, expert, p: (dataclasses.replace(cfg, gp_method=method), expert)


def _expert(**changes) -> Change:
    return lambda cfg, expert, p: (
        cfg,
        dataclasses.replace(expert, cfg=dataclasses.replace(expert.cfg, **changes)),
    )


def _objectiveless(cfg, expert, p):
    devs = deviations.ExpertDeviations(objectiveless_segments="noisy")
    return cfg, dataclasses.replace(expert, cfg=dataclasses.replace(expert.cfg, deviations=devs))


def _task(**changes) -> Change:
    """A task change seen by the expert (its ratings) and the learner (its validation returns) alike."""

    def change(cfg, expert, p):
        task = dataclasses.replace(cfg.task, **changes)
        return dataclasses.replace(cfg, task=task), dataclasses.replace(expert, task=task)

    return change


def _tol(cfg, expert, p):
    return dataclasses.replace(cfg, tol=cfg.tol * float(p["tol_factor"])), expert


def _plant(cfg, expert, p):
    """The original's plant (facts §1.2, §1.5, §1.6): its RK4 integration over 2 sub-steps (the analytic
    plant; its factor-2 gravity term sits in plant and controller alike and cancels, facts §9.3 item 7),
    the controller quirk and the 1 mm IK. Where a rollout's reference leaves the arm's reach the original's
    run failed (facts §9.5 item 14) and the 1 mm IK raises; here such points are first clipped to the reach,
    as the default analytic IK does (``ik="jacobian_1mm_clipped"``), so every trial runs."""
    arm = dataclasses.replace(
        cfg.arm, plant="analytic_rk4", substeps=2, controller_quirk=True, ik="jacobian_1mm_clipped"
    )
    return dataclasses.replace(cfg, arm=arm), expert


def _exploration(cfg, expert, p):
    return dataclasses.replace(
        cfg, pibb=dataclasses.replace(cfg.pibb, std=float(p["thesis_exploration_std"]))
    ), expert


#: Every ablation, in the order of the tables.
ABLATIONS: tuple[Ablation, ...] = (
    Ablation(
        "query_loop",
        "Query loop",
        "query loop: the next candidate after a query (original, facts §5.3)",
        BOTH,
        ALL_TASKS,
        _loop(query_loop="next_candidate"),
    ),
    Ablation(
        "search_original",
        "(the hyperparameter search)",
        "search: the original's PR conjugate gradients, 100 evaluations, no box, -10 clamp (facts §6.3)",
        BOTH,
        ALL_TASKS,
        _search("cg-gpml"),
    ),
    Ablation(
        "search_previous_stop",
        "(the search's stopping rule)",
        "search: ours, also stopped on a small relative decrease (the previous round's rule)",
        BOTH,
        ALL_TASKS,
        _search("trust-region-ftol"),
    ),
    Ablation(
        "search_open_box",
        "(the hyperparameter start and bounds)",
        "search: ours in the original's box (log values >= -10, no upper bound)",
        BOTH,
        ALL_TASKS,
        _search("trust-region-open"),
    ),
    Ablation(
        "sigma_points",
        "EPD sigma points",
        "EPD sigma points on the latent std, without the noise (thesis)",
        BOTH,
        ALL_TASKS,
        _loop(sigma_points="latent"),
    ),
    Ablation(
        "already_in_d",
        "'Already in D' for the multi GP",
        "'already in D': a rollout rated in any segment (original, facts §5.6)",
        ("multi",),
        ALL_TASKS,
        _loop(in_demonstrations="any_segment"),
    ),
    Ablation(
        "rating_noise",
        "Rating noise of the viapoint single-GP expert",
        "rating noise: zero-mean Gaussian (thesis)",
        ("single",),
        ("viapoint",),
        _expert(noise="gaussian"),
        ("viapoint_computer",),
    ),
    Ablation(
        "noise_level",
        "Noise level of the multi-GP two-objective experts",
        "noise level 0.004 per term, as every other expert",
        ("multi",),
        ("viapoint_viaplane",),
        _expert(sigma=0.004),
    ),
    Ablation(
        "objectiveless",
        "Segments without an objective",
        "segments without an objective rated with noise",
        ("multi",),
        ALL_TASKS,
        _objectiveless,
    ),
    Ablation("lambda_a", "EPD threshold lambda_a", "lambda_a times tol_factor", BOTH, ALL_TASKS, _tol),
    Ablation(
        "plane_weight",
        "Plane weight of the variance-feature experiments",
        "w_plane = 1, the last commit's (facts §9.1 item 3)",
        BOTH,
        ("viapoint_viaplane",),
        _task(w_plane=1.0),
        ("viaplane_var_computer",),
    ),
    Ablation(
        "singularity",
        "Singularity penalty",
        "no singularity penalty",
        BOTH,
        ("viapoint_viaplane",),
        _task(singularity_penalty=0.0),
    ),
    Ablation(
        "exploration",
        "Exploration noise",
        "exploration std sqrt(100) = 10: Table 6-1's variance",
        BOTH,
        ALL_TASKS,
        _exploration,
    ),
    Ablation(
        "plant",
        "Plant",
        "the original's plant: RK4 (2 sub-steps), controller quirk, 1 mm IK (facts §1.2, §1.5, §1.6)",
        BOTH,
        ALL_TASKS,
        _plant,
        also=("Controller and IK",),
    ),
)
BY_NAME = {a.name: a for a in ABLATIONS}


@dataclass(frozen=True)
class Variant:
    """One ablation on one cell (or the cell's chapter-6 trials, ablation "chapter6")."""

    cell: str
    ablation: str
    label: str
    cfg: LearnerConfig
    expert: Any
    n_trials: int

    @property
    def spec_name(self) -> str:
        return f"ch10 {self.cell} {self.ablation}"

    def spec(self, master_seed: int) -> trials.Spec:
        return trials.Spec(self.cfg, self.expert, self.n_trials, master_seed, self.spec_name)


def cell_variants(
    cell: str,
    task: str,
    cfg: LearnerConfig,
    expert: Any,
    names: Sequence[str],
    parameters: Mapping[str, Any],
    *,
    n_trials: int,
    n_baseline: int,
) -> list[Variant]:
    """The chapter-6 variant of ``cell`` ("<experiment> <kind>") and each of ``names`` that affects it.

    ``n_baseline`` trials of chapter 6 (its own trials), ``n_trials`` of each ablation; an unknown name
    raises ``ValueError`` naming it and the known ones."""
    experiment, kind = cell.split()
    unknown = [n for n in names if n not in BY_NAME]
    if unknown:
        raise ValueError(f"unknown ablation(s) {unknown}; known: {', '.join(BY_NAME)}")
    out = [Variant(cell, "chapter6", "chapter 6 (this project's choices)", cfg, expert, n_baseline)]
    for name in names:
        a = BY_NAME[name]
        if a.affects(experiment, task, kind):
            c, e = a.change(cfg, expert, parameters)
            out.append(Variant(cell, name, a.label, c, e, n_trials))
    return out


def run_variants(
    variants: Sequence[Variant], *, master_seed: int, n_jobs: int = -1, scheduler: str | None = None
) -> dict[str, trials.Trials]:
    """Every variant's trials (cached, one pool of workers), by :attr:`Variant.spec_name`
    (:func:`~sarl_lib.runs.trials.run_named`)."""
    return trials.run_named([v.spec(master_seed) for v in variants], n_jobs=n_jobs, scheduler=scheduler)


#: Why each point of the decisions table without an ablation here is not ablated.
NOT_ABLATED = {
    "Trials per experiment": "both run 20; sampling itself is measured instead (bootstrap and Welch p "
    "per flag)",
    "Viapoint term of the return": "lambda_a and the noise levels are on the squared term's scale: the "
    "thesis's plain distance would change them too (three points at once), and no tuned values exist for it",
    "Objective weights, two-objective computer expert": "the thesis gives no values; both sides are 1",
    "PI^BB baseline of the two-objective task": "it moves only chapter 2's PI^BB column, no SARL cell and "
    "no flag",
    "Number of expert queries": "both agree (the initial ratings counted in)",
    "Viaplane SSE of the tables": "a definition of the measure: both sums are computed on chapter 6's "
    "trials (effect without new trials)",
    "GP kernel": "both agree (ARD squared exponential)",
    "Policy updates": "both run 49 updates (258 rollouts); the thesis's '250 or less' is a bound, not a "
    "choice",
    "Time of sample k": "a plotting convention: every table measure uses the same samples either way",
    "Human expert": "no person's sessions to run again; not a computer-expert number",
}


def coverage(points: Sequence[str], run: Sequence[str]) -> list[dict[str, str]]:
    """Per decisions-table point: the ablations of it (those of ``run`` first) or why there is none."""
    out = []
    for point in points:
        names = [a.name for a in ABLATIONS if point in (a.point, *a.also)]
        ran = [n for n in names if n in run]
        if names:
            why = (
                "ablated: " + ", ".join(ran)
                if ran
                else "switch " + ", ".join(names) + " (not run in this profile)"
            )
        else:
            why = "not ablated: " + NOT_ABLATED.get(point, "no other side that can be run here")
        out.append({"point": point, "ablation": why})
    return out


def planned_trials(values: Mapping[str, Any]) -> int:
    """The ablation trials a resolved chapter-10 run computes (its baselines are chapter 6's trials): per
    cell of ``flagged_cells`` / ``other_cells``, ``n_trials_flagged`` / ``n_trials_other`` per ablation of
    ``flagged_ablations`` / ``other_ablations`` that affects it."""
    total = 0
    for cells, names, n in (
        (values["flagged_cells"], values["flagged_ablations"], values["n_trials_flagged"]),
        (values["other_cells"], values["other_ablations"], values["n_trials_other"]),
    ):
        for cell in cells:
            experiment, kind = cell.split()
            task = thesis.SECTIONS[experiment].task
            total += n * sum(BY_NAME[a].affects(experiment, task, kind) for a in names)
    return total
