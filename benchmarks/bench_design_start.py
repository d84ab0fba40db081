"""How long a fresh ``rbfanalysis design --json`` takes, cold and warm (issue 25, item 3).

Run: ``python benchmarks/bench_design_start.py``. Each measurement is a fresh Python process:

- ``import rbfanalysis`` (the baseline a process pays before any work);
- ``design --json`` with an empty cache (``$RBFANALYSIS_CACHE`` pointed at a new folder: the
  sympy derivations run, and the derived functions are compiled and stored,
  :mod:`rbfanalysis.analysis.derived`);
- ``design --json`` again on that cache (warm: nothing derived, the proof and the solution
  stored, :mod:`rbfanalysis.design.stored`: the gains certified again, no solve), the best of
  ``--repeat``;
- ``design --json`` with the stored solutions removed before each run (the derivations and the
  proofs warm, the program solved: what a new spec costs once derived);
- a ``rbf.synthesize()`` in one process without stored solutions (the second call: no import,
  nothing derived, solved), the floor of a solve.

Prints the times, the warm start's ratio to the warm synthesis, and the parallel ceiling of the
moment (two busy processes against one after the other; 2.0 when both cores are free), which says
how loaded the shared machine was. The target: a warm fresh ``design --json`` under 5 s.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

from bench_campaign import parallel_ceiling

WARM_SYNTHESIS = """
import time, rbfanalysis as rbf
from rbfanalysis.design import synthesis
synthesis.load_solution = lambda key, cache_dir=None: None  # always solve
rbf.synthesize()
t = time.perf_counter(); rbf.synthesize(); print(time.perf_counter() - t)
"""


def _run(argv, env) -> tuple[float, str]:
    t = time.perf_counter()
    out = subprocess.run(argv, check=True, env=env, capture_output=True, text=True).stdout
    return time.perf_counter() - t, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="warm starts timed (the best counts)")
    args = ap.parse_args(argv)
    print(f"machine: two busy processes run {parallel_ceiling():.2f} times as fast as one",
          flush=True)
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "RBFANALYSIS_CACHE": cache, "MPLBACKEND": "Agg"}
        design = [sys.executable, "-m", "rbfanalysis.cli", "design", "--json"]
        t_import = min(_run([sys.executable, "-c", "import rbfanalysis"], env)[0]
                       for _ in range(args.repeat))
        t_cold, _ = _run(design, env)
        warm = sorted(_run(design, env)[0] for _ in range(max(1, args.repeat)))
        solved = []
        for _ in range(max(1, args.repeat)):
            shutil.rmtree(os.path.join(cache, "designs"), ignore_errors=True)
            solved.append(_run(design, env)[0])
        solved.sort()
        t_synth = float(_run([sys.executable, "-c", WARM_SYNTHESIS], env)[1].split()[-1])
    print(f"import rbfanalysis:                 {t_import:6.2f} s")
    print(f"design --json, cold cache:          {t_cold:6.2f} s")
    print(f"design --json, warm cache:          {warm[0]:6.2f} s (best of {len(warm)}; median "
          f"{warm[len(warm) // 2]:.2f}); target < 5 s: {'met' if warm[0] < 5 else 'MISSED'}")
    print(f"design --json, no stored solution:  {solved[0]:6.2f} s (best of {len(solved)}: "
          "derivations and proof warm, solved)")
    print(f"rbf.synthesize(), solved, in-process: {t_synth:4.2f} s (the warm start is "
          f"{warm[0] / t_synth:.2f} x it)")
    print(f"machine now: {parallel_ceiling():.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
