"""Synthesis timings (issue targets: one solve under 1 s, a 20-point Pareto study under 30 s).

Run: ``python benchmarks/bench_synthesis.py``. The baseline is a plain IPOPT solve of the same
program without the robust step, measured in the same run; the other times are printed with
their ratio to it.
"""

import time

import rbfanalysis as rbf


def _time(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def main() -> None:
    spec = rbf.DEFAULT_SPEC
    cold, design = _time(lambda: rbf.synthesize(spec))  # derives and compiles the conditions
    base, _ = _time(lambda: rbf.synthesize(spec, robust=False))
    warm, design = _time(lambda: rbf.synthesize(spec))
    other, _ = _time(lambda: rbf.synthesize(rbf.DesignSpec(position_bound_target=0.04)))
    pareto, front = _time(lambda: rbf.pareto_front(spec, n_points=20))
    print(f"first call (derive + compile + robust solves): {cold:7.3f} s")
    print(f"baseline: one IPOPT solve, no robust step:     {base:7.3f} s")
    per_solve = design.solver.time / design.solver.solves
    print(f"synthesize, warm (robust, {design.solver.solves} solves):      {warm:7.3f} s "
          f"= {warm / base:6.1f} x baseline; IPOPT {per_solve:.3f} s per solve "
          f"[target one solve < 1 s] {'OK' if per_solve < 1 else 'MISSED'}")
    print(f"synthesize, a new spec:                         {other:7.3f} s "
          f"= {other / base:6.1f} x baseline")
    print(f"Pareto front, 20 points:                        {pareto:7.3f} s "
          f"= {pareto / base:6.1f} x baseline [target < 30 s] {'OK' if pareto < 30 else 'MISSED'}"
          f" ({int(front.feasible.sum())} feasible)")


if __name__ == "__main__":
    main()
