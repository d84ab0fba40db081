"""Synthesis timings (issue 9: ``rbf.synthesize()`` with its certificate, the ``f_bar``
maximisation included, under 2 s warm; a 20-point Pareto study under 30 s).

Run: ``python benchmarks/bench_synthesis.py``. The baseline is a plain IPOPT solve of the same
program without the robust rounds and certificate checks of the uncertainty set, measured in the
same run; the other times are printed with their ratio to it. "Warm" means a second call in the
same process (the derivation and CasADi's compiled functions are cached); "f_bar recomputed"
clears the cache of :func:`rbfanalysis.model_error_bound` first, so the vertex enumeration, the
CasADi maximisation from several starts and the 20,000 random samples all run again.
"""

import time

import rbfanalysis as rbf


def _time(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def _warm_with_model_error(spec):
    rbf.model_error_bound.cache_clear()
    return rbf.synthesize(spec)


def main() -> None:
    spec = rbf.DEFAULT_SPEC
    cold, design = _time(lambda: rbf.synthesize(spec))  # derives and compiles the conditions
    base, _ = _time(lambda: rbf.synthesize(spec, robust=False))
    warm, design = _time(lambda: rbf.synthesize(spec))
    fresh, _ = _time(lambda: _warm_with_model_error(spec))
    tight = spec.replace(position_bound_target=0.05)
    other, res = _time(lambda: rbf.synthesize(tight))
    pareto, front = _time(lambda: rbf.pareto_front(spec, n_points=20))
    print(f"first call (derive + compile + robust solves): {cold:7.3f} s")
    print(f"baseline: no robust rounds:                     {base:7.3f} s")
    per_solve = design.solver.time / design.solver.solves
    print(f"synthesize, warm ({design.solver.solves} solves):                {warm:7.3f} s "
          f"= {warm / base:6.1f} x baseline; IPOPT {per_solve:.3f} s per solve")
    print(f"synthesize, warm, f_bar recomputed:            {fresh:7.3f} s "
          f"= {fresh / base:6.1f} x baseline [target < 2 s] {'OK' if fresh < 2 else 'MISSED'}")
    verdict = "feasible" if isinstance(res, rbf.GainDesign) else "infeasible, explained"
    print(f"synthesize, target 0.05 m ({verdict}):  {other:7.3f} s "
          f"= {other / base:6.1f} x baseline")
    print(f"Pareto front, 20 points:                        {pareto:7.3f} s "
          f"= {pareto / base:6.1f} x baseline [target < 30 s] {'OK' if pareto < 30 else 'MISSED'}"
          f" ({int(front.feasible.sum())} feasible)")


if __name__ == "__main__":
    main()
