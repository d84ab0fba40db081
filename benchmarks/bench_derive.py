"""How long deriving everything takes (issue target: under 10 s on this machine).

Run: ``python benchmarks/bench_derive.py``. Each measurement is a fresh Python process (the
derivations are cached within a process): the import alone (the baseline), then the import plus
every derivation — the audit of all printed equations, the cascade's one-step map and Jacobians,
the Lyapunov analysis and bounds. Prints each time and the ratio against the baseline.
"""

import subprocess
import sys
import time

IMPORT = "import rbfanalysis"
DERIVE = """
import rbfanalysis as rbf
from rbfanalysis.symbolic import lyapunov, kinematics, loop
rbf.audit()
loop.closed_loop_jacobians()
lyapunov.velocity_ball_radius(10)
kinematics.ultimate_bound_small()
"""


def _run(code: str) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True)
    return time.perf_counter() - t


def main() -> None:
    base = min(_run(IMPORT) for _ in range(3))
    full = min(_run(DERIVE) for _ in range(3))
    print(f"import only (baseline):     {base:6.2f} s")
    print(f"import + derive everything: {full:6.2f} s   ratio {full / base:5.1f}x baseline")
    print(f"deriving alone:             {full - base:6.2f} s   target < 10 s: "
          f"{'met' if full - base < 10 else 'MISSED'}")


if __name__ == "__main__":
    main()
