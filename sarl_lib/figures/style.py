"""One figure style for the report: the colour of each method and task element, shared by every figure."""
from __future__ import annotations

#: Colours of the original's summary plots: SARL results blue, the PI^BB ("RL") result red.
COLOURS = {"sarl": "tab:blue", "rl": "tab:red", "reference": "black", "plane": "black", "grey": "0.75"}
#: Colours of the original's convergence plots (facts §7.3): reward model blue, true return red.
MODEL_COLOUR = COLOURS["sarl"]
TRUE_COLOUR = COLOURS["rl"]
#: Rated rollouts in the reward surfaces: red circles (thesis Fig. 6-7).
RATED_COLOUR = "red"
SEGMENT_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple")
