# make chapter CH=<chapter or run> [PROFILE=...] [FORCE=1]: one chapter at a time.
#
#   CH=ch3                              report/ch3_reward_learning.ipynb (any run stem starting "ch3_")
#   CH=ch6                              every chapter-6 run (report/ch6_experiments/*.ipynb)
#   CH=ch6_experiments/viapoint_computer  one run
#   CH=tasks/viapoint_400               your own task (params/tasks/<task>.yaml, docs/your-own-task.md): both
#                                       learners with chapter 6's viapoint_computer settings (TASK_EXPERIMENT=
#                                       another computer-expert run), notebooks/own_task.ipynb executed into
#                                       report/tasks/<task>.ipynb; not part of `make reproduce`, always run
#                                       (its trials come from the cache when nothing changed)
#
# The chosen runs are rebuilt exactly as `make reproduce` would (same rules, prerequisites and lock: one run
# at a time per report folder; the other chapters' notebooks are kept as they are), then, when any of them changed, their HTML pages and report/index.html are
# rewritten (python -m sarl_lib.report index). When none changed it says "up to date" and writes nothing.
# FORCE=1 first removes the chosen runs' targets, so they run again even when up to date.
#
# PROFILE defaults to the profile the report folder was last built with (its report/params/*.yaml), else full:
# switching profile would re-resolve every run's parameters and leave the other chapters stale. Only the
# chosen runs are rebuilt: chapter 7's notebook (the gathering one) is not rerun, the index is rewritten from
# the records as they now stand. The virtual environment is a normal prerequisite (built once, never forced).
CH ?=
FORCE ?=
TASK_EXPERIMENT ?= viapoint_computer
CH_TASK := $(patsubst tasks/%,%,$(filter tasks/%,$(CH)))
REPORT_PROFILE := $(shell sed -n 's/^profile: //p' $(firstword $(wildcard $(REPORT)/params/*.yaml)) /dev/null 2>/dev/null | head -n 1)
CHAPTER_PROFILE := $(if $(filter command line environment,$(origin PROFILE)),$(PROFILE),$(or $(REPORT_PROFILE),full))
CH_STEMS := $(filter $(CH) $(CH)_% $(CH)/%,$(RUN_STEMS))
CH_TARGETS := $(patsubst %,$(REPORT)/%.ipynb,$(CH_STEMS))
# Every other chapter's existing notebook is taken as it is (make -o): the reproduce rules order the runs
# (chapter 6 after chapter 2, ...), and Make would otherwise also rebuild a stale prerequisite run; one that is
# missing is built, since the chosen runs read its cached trials.
CH_KEEP := $(foreach t,$(filter-out $(CH_TARGETS),$(wildcard $(CHAPTERS))),-o $(t))

.PHONY: chapter chapter-locked chapter-task

ifneq ($(CH_TASK),)
chapter: $(STAMP)
	@$(PY) -m sarl_lib.runs.lock "$(REPORT)" --what "make chapter CH=$(CH) PROFILE=$(CHAPTER_PROFILE) REPORT=$(REPORT)" \
	    -- $(MAKE) --no-print-directory chapter-task CH="$(CH)" PROFILE="$(CHAPTER_PROFILE)"
else
chapter: $(STAMP)
	@test -n "$(CH)" || { echo "error: make chapter needs CH=<chapter or run>, e.g. CH=ch3, CH=ch6 or CH=ch6_experiments/viapoint_computer"; exit 2; }
	@test -n "$(CH_STEMS)" || { echo "error: CH=$(CH) names no run; runs: $(RUN_STEMS)"; exit 2; }
	@$(PY) -m sarl_lib.runs.lock "$(REPORT)" --what "make chapter CH=$(CH) PROFILE=$(CHAPTER_PROFILE) REPORT=$(REPORT)" \
	    -- $(MAKE) --no-print-directory chapter-locked CH="$(CH)" PROFILE="$(CHAPTER_PROFILE)"

endif

# Your own task: its parameters checked and written (task file, profile, experiment), then the notebook run
# as every chapter is (sarl_lib.runs.execute: papermill into a temporary file, its log in report/logs/tasks/).
chapter-task: $(STAMP)
	@mkdir -p $(REPORT)/tasks $(REPORT)/logs/tasks
	@$(PY) -m sarl_lib.runs.own_task "$(CH_TASK)" --profile "$(PROFILE)" --experiment "$(TASK_EXPERIMENT)" \
	    --params-out $(REPORT)/params/tasks/$(CH_TASK).yaml
	@$(PY) -m sarl_lib.runs.execute run --stem tasks/$(CH_TASK) --notebook notebooks/own_task.ipynb \
	    --params $(REPORT)/params/tasks/$(CH_TASK).yaml --output $(REPORT)/tasks/$(CH_TASK).ipynb \
	    --log $(REPORT)/logs/tasks/$(CH_TASK).log --cwd "$(CURDIR)" --execution-timeout $(CELL_TIMEOUT) \
	    --start-timeout $(START_TIMEOUT)
	@echo "make chapter CH=$(CH): $(REPORT)/tasks/$(CH_TASK).ipynb, $(REPORT)/figures/own-task-$(CH_TASK).png, $(REPORT)/own-tasks/$(CH_TASK)-$(PROFILE).json (profile $(PROFILE))"

# The targets' modification times before and after the build tell whether anything was rebuilt.
chapter-locked: $(STAMP)
	@mkdir -p $(REPORT)/logs
	@$(if $(filter 1,$(FORCE)),rm -f $(CH_TARGETS);) \
	before="$$(ls -l --time-style=+%s.%N $(CH_TARGETS) 2>/dev/null || true)"; \
	$(MAKE) --no-print-directory -j$(JOBS) $(CH_KEEP) $(RATINGS_STAMP) $(CH_TARGETS); \
	after="$$(ls -l --time-style=+%s.%N $(CH_TARGETS) 2>/dev/null || true)"; \
	if [ "$$before" = "$$after" ]; then \
	    echo "make chapter CH=$(CH): up to date ($(words $(CH_TARGETS)) notebook(s), profile $(PROFILE))"; \
	else \
	    $(PY) -m $(REPORT_CLI) index > $(REPORT)/logs/chapter-index.log 2>&1 \
	        || { tail -n 5 $(REPORT)/logs/chapter-index.log; echo "error: rewriting the index failed; log in $(REPORT)/logs/chapter-index.log"; exit 1; }; \
	    echo "make chapter CH=$(CH): rebuilt, pages and $(REPORT)/index.html rewritten (profile $(PROFILE))"; \
	fi
