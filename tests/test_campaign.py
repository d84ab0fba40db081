"""Campaigns: the bound, the counts, resumption, and the same numbers on a Dask cluster.

The Monte Carlo of a design (what is drawn, what is a violation) belongs to
:mod:`rbfanalysis.validation.montecarlo`; the command-line test runs it, and the campaign machinery
(chunks, resumption, clusters, a killed worker) is tested with a stand-in (a test fixture):
payload and theta errors drawn on a short paper scenario, a violation when the largest distance
error after the transient exceeds a threshold, so that violations are counted.
"""

import json
import os
import re
import shutil
import signal
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

import rbfanalysis as rbf
from rbfanalysis.validation.campaign import MonteCarlo

BASE = rbf.paper_scenario(duration=12.0).replace(t_on=4.0)
THRESHOLD = 0.02
"""m: a distance error the short runs exceed in some draws (so violations are counted)."""


def standin_scenarios(design, indices, seed):
    """Stand-in of montecarlo.monte_carlo_scenarios: run i from default_rng([seed, i])."""
    out = []
    for i in indices:
        rng = np.random.default_rng([seed, i])
        dist = replace(BASE.disturbances,
                       payload=rbf.Payload(mass=float(rng.uniform(0.0, 12.0)), offset=0.05),
                       param_error=tuple(rng.uniform(-0.3, 0.3, 6)))
        out.append(BASE.replace(disturbances=dist, seed=int(rng.integers(2**31)),
                                gains=getattr(design, "gains", design)))
    return out


def standin_violations(design, metrics):
    """Stand-in of montecarlo.any_violation."""
    return metrics.distance_max > THRESHOLD


def slow_standin_scenarios(design, indices, seed):
    """The stand-in, slowed down so that a campaign is still running when a worker is killed."""
    time.sleep(0.25)
    return standin_scenarios(design, indices, seed)


MC = MonteCarlo(standin_scenarios, standin_violations, metrics_from=2.0)
DESIGN = rbf.PAPER_GAINS  # the stand-in's "design" is a set of gains


def _direct(runs, seed):
    scs = standin_scenarios(DESIGN, range(runs), seed)
    return rbf.simulate_metrics(scs, metrics_from=2.0)


def test_upper_bound_is_clopper_pearson():
    # k = 0: the closed form, close to the rule of three (-ln 0.05 = 2.996) for large N
    bound = rbf.validation.violation_upper_bound(0, 1_000_000)
    assert bound == pytest.approx(2.995732e-6, rel=1e-5)
    # k > 0: the bound p is where seeing <= k violations has probability 5 % (binomial CDF)
    for k, n in ((1, 100), (3, 1000), (40, 5000)):
        p = rbf.validation.violation_upper_bound(k, n)
        assert stats.binom.cdf(k, n, p) == pytest.approx(0.05, abs=1e-9)
    with pytest.raises(ValueError, match="violations"):
        rbf.validation.violation_upper_bound(5, 4)
    with pytest.raises(ValueError, match="runs"):
        rbf.validation.violation_upper_bound(0, 0)


def test_campaign_counts_the_runs_of_a_direct_batch(tmp_path):
    res = rbf.campaign(DESIGN, runs=20, chunk=6, seed=3, monte_carlo=MC)
    direct = _direct(20, 3)
    expected = direct.distance_max > THRESHOLD
    assert 0 < expected.sum() < 20  # the threshold separates the draws: a count that can fail
    np.testing.assert_array_equal(res.violated, expected)
    assert res.violations == int(expected.sum()) and res.runs == 20 and res.chunks == 4
    assert res.violation_probability_upper == rbf.validation.violation_upper_bound(
        res.violations, 20)
    # the compiled kernel against the VM, on the metric that decides
    vm = rbf.simulate_metrics(standin_scenarios(DESIGN, range(20), 3), metrics_from=2.0,
                              compile=False)
    np.testing.assert_allclose(res.distance_max, vm.distance_max, rtol=0, atol=1e-10)
    d = res.to_dict()
    assert {"runs", "violations", "violation_probability_upper"} <= set(d)


def test_full_series_of_chosen_runs(tmp_path):
    res = rbf.campaign(DESIGN, runs=10, chunk=4, seed=2, monte_carlo=MC)
    worst = res.worst["run"]
    (run,) = rbf.validation.campaign_runs(DESIGN, [worst], seed=2, monte_carlo=MC)
    # the campaign's metric (compiled kernel, from 2 s on) against the run's own series (VM)
    d = run.distance[run.t >= 2.0 - 1e-9]
    assert res.worst["distance_max"] == pytest.approx(float(d.max()), rel=0, abs=1e-10)
    with pytest.raises(ValueError, match="indices"):
        rbf.validation.campaign_runs(DESIGN, [], monte_carlo=MC)


def test_campaign_resumes_and_refuses_another_campaign(tmp_path):
    out = tmp_path / "c"
    first = rbf.campaign(DESIGN, runs=14, chunk=5, seed=1, out=out, monte_carlo=MC)
    files = sorted(p.name for p in out.glob("chunk_*.npz"))
    assert files == ["chunk_00000.npz", "chunk_00001.npz", "chunk_00002.npz"]
    (out / "chunk_00001.npz").unlink()
    again = rbf.campaign(DESIGN, runs=14, chunk=5, seed=1, out=out, monte_carlo=MC)
    assert again.chunks_resumed == 2
    np.testing.assert_array_equal(again.violated, first.violated)
    np.testing.assert_array_equal(again.distance_max, first.distance_max)
    assert not list(out.glob("*.part"))
    with pytest.raises(ValueError, match="another campaign.*seed"):
        rbf.campaign(DESIGN, runs=14, chunk=5, seed=2, out=out, monte_carlo=MC)


