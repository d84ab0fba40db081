"""How long ``rbfanalysis validate`` and a proven ``rbf.synthesize()`` take (issue 20's targets:
validate under 3 minutes, the synthesis with its LMIs under 3 s warm).

Run: ``python benchmarks/bench_validate.py``. Each measurement is a fresh Python process on the
user's cache (run once before to warm it: the derivations, the proof, the stored solution):

- ``rbfanalysis validate --json`` (10,000 random and 2,048 extreme runs of the default design,
  the gradient law's 10,000, the worst-case search's 1,280, the checks of the theory): wall
  time, and its result's verdict;
- ``rbf.synthesize()`` in a process that has imported the package: warm (the stored solution,
  certified again: the proofs from their cache), and solved (the stored solutions bypassed: the
  IPOPT solves and the certificate, the proofs from their cache).

Prints the times with the parallel ceiling of the moment (two busy processes against one; 2.0
when both cores are free).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

from bench_campaign import parallel_ceiling

SYNTHESIS = """
import time, rbfanalysis as rbf
from rbfanalysis.design import synthesis
t = time.perf_counter(); d = rbf.synthesize(); warm = time.perf_counter() - t
synthesis.load_solution = lambda key, cache_dir=None: None  # always solve
t = time.perf_counter(); d = rbf.synthesize(); solved = time.perf_counter() - t
print(warm, solved, d.certificate.proven)
"""


def main() -> int:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    print(f"machine: two busy processes run {parallel_ceiling():.2f} times as fast as one",
          flush=True)
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "rbfanalysis.cli", "validate", "--json"],
                          env=env, capture_output=True, text=True)
    t_validate = time.perf_counter() - t
    passed = json.loads(proc.stdout).get("passed") if proc.stdout.strip() else None
    out = subprocess.run([sys.executable, "-c", SYNTHESIS], env=env, check=True,
                         capture_output=True, text=True).stdout.split()
    warm, solved, proven = float(out[-3]), float(out[-2]), out[-1]
    print(f"rbfanalysis validate --json: {t_validate:7.1f} s (exit {proc.returncode}, passed "
          f"{passed}); target < 180 s: {'met' if t_validate < 180 else 'MISSED'}")
    print(f"rbf.synthesize(), stored solution:  {warm:6.2f} s (proven {proven}); target < 3 s: "
          f"{'met' if warm < 3 else 'MISSED'}")
    print(f"rbf.synthesize(), solved:           {solved:6.2f} s (IPOPT and the certificate; "
          f"the proofs cached)")
    print(f"machine now: {parallel_ceiling():.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
