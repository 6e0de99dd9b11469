# Chapter notebooks, executed by papermill into report/.  Filled in per chapter.
reproduce: $(STAMP)
	@echo "reproduce: no chapters yet"
