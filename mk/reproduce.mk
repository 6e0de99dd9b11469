# Chapter notebooks, executed by papermill into report/.
#
# A run is a parameter file (sarl_lib/params.py explains the layout):
#   params/<notebook>.yaml        -> report/<notebook>.ipynb
#   params/<notebook>/<run>.yaml  -> report/<notebook>/<run>.ipynb   (one notebook run once per experiment)
# Each run's parameters are first resolved for $(PROFILE) and checked against the notebook's parameters cell
# into report/params/<stem>.yaml; that file is rewritten only when its content changes, so switching PROFILE
# rebuilds the chapters and re-running the same profile does not. Every chapter also depends on
# params/thesis_values.yaml, the thesis's numbers the notebooks print beside their own. Tables and figures land in report/tables
# and report/figures as by-products; the trial cache (.cache/trials) makes a rebuild after a library edit
# that does not touch the simulation (plotting, tables) cheap.

CELL_TIMEOUT  ?= 21600
START_TIMEOUT ?= 120

RUN_FILES := $(filter-out params/thesis_values.yaml,$(wildcard params/*.yaml)) \
             $(filter-out params/profiles/%,$(wildcard params/*/*.yaml))
RUN_STEMS := $(sort $(patsubst params/%.yaml,%,$(RUN_FILES)))
CHAPTERS  := $(patsubst %,report/%.ipynb,$(RUN_STEMS))
RESOLVED  := $(patsubst %,report/params/%.yaml,$(RUN_STEMS))
# Kept after the build (Make would delete them as intermediates): they record what each chapter ran with.
.SECONDARY: $(RESOLVED)

.PHONY: reproduce check-params FORCE
FORCE:

reproduce: $(CHAPTERS)
	@echo "reproduce ($(PROFILE)): $(words $(CHAPTERS)) notebooks, tables and figures are in report/"

# Fail fast: every run file, resolved for this profile, before the first notebook starts.
check-params: $(STAMP)
	$(PY) -m sarl_lib.params check --profile $(PROFILE)

report/params/%.yaml: FORCE $(STAMP)
	$(PY) -m sarl_lib.params resolve params/$*.yaml --profile $(PROFILE) --output $@

# papermill writes the output notebook even when a cell fails; .DELETE_ON_ERROR (Makefile) removes it then.
# Kernels started at the same moment can clash on a ZMQ port ("Address already in use"): retried once.
.SECONDEXPANSION:
report/%.ipynb: notebooks/$$(firstword $$(subst /, ,$$*)).ipynb report/params/%.yaml params/thesis_values.yaml \
                $(LIB_SOURCES) | $(STAMP) check-params
	@mkdir -p $(@D) report/logs/$(*D)
	@for attempt in 1 2; do \
	    if $(PY) -m papermill -k python3 --cwd $(CURDIR) -f report/params/$*.yaml --log-output \
	        --execution-timeout $(CELL_TIMEOUT) --start-timeout $(START_TIMEOUT) \
	        $< $@ 2>&1 | tee report/logs/$*.log; then exit 0; fi; \
	    if [ $$attempt = 1 ] && grep -q "Address already in use" report/logs/$*.log; then \
	        echo "$@: ZMQ port clash, retrying once"; rm -f $@; continue; fi; \
	    echo "error: $< failed; log in report/logs/$*.log"; exit 1; \
	done
