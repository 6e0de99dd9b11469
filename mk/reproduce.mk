# Chapter notebooks, executed by papermill into report/.
#
# A run is a parameter file (sarl_lib/params.py explains the layout):
#   params/<notebook>.yaml        -> report/<notebook>.ipynb
#   params/<notebook>/<run>.yaml  -> report/<notebook>/<run>.ipynb   (one notebook run once per experiment:
#                                    notebooks/ch6_experiments.ipynb with params/ch6_experiments/<experiment>.yaml)
# Every run's parameters are first checked and resolved for $(PROFILE) against its notebook's parameters cell,
# all in one process, into report/params/<stem>.yaml; a file is rewritten only when its content changes, so
# switching PROFILE rebuilds the chapters and re-running the same profile does not. Every chapter also depends
# on params/thesis_values.yaml, the thesis's numbers the notebooks print beside their own. Tables and figures
# land in report/tables and report/figures as by-products; the trial cache (.cache/trials) makes a rebuild
# after a library edit that does not touch the simulation (plotting, tables) cheap.
#
# Order and gathering:
#   - the chapter-6 runs read the PI^BB baseline trials of chapter 2 from the cache, so they wait for it
#     (order only: a rebuilt chapter 2 does not force them to rebuild);
#   - each chapter-6 run writes its record report/results/<experiment>.json and its table table-6-N
#     (N = 2 ... 7); table-6-1 comes from chapter 2; the human-expert runs also depend on the recorded
#     sessions ratings/*.jsonl;
#   - chapter 7 (the gathering notebook) depends on every other notebook: it reads the records, checks the
#     thesis's conclusions and writes report/index.html;
#   - `reproduce` finally records the run's wall time (report/logs/reproduce.jsonl), checks that all seven
#     tables exist and rewrites the index page.
#
# Notebooks run JOBS at a time (default 2: one notebook's serial parts -- kernel start, figures, tables --
# overlap with another's trials; each notebook's trials use all cores); JOBS=1 runs them one by one. The
# order-only prerequisites below keep two notebooks from computing the same cached trials at once.
#
# REPORT=<dir> builds into another folder (the generated folders only; `make bench` uses it for a cold
# quick run); SARL_CACHE_DIR moves the trial cache.

CELL_TIMEOUT  ?= 21600
START_TIMEOUT ?= 120
REPORT        ?= report
ifneq ($(REPORT),report)
export SARL_REPORT_DIR := $(abspath $(REPORT))
endif
# When this make started (for the wall time of the whole run).
REPRODUCE_START := $(shell date +%s.%N)

RUN_FILES := $(filter-out params/thesis_values.yaml,$(wildcard params/*.yaml)) \
             $(filter-out params/profiles/%,$(wildcard params/*/*.yaml))
RUN_STEMS := $(sort $(patsubst params/%.yaml,%,$(RUN_FILES)))
CHAPTERS  := $(patsubst %,$(REPORT)/%.ipynb,$(RUN_STEMS))
RESOLVED  := $(patsubst %,$(REPORT)/params/%.yaml,$(RUN_STEMS))
GATHER    := $(REPORT)/ch7_conclusions.ipynb
CH6_RUNS  := $(filter $(REPORT)/ch6_experiments/%,$(CHAPTERS))
SESSIONS  := $(wildcard ratings/*.jsonl)
# Kept after the build (Make would delete them as intermediates): they record what each chapter ran with.
.SECONDARY: $(RESOLVED)

JOBS          ?= 2

.PHONY: reproduce reproduce-notebooks check-params resolve-params

reproduce: $(STAMP)
	@$(MAKE) --no-print-directory -j$(JOBS) reproduce-notebooks
	@$(PY) -m sarl_lib.report finish --started $(REPRODUCE_START) --profile $(PROFILE)

reproduce-notebooks: $(CHAPTERS)

# Fail fast: every run file checked for this profile before the first notebook starts, and the resolved files
# written (only those that changed), in one process.
resolve-params: $(STAMP)
	@$(PY) -m sarl_lib.params resolve-all --profile $(PROFILE) --outdir $(REPORT)/params
check-params: resolve-params

$(REPORT)/params/%.yaml: resolve-params ;

# chapter 2's first baseline trials are chapter 1's; chapter 6 reads chapter 2's, and its viapoint run's
# trial 0 is chapter 5's runs
$(REPORT)/ch2_policy_learning.ipynb: | $(REPORT)/ch1_introduction.ipynb
$(CH6_RUNS): | $(REPORT)/ch2_policy_learning.ipynb
$(REPORT)/ch6_experiments/viapoint_computer.ipynb: | $(REPORT)/ch5_segmented_arl.ipynb
$(filter %_human.ipynb,$(CH6_RUNS)): $(SESSIONS)
# chapter 8 reads the computer-expert runs' settings and reuses their trials (its thesis variants)
$(REPORT)/ch8_beyond.ipynb: $(patsubst %,$(REPORT)/params/ch6_experiments/%.yaml,viapoint_computer viaplane_computer viaplane_var_computer) \
                            | $(filter %_computer.ipynb,$(CH6_RUNS))
$(GATHER): $(filter-out $(GATHER),$(CHAPTERS))

# papermill writes the output notebook even when a cell fails; .DELETE_ON_ERROR (Makefile) removes it then.
# Kernels started at the same moment can clash on a ZMQ port ("Address already in use"): retried once.
.SECONDEXPANSION:
$(REPORT)/%.ipynb: notebooks/$$(firstword $$(subst /, ,$$*)).ipynb $(REPORT)/params/%.yaml params/thesis_values.yaml \
                $(LIB_SOURCES) | $(STAMP)
	@mkdir -p $(@D) $(REPORT)/logs/$(*D)
	@for attempt in 1 2; do \
	    if $(PY) -m papermill -k python3 --cwd $(CURDIR) -f $(REPORT)/params/$*.yaml --log-output \
	        --execution-timeout $(CELL_TIMEOUT) --start-timeout $(START_TIMEOUT) \
	        $< $@ 2>&1 | tee $(REPORT)/logs/$*.log; then exit 0; fi; \
	    if [ $$attempt = 1 ] && grep -q "Address already in use" $(REPORT)/logs/$*.log; then \
	        echo "$@: ZMQ port clash, retrying once"; rm -f $@; continue; fi; \
	    echo "error: $< failed; log in $(REPORT)/logs/$*.log"; exit 1; \
	done
