"""Benchmark: the memory and time of ``rbfanalysis simulate`` on a long run (issue 15).

Each case runs the command in a fresh process (``python -m rbfanalysis.cli ...``) that reports
its own peak memory (``ru_maxrss``) and the time inside ``main`` (after the package's import);
the parent also measures the process's wall time and, every 0.1 s, its resident memory, and kills
it above ``--kill-gb`` (reported as "killed": a run that would have exhausted the machine).

(a) the baseline: ``rbfanalysis --version`` (the interpreter and the package's import);
(b) the refusal: ``simulate`` of a 1e5 s scenario (1e6 samples) without ``--metrics-only``, which
    must be refused (exit 2) before any work, in under a second, with the estimate;
(c) ``simulate --metrics-only`` of a 1e4 s scenario, cold (the batch kernel compiled into an
    empty cache) and warm;
(d) ``simulate --metrics-only`` of the 1e5 s scenario (warm), which must finish under 1 GB of
    peak memory: its peak against (c)'s shows that memory does not grow with the duration.

Prints each case's exit status, peak memory, time in ``main`` and wall time, and the ratios
against the baseline measured in the same run. Run on demand:
``python benchmarks/bench_cli_memory.py [--duration 1e5] [--kill-gb 3]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import json, resource, sys, time
t0 = time.perf_counter()
from rbfanalysis.cli import main
t1 = time.perf_counter()
code = main(sys.argv[1:])
t2 = time.perf_counter()
sys.stderr.write("BENCH " + json.dumps({"code": code, "import_s": t1 - t0, "main_s": t2 - t1,
                 "peak_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6}) + "\\n")
"""


def _rss_gb(pid: int) -> float:
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1e6
    except OSError:
        pass
    return 0.0


def run_case(argv: list[str], env: dict, kill_gb: float) -> dict:
    """One command in a fresh process: its report, wall time and the largest RSS seen."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", CHILD, *argv], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen, killed = 0.0, False
    while proc.poll() is None:
        seen = max(seen, _rss_gb(proc.pid))
        if seen > kill_gb:
            proc.kill()
            killed = True
            break
        time.sleep(0.1)
    out, err = proc.communicate()
    wall = time.perf_counter() - t0
    report = {"code": None, "main_s": float("nan"), "peak_gb": seen}
    for line in err.splitlines():
        if line.startswith("BENCH "):
            report = json.loads(line[6:])
    report.update(wall_s=wall, killed=killed, seen_gb=seen,
                  message=next((ln for ln in err.splitlines() if "error" in ln), ""),
                  stdout=out)
    return report


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1e5, help="the long run, s")
    ap.add_argument("--kill-gb", type=float, default=3.0,
                    help="kill a case whose resident memory exceeds this")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg",
               "RBFANALYSIS_CACHE": str(tmp / "cache")}
        long = tmp / "long.toml"
        long.write_text(f'duration = {args.duration!r}\ncontroller = "rbf"\n[trajectory]\n'
                        'kind = "circle"\n')
        short = tmp / "short.toml"
        short.write_text(f'duration = {args.duration / 10!r}\ncontroller = "rbf"\n'
                         '[trajectory]\nkind = "circle"\n')
        cases = [
            ("(a) baseline: --version", ["--version"]),
            ("(b) refusal of the full series", ["simulate", str(long), "--json"]),
            ("(c) metrics-only 1/10, cold", ["simulate", str(short), "--metrics-only", "--json"]),
            ("(c) metrics-only 1/10, warm", ["simulate", str(short), "--metrics-only", "--json"]),
            ("(d) metrics-only, warm", ["simulate", str(long), "--metrics-only", "--json"]),
        ]
        results = {}
        for label, argv in cases:
            results[label] = r = run_case(argv, env, args.kill_gb)
            status = "KILLED" if r["killed"] else f"exit {r['code']}"
            print(f"{label:34s} {status:8s} peak {r['peak_gb']:6.3f} GB  main "
                  f"{r['main_s']:8.3f} s  wall {r['wall_s']:7.2f} s", flush=True)
            if r["message"]:
                print(f"    {r['message'][:160]}")
    base = results["(a) baseline: --version"]
    refusal = results["(b) refusal of the full series"]
    long_run = results["(d) metrics-only, warm"]
    warm = results["(c) metrics-only 1/10, warm"]
    print()
    print(f"refusal: exit {refusal['code']} in {refusal['main_s']:.3f} s inside main "
          f"(target < 1 s); process {refusal['wall_s'] / base['wall_s']:.2f} x the baseline's "
          f"start-up ({base['wall_s']:.2f} s)")
    ok = not long_run["killed"] and long_run["code"] == 0
    print(f"metrics-only {args.duration:g} s: {'finished' if ok else 'did NOT finish'}, peak "
          f"{long_run['peak_gb']:.3f} GB (target < 1 GB), "
          f"{long_run['peak_gb'] / base['peak_gb']:.2f} x the baseline's {base['peak_gb']:.3f} GB "
          "and "
          f"{long_run['peak_gb'] / warm['peak_gb']:.2f} x the run ten times shorter; "
          f"{long_run['main_s']:.2f} s inside main")
    if ok:
        metrics = json.loads(long_run["stdout"])["metrics"]
        print(f"    distance error mean {metrics['distance']['mean']:.3e} m, max "
              f"{metrics['distance']['max']:.3e} m over {json.loads(long_run['stdout'])['n_steps']}"
              " samples")


if __name__ == "__main__":
    main()
