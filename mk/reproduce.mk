# Chapter notebooks, executed by papermill into report/.
#
# A run is a parameter file (sarl_lib/runs/params.py explains the layout):
#   params/<notebook>.yaml        -> report/<notebook>.ipynb
#   params/<notebook>/<run>.yaml  -> report/<notebook>/<run>.ipynb   (one notebook run once per experiment:
#                                    notebooks/ch6_experiments.ipynb with params/ch6_experiments/<experiment>.yaml)
# Every run's parameters are first checked and resolved for $(PROFILE) against its notebook's parameters cell,
# all in one process, into report/params/<stem>.yaml; a file is rewritten only when its content changes, so
# switching PROFILE rebuilds the chapters and re-running the same profile does not. Every chapter also depends
# on params/thesis_values.yaml and params/thesis.yaml, the thesis's data the notebooks print beside their own
# (params/conclusions.yaml too, when present: data, not runs; params/profiles/ and params/tasks/ are data too,
# not runs). Tables and figures
# land in report/tables and report/figures as by-products; the trial cache (.cache/trials) makes a rebuild
# after a library edit that does not touch the simulation (plotting, tables) cheap.
#
# Order and gathering:
#   - the chapter-6 runs read the PI^BB baseline trials of chapter 2 from the cache, so they wait for it
#     (order only: a rebuilt chapter 2 does not force them to rebuild);
#   - each chapter-6 run writes its record report/results/<experiment>.json and its table table-6-N
#     (N = 2 ... 7); table-6-1 comes from chapter 2; the human-expert runs also depend on the catalogue stamp
#     of the recorded sessions, report/logs/ratings.json (sarl_lib/runs/ratings_stamp.py: every
#     ratings/*.jsonl's name, hash and status, a finished session that fits no run of $(PROFILE) marked
#     "other settings"), computed first on every run and rewritten only when it
#     changes, so a session added, changed, damaged or deleted rebuilds them and an unchanged ratings/
#     rebuilds nothing; the step prints one line per session file that is not used and why;
#   - chapter 7 (the gathering notebook) depends on every other notebook: it reads the records, checks the
#     thesis's conclusions and writes report/index.html;
#   - `reproduce` finally records the run's wall time and its pybullet floor (report/logs/reproduce.jsonl), checks that the
#     required tables exist (Tables 6-1 ... 6-7 and chapter 9's 9-N) and rewrites the index page (its output in report/logs/finish.log), then prints one line:
#     where to look and the verdict counts of the conclusions.
#
# Output: one line per notebook when it starts and one when it ends, a status line of progress bars on a
# terminal; the rest is in report/logs/<stem>.log. A failed or interrupted notebook leaves no target, so the
# next `make reproduce` rebuilds exactly the notebooks that did not finish.
#
# Notebooks run JOBS at a time (default 2: one notebook's serial parts -- kernel start, figures, tables --
# overlap with another's trials; each notebook's trials use all cores); JOBS=1 runs them one by one. The
# order-only prerequisites below keep two notebooks from computing the same cached trials at once.
#
# REPORT=<dir> builds into another folder (the generated folders only; `make bench` uses it for a cold
# quick run); SARL_CACHE_DIR moves the trial cache; RATINGS=<dir> reads the recorded sessions from another
# folder (the tests give a run its own).

CELL_TIMEOUT  ?= 21600
START_TIMEOUT ?= 120
REPORT        ?= report
ifneq ($(REPORT),report)
export SARL_REPORT_DIR := $(abspath $(REPORT))
endif
RATINGS       ?= ratings
ifneq ($(RATINGS),ratings)
export SARL_RATINGS_DIR := $(abspath $(RATINGS))
endif
# When this make started (for the wall time of the whole run).
REPRODUCE_START := $(shell date +%s.%N)

RUN_FILES := $(filter-out params/thesis_values.yaml params/thesis.yaml params/conclusions.yaml,$(wildcard params/*.yaml)) \
             $(filter-out params/profiles/% params/tasks/%,$(wildcard params/*/*.yaml))
RUN_STEMS := $(sort $(patsubst params/%.yaml,%,$(RUN_FILES)))
CHAPTERS  := $(patsubst %,$(REPORT)/%.ipynb,$(RUN_STEMS))
RESOLVED  := $(patsubst %,$(REPORT)/params/%.yaml,$(RUN_STEMS))
GATHER    := $(REPORT)/ch7_conclusions.ipynb
CH6_RUNS  := $(filter $(REPORT)/ch6_experiments/%,$(CHAPTERS))
RATINGS_STAMP := $(REPORT)/logs/ratings.json
# Kept after the build (Make would delete them as intermediates): they record what each chapter ran with.
.SECONDARY: $(RESOLVED)

JOBS          ?= 2

.PHONY: reproduce reproduce-notebooks check-params resolve-params catalogue-ratings

# The report's command line (python -m sarl_lib.report; its core module while the package has no __main__).
REPORT_CLI := sarl_lib.report$(if $(wildcard sarl_lib/report/__main__.py),,.core)

# One run at a time per report folder: the whole run holds the lock $(REPORT)/.reproduce.lock (an flock,
# sarl_lib/runs/lock.py; freed even when the run is killed); a second `make reproduce` into the same folder
# names the holder and stops at once. The run itself is reproduce-locked, with this make's start time.
reproduce: $(STAMP)
	@$(PY) -m sarl_lib.runs.lock "$(REPORT)" --what "make reproduce PROFILE=$(PROFILE) REPORT=$(REPORT)" \
	    -- $(MAKE) --no-print-directory reproduce-locked REPRODUCE_START=$(REPRODUCE_START)

