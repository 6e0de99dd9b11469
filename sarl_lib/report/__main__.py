"""``python -m sarl_lib.report``: see :mod:`sarl_lib.report.cli`."""

from sarl_lib.report.cli import main

raise SystemExit(main())
