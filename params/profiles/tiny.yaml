# The test suite's headless notebook runs (tests/test_notebooks.py): seconds, not minutes.
n_trials: 2
n_updates: 3
n_jobs: 1
baseline_n_trials: 2
