# Chapter 7: gathers the chapter-6 records (report/results/*.json), checks the thesis's conclusions against
# them, writes the discrepancy list and report/index.html. Runs after every other notebook (mk/reproduce.mk).
full:
  require_all: true     # stop when a chapter-6 experiment has no record (false: check what is there)
