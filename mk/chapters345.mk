# Chapters 3-5 (reward learning: features, the GP reward model and EPD, segmented ARL).
#
# The notebooks are built by the generic rule of mk/reproduce.mk, which finds their runs in
# params/ch3_reward_learning.yaml, params/ch4_active_reward_learning.yaml and params/ch5_segmented_arl.yaml
# (and makes every chapter depend on params/thesis_values.yaml, which chapter 5 prints beside its runs), so
# `make reproduce` builds them without anything from this file. It adds a verb for these three chapters
# alone. Chapter 5's two learning runs are cached in .cache/trials like chapter 2's, so a rebuild after a
# plotting edit recomputes no simulation.
#
#   make chapters345 [PROFILE=quick|full]

CHAPTERS345 := $(filter report/ch3_% report/ch4_% report/ch5_%,$(CHAPTERS))

.PHONY: chapters345
chapters345: $(CHAPTERS345)
	@echo "chapters345 ($(PROFILE)): $(words $^) notebooks; tables and figures are in report/"
