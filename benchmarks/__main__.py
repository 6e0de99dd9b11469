"""Print every benchmark's ``name: value`` lines (``python -m benchmarks [substring ...]``)."""

from __future__ import annotations

import importlib
import pkgutil
import sys

import benchmarks
from sarl_lib.runs.floor import import_quietly


def main(argv: list[str]) -> int:
    names = sorted(m.name for m in pkgutil.iter_modules(benchmarks.__path__) if m.name.startswith("bench_"))
    if argv:
        names = [n for n in names if any(a in n for a in argv)]
    import_quietly()  # pybullet's build banner is not a name: value line
    for name in names:
        results = importlib.import_module(f"benchmarks.{name}").run()
        for key, value in results.items():
            print(f"{key}: {value:.6g}" if isinstance(value, float) else f"{key}: {value}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