# The run's pybullet floor is timed first, in its own process, briefly again by each notebook's executor before
# its kernel starts, and again after the last notebook (the lowest counts); the notebooks count the rollouts
# they simulate into the run's log (sarl_lib/runs/runlog.py); `finish` turns them into floor_ratio.
.PHONY: reproduce-locked
reproduce-locked: $(STAMP)
	@mkdir -p $(REPORT)/logs && rm -rf $(REPORT)/logs/.status
	@$(PY) -m sarl_lib.runs.floor start $(REPORT)/logs/rollouts.jsonl
	@SARL_ROLLOUT_LOG="$(abspath $(REPORT))/logs/rollouts.jsonl" $(MAKE) --no-print-directory -j$(JOBS) reproduce-notebooks
	@$(PY) -m sarl_lib.runs.floor end $(REPORT)/logs/rollouts.jsonl
	@$(PY) -m $(REPORT_CLI) finish --started $(REPRODUCE_START) --profile $(PROFILE) > $(REPORT)/logs/finish.log 2>&1 \
	    || { tail -n 5 $(REPORT)/logs/finish.log; echo "error: finishing the report failed; log in $(REPORT)/logs/finish.log"; exit 1; }
	@tail -n 1 $(REPORT)/logs/finish.log
	@$(PY) -m sarl_lib.runs.execute summary --report $(REPORT) --profile $(PROFILE)

# The stamp first: its lines about sessions not used come before the notebooks' lines.
reproduce-notebooks: $(RATINGS_STAMP) $(CHAPTERS)

# Fail fast: every run file checked for this profile before the first notebook starts, and the resolved files
# written (only those that changed), in one process.
# Under `make reproduce` it first prints the profile's trials x updates estimate when the run would take more
# than an hour, and stops one past a day unless CONFIRM=1 (sarl_lib/runs/estimate.py).
ESTIMATE = $(if $(filter reproduce-notebooks,$(MAKECMDGOALS)),--estimate $(REPORT)$(if $(filter 1,$(CONFIRM)), --confirm))
resolve-params: $(STAMP)
	@$(PY) -m sarl_lib.runs.params resolve-all --profile $(PROFILE) --outdir $(REPORT)/params $(ESTIMATE)
check-params: resolve-params

$(REPORT)/params/%.yaml: resolve-params ;

# The catalogue stamp of the recorded sessions, the same way: computed on every run, rewritten only when its
# content changes (Make re-reads its time after the empty recipe, so an unchanged stamp rebuilds nothing).
catalogue-ratings: $(STAMP)
	@$(PY) -m sarl_lib.runs.ratings_stamp "$(RATINGS_STAMP)" --profile "$(PROFILE)"
$(RATINGS_STAMP): catalogue-ratings ;

# chapter 2's first baseline trials are chapter 1's; chapter 6 reads chapter 2's, and its viapoint run's
# trial 0 is chapter 5's runs
$(REPORT)/ch2_policy_learning.ipynb: | $(REPORT)/ch1_introduction.ipynb
$(CH6_RUNS): | $(REPORT)/ch2_policy_learning.ipynb
$(REPORT)/ch6_experiments/viapoint_computer.ipynb: | $(REPORT)/ch5_segmented_arl.ipynb
$(filter %_human.ipynb,$(CH6_RUNS)): $(RATINGS_STAMP)
# chapter 8 reads the computer-expert runs' settings and reuses their trials (its thesis variants)
$(REPORT)/ch8_beyond.ipynb: $(patsubst %,$(REPORT)/params/ch6_experiments/%.yaml,viapoint_computer viaplane_computer viaplane_var_computer) \
                            | $(filter %_computer.ipynb,$(CH6_RUNS))
# chapter 9 reads the settings of the two computer-expert runs it varies and reuses their trials (its
# ratings-only variants); its costs are the recorded sessions' seconds where they timed their queries
$(REPORT)/ch9_feedback.ipynb: $(patsubst %,$(REPORT)/params/ch6_experiments/%.yaml,viapoint_computer viaplane_computer) \
                              $(RATINGS_STAMP) \
                              | $(patsubst %,$(REPORT)/ch6_experiments/%.ipynb,viapoint_computer viaplane_computer)
# chapter 10 likewise: its baselines are the computer-expert runs' trials
$(REPORT)/ch10_deviations.ipynb: $(patsubst %,$(REPORT)/params/ch6_experiments/%.yaml,viapoint_computer viaplane_computer viaplane_var_computer) \
                                 | $(filter %_computer.ipynb,$(CH6_RUNS))
$(GATHER): $(filter-out $(GATHER),$(CHAPTERS))

# Each notebook is executed by sarl_lib.runs.execute: papermill into a temporary file, moved into place only when
# every cell succeeded (a failed or interrupted run leaves no target, so the next run rebuilds exactly those);
# two lines on the terminal per notebook, everything else in $(REPORT)/logs/<stem>.log; a kernel that fails to
# start on a ZMQ port clash ("Address already in use") is retried once.
.SECONDEXPANSION:
$(REPORT)/%.ipynb: notebooks/$$(firstword $$(subst /, ,$$*)).ipynb $(REPORT)/params/%.yaml params/thesis_values.yaml \
                params/thesis.yaml $(wildcard params/conclusions.yaml) $(LIB_SOURCES) | $(STAMP)
	@mkdir -p $(@D) $(REPORT)/logs/$(*D)
	@$(PY) -m sarl_lib.runs.execute run --stem $* --notebook $< --params $(REPORT)/params/$*.yaml --output $@ \
	    --log $(REPORT)/logs/$*.log --cwd "$(CURDIR)" --execution-timeout $(CELL_TIMEOUT) --start-timeout $(START_TIMEOUT)
