"""The chapter-6 experiments: each a thesis section with its table and figures (:data:`SECTIONS`)."""
from __future__ import annotations

from dataclasses import dataclass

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