def test_campaign_refuses_chunks_of_another_package_version(tmp_path):
    out = tmp_path / "c"
    rbf.campaign(DESIGN, runs=5, chunk=5, seed=1, out=out, monte_carlo=MC)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["version"] == rbf.__version__
    manifest["version"] = "0.0.1"
    (out / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match=r"written by rbfanalysis 0\.0\.1 \(this is "
                                         + re.escape(rbf.__version__)):
        rbf.campaign(DESIGN, runs=5, chunk=5, seed=1, out=out, monte_carlo=MC)


def test_a_campaign_folder_of_the_flat_layout_is_refused(tmp_path):
    """tests/data/campaign_0.2.0: a folder that rbfanalysis 0.2.0 (the flat layout, before the
    stages of issue 27) wrote for ``campaign(synthesize(), runs=2, chunk=2, seed=0)``: refused,
    saying by which version it was written and why its chunks are not reused."""
    out = tmp_path / "old"
    shutil.copytree(Path(__file__).parent / "data" / "campaign_0.2.0", out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(ValueError, match=r"written by rbfanalysis 0\.2\.0 .*another version's "
                                         r"layout and numbers may differ"):
        rbf.campaign(rbf.synthesize(), runs=2, chunk=2, seed=0, out=out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing overwritten


@pytest.mark.parametrize("kw, name", [({"runs": 0}, "runs"), ({"runs": 5, "chunk": 0}, "chunk"),
                                      ({"runs": 5, "seed": -1}, "seed")])
def test_bad_campaign_parameters(kw, name):
    with pytest.raises(ValueError, match=name):
        rbf.campaign(DESIGN, monte_carlo=MC, **kw)


# --- Dask ---------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed", reason="the [distributed] extra is not "
                                                            "installed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cl, \
            distributed.Client(cl, set_as_default=False) as client:
        yield cl, client


def test_campaign_on_a_cluster_is_the_same_bit_for_bit(cluster):
    cl, client = cluster
    # the workers import this package (not another checkout of it)
    assert set(client.run(lambda: rbf.__file__).values()) == {rbf.__file__}
    here = rbf.campaign(DESIGN, runs=24, chunk=6, seed=5, monte_carlo=MC)
    there = rbf.campaign(DESIGN, runs=24, chunk=6, seed=5, monte_carlo=MC, client=client)
    np.testing.assert_array_equal(there.violated, here.violated)
    np.testing.assert_array_equal(there.distance_max, here.distance_max)
    # simulate_metrics and simulate_batch with a client: the same numbers as in-process
    scs = standin_scenarios(DESIGN, range(10), 0)
    a = rbf.simulate_metrics(scs, metrics_from=2.0)
    b = rbf.simulate_metrics(scs, metrics_from=2.0, client=client, chunk=3)
    np.testing.assert_array_equal(a.iae, b.iae)
    np.testing.assert_array_equal(a.final_state, b.final_state)
    # a scheduler address instead of a client (what --scheduler passes)
    c = rbf.simulate_metrics(scs, metrics_from=2.0, client=cl.scheduler_address, chunk=4)
    np.testing.assert_array_equal(a.distance_max, c.distance_max)
    la = rbf.simulate_batch(scs[:4], lean=True, compile=True)
    lb = rbf.simulate_batch(scs[:4], lean=True, compile=True, client=client, chunk=3)
    np.testing.assert_array_equal(la.distance, lb.distance)


def test_campaign_survives_a_killed_worker(cluster, tmp_path):
    cl, client = cluster
    out = tmp_path / "killed"
    pids = list(client.run(os.getpid).values())
    done_at_kill = []

    def kill_after_first_chunk():
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end and not list(out.glob("chunk_*.npz")):
            time.sleep(0.02)
        os.kill(pids[0], signal.SIGKILL)  # a worker this test's cluster started
        done_at_kill.append(len(list(out.glob("chunk_*.npz"))))

    killer = threading.Thread(target=kill_after_first_chunk)
    killer.start()
    slow = MC._replace(scenarios=slow_standin_scenarios)
    res = rbf.campaign(DESIGN, runs=48, chunk=4, seed=9, out=out, monte_carlo=slow,
                       client=client)
    killer.join()
    assert done_at_kill and done_at_kill[0] < 12  # killed mid-campaign
    assert res.chunks == 12 and res.runs == 48
    assert len(list(out.glob("chunk_*.npz"))) == 12
    here = rbf.campaign(DESIGN, runs=48, chunk=4, seed=9, monte_carlo=MC)
    np.testing.assert_array_equal(res.violated, here.violated)
    np.testing.assert_array_equal(res.distance_max, here.distance_max)
    client.wait_for_workers(2, timeout=60)  # the nanny restarts the killed worker


def test_stability_map_and_sweep_on_a_cluster(cluster):
    _, client = cluster
    op = rbf.LoopPoint()
    whole = rbf.stability_map(op, n=6)
    here = rbf.stability_map(op, n=6, chunk=10)
    there = rbf.stability_map(op, n=6, client=client, chunk=10)
    np.testing.assert_array_equal(there.spectral_radius, here.spectral_radius)
    # Newton's method iterates a chunk until all of it converged: chunks change last bits only
    np.testing.assert_allclose(here.spectral_radius, whole.spectral_radius, rtol=1e-12)
    sweep_here = rbf.uncertainty_sweep(op, masses=(0.0, 6.0), n_random=4, chunk=30)
    sweep_there = rbf.uncertainty_sweep(op, masses=(0.0, 6.0), n_random=4, chunk=30,
                                        client=client)
    np.testing.assert_array_equal(sweep_there.spectral_radius, sweep_here.spectral_radius)
    assert sweep_there.worst == sweep_here.worst


def test_command_line_campaign_resumes(tmp_path, capsys):
    """The command on the built-in spec: the design's own Monte Carlo (montecarlo.py), a few
    runs in chunks, resumed, and the same numbers on a local cluster."""
    import json

    from rbfanalysis.cli import main
    out = tmp_path / "cli"
    args = ["campaign", "--runs", "6", "--chunk", "3", "--seed", "4", "--out", str(out),
            "--json"]
    status = main(args)
    captured = capsys.readouterr()
    first = json.loads(captured.out)
    assert "rbfanalysis campaign: synthesizing the design...\n" in captured.err
    # the certified design holds in every run (validate's 10,000 runs find no violation)
    assert status == 0 and first["violations"] == 0
    assert first["runs"] == 6 and first["chunks"] == 2 and first["chunks_resumed"] == 0
    assert first["violation_probability_upper"] == rbf.validation.violation_upper_bound(0, 6)
    assert (out / "campaign.json").exists() and (out / "manifest.json").exists()
    main(args)
    again = json.loads(capsys.readouterr().out)
    assert again["chunks_resumed"] == 2 and again["violations"] == first["violations"]
    # the same campaign on a local cluster the command starts (--workers)
    pytest.importorskip("distributed", reason="the [distributed] extra is not installed")
    main(args[:-3] + ["--workers", "2", "--json"])
    cluster = json.loads(capsys.readouterr().out)
    assert cluster["violations"] == first["violations"] and cluster["chunks_resumed"] == 0
    assert cluster["worst"] == first["worst"]
    assert main(["campaign", "--runs", "6", "--chunk", "3", "--seed", "5", "--out", str(out),
                 "--json"]) == 2
    assert "another campaign" in capsys.readouterr().err


@pytest.mark.parametrize("extra", [["--runs", "0"], ["--chunk", "0"], ["--seed=-1"],
                                   ["--workers", "0"],
                                   ["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]])
def test_command_line_bad_input(extra, capsys):
    from rbfanalysis.cli import main
    assert main(["campaign", "--json", *extra]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and extra[0].split("=")[0] in captured.err


def _gradient_scenarios(design, indices, seed):
    """The design's Monte Carlo draws with the paper's gradient law (module level: picklable)."""
    return rbf.validation.monte_carlo_scenarios(design, indices, seed, update_law="gradient")


@pytest.fixture(scope="module")
def design():
    return rbf.synthesize()


def test_campaign_of_a_design_counts_as_the_monte_carlo(design):
    """The campaign's chunks (one structure per delay inside each, re-assembled) count the same
    violating runs as montecarlo.monte_carlo over the same draws, with the projection law (none)
    and with the gradient law (whose weights leave W in most of seed 0's runs: the check
    can fail)."""
    default = rbf.campaign(design, 40, chunk=15)
    assert default.violations == rbf.monte_carlo(design, runs=40).violations == 0
    gradient = rbf.MonteCarlo(_gradient_scenarios, rbf.validation.any_violation,
                              rbf.validation.SETTLE_TIME)
    counted = rbf.campaign(design, 40, chunk=15, monte_carlo=gradient)
    direct = rbf.monte_carlo(design, runs=40, update_law="gradient")
    assert counted.violations == direct.violations > 0
    assert counted.violation_probability_upper == direct.violation_probability_upper


def test_metrics_of_mixed_structures_come_back_in_order():
    """Scenarios with and without a command delay (two structures) in one call give the rows
    of the two batches run apart, in the scenarios' order."""
    base = rbf.Scenario(controller="inverse_dynamics", duration=6.0)
    delayed = base.replace(disturbances=rbf.Disturbances(delay=1), seed=3)
    mixed = rbf.simulate_metrics([base, delayed, base.replace(seed=1)], metrics_from=1.0,
                                 compile=False)
    apart = rbf.simulate_metrics([base, base.replace(seed=1)], metrics_from=1.0, compile=False)
    alone = rbf.simulate_metrics([delayed], metrics_from=1.0, compile=False)
    assert mixed.n_runs == 3
    np.testing.assert_array_equal(mixed.iae, [apart.iae[0], alone.iae[0], apart.iae[1]])
    np.testing.assert_array_equal(mixed.final_state[1], alone.final_state[0])


def test_design_monte_carlo_on_a_cluster_is_the_same(cluster, design):
    """validate's Monte Carlo (montecarlo.monte_carlo) with client=: the same counts and worst
    values as in-process, with the gradient law (so that there is something to count)."""
    _, client = cluster
    here = rbf.monte_carlo(design, runs=30, update_law="gradient", chunk=15)
    seen = []
    there = rbf.monte_carlo(design, runs=30, update_law="gradient", chunk=15, client=client,
                            progress=seen.append)
    assert there.per_check == here.per_check and there.violations == here.violations > 0
    assert there.worst == here.worst
    assert seen == [15, 30]  # one task per chunk, counted as it finishes


def test_pareto_front_on_a_cluster_is_the_same(cluster):
    """The Pareto front's points solved on the workers (their robust constraints rebuilt from
    plain keys) give the same numbers as in this process; the progress counts every point."""
    _, client = cluster
    seen = []
    here = rbf.pareto_front(n_points=3, progress=seen.append)
    there = rbf.pareto_front(n_points=3, client=client)
    assert seen == [1, 2, 3] and here.feasible.all()
    np.testing.assert_array_equal(there.position_bound, here.position_bound)
    np.testing.assert_array_equal(there.eta, here.eta)


# --- issue 22: a folder that proves its contents -------------------------------------------------

def _chunk_arrays(path):
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _save_as_is(path, arrays):
    """Write arrays as a chunk file without recomputing its meta (what an editor of the file
    would do)."""
    with open(path, "wb") as f:
        np.savez(f, **arrays)


def _flip_a_bit_of_distance_max(path):
    raw = bytearray(path.read_bytes())
    at = bytes(raw).find(_chunk_arrays(path)["distance_max"].tobytes())
    assert at > 0  # np.savez stores the arrays uncompressed: their bytes are in the file
    raw[at + 3] ^= 0x10
    path.write_bytes(bytes(raw))


def _plain_npy(path):
    with open(path, "wb") as f:
        np.save(f, np.zeros(5))


DAMAGES = {
    "bit flip": _flip_a_bit_of_distance_max,
    "truncated": lambda p: p.write_bytes(p.read_bytes()[: p.stat().st_size // 2]),
    "empty": lambda p: p.write_bytes(b""),
    "plain npy": _plain_npy,
    "missing key": lambda p: _save_as_is(p, {k: v for k, v in _chunk_arrays(p).items()
                                             if k != "iae"}),
    "no meta": lambda p: _save_as_is(p, {k: v for k, v in _chunk_arrays(p).items()
                                         if k != "meta"}),
}


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_bad_chunks_are_named_set_aside_and_recomputed(tmp_path, damage):
    """Chunk 0 copied from a seed-4 campaign (foreign), chunk 1 with its verdicts inverted
    (forged: its violations hidden, its sound runs counted), chunk 2 holding 2 of its 5 runs
    (short), chunk 3 damaged: each is set aside (its bytes kept) and recomputed, and the counts
    are those of an uninterrupted campaign."""
    reference = rbf.campaign(DESIGN, runs=20, chunk=5, seed=3, monte_carlo=MC)
    assert 0 < reference.violations < 20  # the forged chunk would change the count
    out, other = tmp_path / "c", tmp_path / "seed4"
    rbf.campaign(DESIGN, runs=20, chunk=5, seed=3, out=out, monte_carlo=MC)
    rbf.campaign(DESIGN, runs=5, chunk=5, seed=4, out=other, monte_carlo=MC)
    shutil.copy(other / "chunk_00000.npz", out / "chunk_00000.npz")
    forged = _chunk_arrays(out / "chunk_00001.npz")
    _save_as_is(out / "chunk_00001.npz", {**forged, "violated": ~forged["violated"]})
    short = _chunk_arrays(out / "chunk_00002.npz")
    _save_as_is(out / "chunk_00002.npz",
                {k: (v if k in ("meta", "start", "stop") else v[:2]) for k, v in short.items()})
    DAMAGES[damage](out / "chunk_00003.npz")
    kept = {i: (out / f"chunk_{i:05d}.npz").read_bytes() for i in range(4)}

    again = rbf.campaign(DESIGN, runs=20, chunk=5, seed=3, out=out, monte_carlo=MC)
    np.testing.assert_array_equal(again.violated, reference.violated)
    np.testing.assert_array_equal(again.distance_max, reference.distance_max)
    assert again.violations == reference.violations and again.worst == reference.worst
    assert again.chunks_resumed == 0
    d = again.to_dict()
    assert d["recomputed"] == {"foreign": 1, "forged": 1, "short": 1, "damaged": 1}
    assert d["chunks_recomputed"] == 4
    reasons = {s["chunk"]: s["reason"] for s in d["set_aside"]}
    assert reasons == {0: "foreign", 1: "forged", 2: "short", 3: "damaged"}
    for s in d["set_aside"]:  # renamed, never deleted: the bytes are all there
        assert (out / s["moved_to"]).read_bytes() == kept[s["chunk"]]
    # the recomputed folder is sound: everything resumed the next time
    third = rbf.campaign(DESIGN, runs=20, chunk=5, seed=3, out=out, monte_carlo=MC)
    assert third.chunks_resumed == 4 and third.set_aside == ()
    np.testing.assert_array_equal(third.violated, reference.violated)


def test_chunks_without_a_manifest_are_refused(tmp_path, capsys):
    """With manifest.json deleted, neither the same nor another seed reuses the chunks."""
    from rbfanalysis.cli import main
    out = tmp_path / "c"
    rbf.campaign(DESIGN, runs=10, chunk=5, seed=0, out=out, monte_carlo=MC)
    (out / "manifest.json").unlink()
    before = sorted(p.name for p in out.iterdir())
    for seed in (0, 1):
        with pytest.raises(ValueError, match=r"chunk files but no manifest\.json"):
            rbf.campaign(DESIGN, runs=10, chunk=5, seed=seed, out=out, monte_carlo=MC)
    assert main(["campaign", "--runs", "10", "--chunk", "5", "--seed", "1", "--out", str(out),
                 "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and "no manifest.json" in captured.err
    assert sorted(p.name for p in out.iterdir()) == before  # nothing written or removed


def test_two_campaigns_on_one_folder_the_second_is_refused(tmp_path, capsys):
    """A campaign holds the folder's lock while it runs: a second one (another seed, from
    another thread here, another process in use) is refused naming the lock, by the API and by
    the command (exit 2); the first one's result is that of a campaign run alone."""
    from rbfanalysis.cli import main
    from rbfanalysis.validation.campaign_store import FolderLocked
    out = tmp_path / "c"
    slow = MC._replace(scenarios=slow_standin_scenarios)
    results = []
    first = threading.Thread(target=lambda: results.append(rbf.campaign(
        DESIGN, runs=12, chunk=2, seed=0, out=out, monte_carlo=slow)))
    first.start()
    t_end = time.monotonic() + 60
    while time.monotonic() < t_end and not list(out.glob("chunk_*.npz")):
        time.sleep(0.01)
    with pytest.raises(FolderLocked, match=r"in use by another campaign .*campaign\.lock"):
        rbf.campaign(DESIGN, runs=12, chunk=2, seed=1, out=out, monte_carlo=MC)
    code = main(["campaign", "--runs", "12", "--chunk", "2", "--seed", "1", "--out", str(out)])
    captured = capsys.readouterr()
    first.join()
    assert code == 2 and "campaign.lock" in captured.err and "Traceback" not in captured.err
    alone = rbf.campaign(DESIGN, runs=12, chunk=2, seed=0, monte_carlo=MC)
    (result,) = results
    assert result.chunks_resumed == 0 and result.seed == 0
    np.testing.assert_array_equal(result.violated, alone.violated)
    np.testing.assert_array_equal(result.distance_max, alone.distance_max)
    assert json.loads((out / "manifest.json").read_text())["seed"] == 0


def test_the_lock_dies_with_its_process(tmp_path):
    """A campaign killed while it holds the lock leaves the folder usable (the OS releases an
    flock when its process ends)."""
    import subprocess
    import sys
    out = tmp_path / "c"
    code = ("import sys, time; from rbfanalysis.validation.campaign_store import CampaignFolder;"
            "f = CampaignFolder(sys.argv[1]); print('locked', flush=True); time.sleep(60)")
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE,
                            text=True, env={**os.environ, "PYTHONPATH": str(root)})
    try:
        assert proc.stdout.readline().strip() == "locked"
        with pytest.raises(ValueError, match="in use by another campaign"):
            rbf.campaign(DESIGN, runs=2, chunk=2, out=out, monte_carlo=MC)
    finally:
        proc.kill()  # as a crash would
        proc.wait()
        proc.stdout.close()
    res = rbf.campaign(DESIGN, runs=2, chunk=2, out=out, monte_carlo=MC)
    assert res.runs == 2 and res.chunks_resumed == 0


def test_a_finished_campaign_is_extended_by_more_runs(tmp_path):
    """14 runs in chunks of 5, then 23: chunks 0 and 1 are resumed, chunk 2 (10-13, now
    10-14) is short and recomputed, the rest run; the numbers are those of 23 runs at once.
    Fewer runs than the folder holds are refused."""
    out = tmp_path / "c"
    rbf.campaign(DESIGN, runs=14, chunk=5, seed=2, out=out, monte_carlo=MC)
    more = rbf.campaign(DESIGN, runs=23, chunk=5, seed=2, out=out, monte_carlo=MC)
    once = rbf.campaign(DESIGN, runs=23, chunk=5, seed=2, monte_carlo=MC)
    assert more.chunks == 5 and more.chunks_resumed == 2
    assert [(s["chunk"], s["reason"]) for s in more.set_aside] == [(2, "short")]
    np.testing.assert_array_equal(more.violated, once.violated)
    np.testing.assert_array_equal(more.distance_max, once.distance_max)
    assert json.loads((out / "manifest.json").read_text())["runs"] == 23
    with pytest.raises(ValueError, match="runs must be at least 23"):
        rbf.campaign(DESIGN, runs=20, chunk=5, seed=2, out=out, monte_carlo=MC)


def test_a_chunk_records_its_identity_version_range_and_checksum(tmp_path):
    from rbfanalysis.validation.campaign_store import array_digest, campaign_identity
    out = tmp_path / "c"
    res = rbf.campaign(DESIGN, runs=7, chunk=4, seed=5, out=out, monte_carlo=MC)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["identity"] == res.identity == campaign_identity(manifest)
    assert manifest["seed"] == 5 and manifest["runs"] == 7
    arrays = _chunk_arrays(out / "chunk_00001.npz")
    meta = json.loads(bytes(arrays.pop("meta")).decode())
    assert meta["identity"] == res.identity and meta["version"] == rbf.__version__
    assert (meta["start"], meta["stop"]) == (4, 7)
    # the checksum, computed here independently of the package: name, dtype, shape, bytes
    import hashlib
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode() + a.tobytes())
    assert meta["sha256"] == h.hexdigest() == array_digest(arrays)
    # the identity names the seed: another seed, another identity
    other = rbf.campaign(DESIGN, runs=7, chunk=4, seed=6, monte_carlo=MC)
    assert other.identity != res.identity


# --- issue 22: the command: a design file, checks before any work --------------------------------

def _counting_synthesis(monkeypatch):
    """Count the syntheses the campaign does (the one it calls for a spec)."""
    import importlib
    module = importlib.import_module("rbfanalysis.validation.campaign")
    calls = []
    real = module.synthesize

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)
    monkeypatch.setattr(module, "synthesize", counted)
    return calls


def test_command_line_campaign_of_a_design_file_does_no_synthesis(design, tmp_path, capsys,
                                                                  monkeypatch):
    """``campaign design.json``: no synthesis (counted), the same numbers as the campaign of
    the design itself; it resumes a folder started from the design and extends it."""
    from rbfanalysis.cli import main
    from rbfanalysis.cli._common import json_text
    calls = _counting_synthesis(monkeypatch)
    path = tmp_path / "design.json"
    path.write_text(json_text(design.to_dict()))  # what `design --json` prints
    out = tmp_path / "c"
    direct = rbf.campaign(design, 6, chunk=3, seed=4, out=out)
    args = ["campaign", str(path), "--runs", "6", "--chunk", "3", "--seed", "4", "--out",
            str(out), "--json"]
    assert main(args) == 0
    resumed = json.loads(capsys.readouterr().out)
    assert resumed["chunks_resumed"] == 2 and resumed["identity"] == direct.identity
    assert resumed["design_file"] == str(path) and resumed["worst"] == direct.worst
    args[3] = "9"
    assert main(args) == 0
    extended = json.loads(capsys.readouterr().out)
    assert extended["runs"] == 9 and extended["chunks_resumed"] == 2
    whole = rbf.campaign(rbf.validation.design_file.load_design_file(path), 9, chunk=3, seed=4)
    assert extended["worst"] == whole.worst and extended["violations"] == whole.violations
    # the record of the file runs the same scenarios as the design
    record = rbf.validation.design_file.load_design_file(path)
    assert record.scenario(duration=3.0) == design.scenario(duration=3.0)
    assert calls == []
    # a spec does synthesize: the counter can count
    rbf.campaign(rbf.DEFAULT_SPEC, 1, chunk=1, seed=4)
    assert calls == [1]


def _no_synthesis(*args, **kwargs):
    raise AssertionError("synthesized before the checks")


@pytest.mark.parametrize("extra, says", [
    (["--runs", "1000000000000"], "--max-memory"),
    (["--seed", "1"], "differs in seed"),
    (["--runs", "2"], "runs must be at least 4"),
    (["--chunk", "3"], "differs in chunk"),
])
def test_command_line_refuses_before_any_synthesis(tmp_path, capsys, monkeypatch, extra, says):
    """A size beyond the memory limit, a resume with another seed, fewer runs or another chunk:
    exit 2 before the design is synthesized (a synthesis would fail the test)."""
    import importlib

    from rbfanalysis.cli import main
    out = tmp_path / "c"
    rbf.campaign(DESIGN, runs=4, chunk=2, seed=0, out=out, monte_carlo=MC)
    manifest = json.loads((out / "manifest.json").read_text())
    # the folder as the built-in spec's campaign would have written it (the spec's hash)
    spec_id = rbf.validation.design_file.spec_hash(rbf.DEFAULT_SPEC)
    mc = rbf.validation.default_monte_carlo()
    name = (lambda f: f"{f.__module__}.{f.__qualname__}")
    manifest.update(spec=spec_id, scenarios=name(mc.scenarios), violations=name(mc.violations),
                    metrics_from=mc.metrics_from)
    (out / "manifest.json").write_text(json.dumps(manifest))
    monkeypatch.setattr(importlib.import_module("rbfanalysis.validation.campaign"),
                        "synthesize", _no_synthesis)
    args = {"--runs": "4", "--chunk": "2", "--seed": "0"}
    args.update(dict(zip(extra[::2], extra[1::2])))
    code = main(["campaign", "--out", str(out), "--json"] + [x for kv in args.items()
                                                             for x in kv])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == "" and says in captured.err, captured.err
    assert "synthesizing" not in captured.err


@pytest.mark.parametrize("content, says", [
    ("{", "not valid JSON"), ("[1, 2]", "must be a JSON object"),
    ('{"feasible": false}', "infeasible design"), ('{"gains": {}}', "has no 'spec'"),
])
def test_command_line_bad_design_file(tmp_path, capsys, content, says):
    from rbfanalysis.cli import main
    path = tmp_path / "d.json"
    path.write_text(content)
    assert main(["campaign", str(path), "--runs", "2"]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and says in err


@pytest.mark.parametrize("address", ["notanaddress", "tcp://127.0.0.1:1", "tcp://a b:1",
                                     "tcp://host:99999", ""])
def test_command_line_unreachable_or_malformed_scheduler(address, capsys):
    """Exit 2 naming --scheduler within seconds (a malformed address at once, an unreachable
    one after the connect timeout), no traceback."""
    pytest.importorskip("distributed", reason="the [distributed] extra is not installed")
    from rbfanalysis.cli import main
    t0 = time.monotonic()
    code = main(["campaign", "--runs", "2", "--scheduler", address, "--json"])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == "" and "--scheduler" in captured.err
    assert "Traceback" not in captured.err and len(captured.err.splitlines()) == 1
    assert time.monotonic() - t0 < 20


def _command(tmp_path, *args, **popen):
    import subprocess
    import sys
    root = Path(__file__).resolve().parents[1]
    return subprocess.Popen([sys.executable, "-m", "rbfanalysis.cli", "campaign", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            env={**os.environ, "PYTHONPATH": str(root), "MPLBACKEND": "Agg"},
                            **popen)


@pytest.fixture(scope="module")
def design_file(design, tmp_path_factory):
    from rbfanalysis.cli._common import json_text
    path = tmp_path_factory.mktemp("design") / "design.json"
    path.write_text(json_text(design.to_dict()))
    return path


@pytest.mark.slow
def test_ctrl_c_with_workers_shuts_down_quietly(design_file, tmp_path):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) while two workers
    run chunks: exit 130, one line saying so, no traceback from the command or its workers."""
    pytest.importorskip("distributed", reason="the [distributed] extra is not installed")
    out = tmp_path / "c"
    proc = _command(tmp_path, design_file, "--runs", 2000, "--chunk", 50, "--workers", 2,
                    "--out", out, start_new_session=True)
    t_end = time.monotonic() + 120
    while time.monotonic() < t_end and not list(out.glob("chunk_*.npz")):
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    assert "WARNING" not in stderr and "distributed" not in stderr, stderr
    assert stderr.splitlines()[-1] == "rbfanalysis campaign: interrupted"


def test_quiet_cluster_silences_children_with_levels_of_their_own():
    """Dask's logging configuration gives ``tornado.application`` a level of its own (ERROR):
    the root's level does not silence it, which let a closed connection's traceback through
    on Ctrl-C (a flaky test_ctrl_c_with_workers_shuts_down_quietly). Every logger of the two
    families is silenced, and restored after."""
    import logging
    from rbfanalysis._distributed import quiet_cluster
    child = logging.getLogger("tornado.application.rbfanalysis_test")
    child.setLevel(logging.ERROR)
    deep = logging.getLogger("distributed.comm.rbfanalysis_test")
    deep.setLevel(logging.WARNING)
    with quiet_cluster():
        assert not child.isEnabledFor(logging.CRITICAL)
        assert not deep.isEnabledFor(logging.CRITICAL)
    assert child.level == logging.ERROR and deep.level == logging.WARNING


@pytest.mark.slow
def test_more_workers_than_cores_warns_and_shuts_down_cleanly(design_file, tmp_path):
    pytest.importorskip("distributed", reason="the [distributed] extra is not installed")
    from rbfanalysis.cli._cluster import available_cores
    workers = available_cores() + 1
    proc = _command(tmp_path, design_file, "--runs", 4, "--chunk", 2, "--workers", workers,
                    "--json")
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert json.loads(stdout)["runs"] == 4
    assert (f"rbfanalysis campaign: warning: --workers {workers} exceeds the "
            f"{available_cores()} cores") in stderr
    for noise in ("Traceback", "CommClosedError", "still alive", "killing", "WARNING"):
        assert noise not in stderr, stderr


def test_progress_has_words_on_a_terminal_and_lines_in_a_log(monkeypatch):
    """The bar says "campaign 3/10 chunks" (3 resumed); a log gets a line every interval (here
    made short), and a quick job none."""
    import io

    from rbfanalysis._distributed import LogProgress, progress_bar

    class Terminal(io.StringIO):
        def isatty(self):
            return True
    monkeypatch.setattr("sys.stderr", Terminal())
    bar = progress_bar(10, True, "campaign", unit="chunks", initial=3)
    bar.update(2)
    bar.close()
    import sys
    assert "campaign 5/10 chunks" in sys.stderr.getvalue()
    log = io.StringIO()
    monkeypatch.setattr("sys.stderr", log)
    quick = progress_bar(4, True, "campaign", unit="chunks")
    quick.update(4)
    quick.close()
    assert log.getvalue() == ""
    slow = LogProgress(4, "campaign", "chunks", interval=0.05)
    slow.update(1)
    time.sleep(0.3)
    slow.update(3)
    slow.close()
    lines = log.getvalue().splitlines()
    assert len(lines) >= 2 and lines[0].startswith("campaign 1/4 chunks (25 %)")
    assert lines[-1].startswith("campaign 4/4 chunks (100 %)")


def test_command_line_refuses_workers_far_beyond_the_cores(capsys):
    from rbfanalysis.cli import main
    from rbfanalysis.cli._cluster import WORKERS_PER_CORE, available_cores
    limit = WORKERS_PER_CORE * available_cores()
    for command in (["campaign", "--runs", "2"], ["validate", "--n-monte-carlo", "1"]):
        assert main([*command, "--workers", str(limit + 1), "--json"]) == 2
        err = capsys.readouterr().err
        assert f"--workers must be at most {limit}" in err and "Traceback" not in err


# --- the campaign's identity and its counts (issue 26) -----------------------------------------

def other_standin_scenarios(design, indices, seed):
    """The same draws as the stand-in, under another name (another Monte Carlo all the same)."""
    return standin_scenarios(design, indices, seed)


def other_standin_violations(design, metrics):
    """Another threshold: another campaign."""
    return metrics.distance_max > 2 * THRESHOLD


def far_standin_scenarios(design, indices, seed):
    """The stand-in with every third run (0, 3, ...) starting 2 km away: out of the sane range
    (:data:`rbfanalysis.simulation.STATE_BOUND`) at its first sample."""
    out = standin_scenarios(design, indices, seed)
    return [s.replace(initial_state=(2000.0, 0.75, 0.0, 0.0, 0.0)) if i % 3 == 0 else s
            for i, s in zip(indices, out)]


IDENTITY = dict(design=DESIGN, runs=4, chunk=2, seed=1, monte_carlo=MC)
CHANGES = {  # not runs: more runs extend a campaign (fewer are refused: tested above)
    "chunk": {"chunk": 4},
    "seed": {"seed": 2},
    "metrics_from": {"monte_carlo": MonteCarlo(standin_scenarios, standin_violations, 3.0)},
    "scenarios": {"monte_carlo": MonteCarlo(other_standin_scenarios, standin_violations, 2.0)},
    "violations": {"monte_carlo": MonteCarlo(standin_scenarios, other_standin_violations, 2.0)},
    "design": {"design": replace(DESIGN, k_v=0.4)},
}


@pytest.fixture(scope="module")
def identity_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("identity") / "c"
    rbf.campaign(out=out, **IDENTITY)
    return out


@pytest.mark.parametrize("field", list(CHANGES))
def test_every_field_of_a_campaigns_identity_matters(identity_folder, tmp_path, field):
    """A folder of one campaign is refused to a campaign that differs in one field, naming it,
    and left as it was; the same campaign resumes every chunk."""
    out = tmp_path / "c"
    shutil.copytree(identity_folder, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(ValueError, match=rf"another campaign \(differs in {field}\)") as err:
        rbf.campaign(out=out, **{**IDENTITY, **CHANGES[field]})
    assert f"out {out} holds" in str(err.value)  # the folder named
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    again = rbf.campaign(out=out, **IDENTITY)
    assert again.chunks_resumed == again.chunks == 2 and again.out == str(out)


def test_a_manifest_of_another_format_is_refused(identity_folder, tmp_path):
    out = tmp_path / "c"
    shutil.copytree(identity_folder, out)
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["format"] += 1
    (out / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match=r"differs in format"):
        rbf.campaign(out=out, **IDENTITY)


def test_the_manifest_names_the_monte_carlo_by_module_and_name(identity_folder):
    """What is drawn and judged is named as module.qualname: the same in every process (a
    repr with an address would refuse a resume in another process)."""
    manifest = json.loads((identity_folder / "manifest.json").read_text())
    assert manifest["scenarios"] == f"{standin_scenarios.__module__}.standin_scenarios"
    assert manifest["violations"] == f"{standin_violations.__module__}.standin_violations"
    assert manifest["metrics_from"] == 2.0 and manifest["runs"] == 4 and manifest["seed"] == 1
    # the design by the SHA-256 of its canonical JSON (64 hex digits)
    assert re.fullmatch(r"[0-9a-f]{64}", manifest["design"])
    assert manifest["version"] == rbf.__version__


def test_a_designs_identity_is_its_spec_and_gains(design, tmp_path):
    """Two designs with the same gains and another spec are two campaigns."""
    rbf.campaign(design, runs=2, chunk=2, out=tmp_path / "c")
    other = replace(design, spec=design.spec.replace(position_bound_target=0.2))
    with pytest.raises(ValueError, match=r"differs in design"):
        rbf.campaign(other, runs=2, chunk=2, out=tmp_path / "c")


def test_campaign_counts_the_diverged_runs():
    far = MonteCarlo(far_standin_scenarios, standin_violations, metrics_from=2.0)
    res = rbf.campaign(DESIGN, runs=7, chunk=3, seed=1, monte_carlo=far)
    direct = rbf.simulate_metrics(far_standin_scenarios(DESIGN, range(7), 1), metrics_from=2.0)
    assert direct.diverged.tolist() == [i % 3 == 0 for i in range(7)]
    assert res.diverged == 3
    assert rbf.campaign(DESIGN, runs=4, chunk=2, seed=1, monte_carlo=MC).diverged == 0
    d = res.to_dict()
    assert d == {"runs": 7, "violations": res.violations,
                 "violation_probability_upper": res.violation_probability_upper,
                 "confidence": 0.95, "diverged": 3, "chunks": 3, "chunks_resumed": 0,
                 "chunk": 3, "seed": 1, "seconds": res.seconds, "worst": res.worst, "out": None,
                 "identity": res.identity, "chunks_recomputed": 0,
                 "recomputed": {"damaged": 0, "foreign": 0, "short": 0, "forged": 0},
                 "set_aside": []}
    assert res.worst["distance_max"] == float(np.max(direct.distance_max))


def test_the_full_series_of_the_first_run():
    """Run 0 is a run like any other (indices start at 0)."""
    (run,) = rbf.validation.campaign_runs(DESIGN, [0], seed=3, monte_carlo=MC)
    m = _direct(1, 3)
    d = run.distance[run.t >= 2.0 - 1e-9]
    assert float(d.max()) == pytest.approx(float(m.distance_max[0]), rel=0, abs=1e-10)


def test_the_memory_estimate_is_the_documented_sum():
    """campaign_bytes is what its docstring says: per run, per chunk, and ``parallel`` chunks'
    runs at once (so it grows with the chunk and with the chunks in memory)."""
    import importlib
    cp = importlib.import_module("rbfanalysis.validation.campaign")  # the module, not the function
    for runs, chunk, parallel in ((100, 10, 2), (7, 50, 1), (10**6, 1000, 4)):
        chunks = -(-runs // chunk)
        expected = (cp.RESULT_BYTES_PER_RUN * runs + cp.CHUNK_BYTES * chunks
                    + cp.RUN_BYTES_PER_RUN * min(chunk, runs) * parallel)
        assert cp.campaign_bytes(runs, chunk, parallel) == pytest.approx(expected, rel=1e-15)
    assert cp.campaign_bytes(1000, 100) > cp.campaign_bytes(1000, 10)
    assert cp.campaign_bytes(1000, 100, 2) > cp.campaign_bytes(1000, 100, 1)


@pytest.mark.parametrize("kw, name", [({"seed": -1}, "seed"), ({"seed": 2.5}, "seed")])
def test_campaign_runs_names_a_bad_seed(kw, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        rbf.validation.campaign_runs(DESIGN, [0], monte_carlo=MC, **kw)


def test_robot_option_is_refused_with_a_design_file(design_file, tmp_path, capsys):
    """A design is synthesized for its robot: --robot with a design file is bad input naming
    the option, before any run (nothing written to --out)."""
    from rbfanalysis.cli import main
    out = tmp_path / "c"
    assert main(["campaign", str(design_file), "--robot", "pioneer_3dx", "--runs", "2",
                 "--out", str(out), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and "--robot applies to a spec" in captured.err
    assert not out.exists() or not any(out.iterdir())


def test_a_campaign_of_an_infeasible_spec_keeps_the_synthesis_answer():
    """Nothing to run: InfeasibleSpecError says what to relax and keeps the InfeasibleDesign
    (the command line prints it)."""
    spec = rbf.DEFAULT_SPEC.replace(robot=rbf.model.params.IROBOT_CREATE_MRCLAM)
    with pytest.raises(rbf.validation.InfeasibleSpecError, match="v_max") as err:
        rbf.campaign(spec, runs=2, chunk=2)
    assert isinstance(err.value.design, rbf.InfeasibleDesign)
    assert err.value.design.relaxations
