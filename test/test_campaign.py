"""quad-sitl campaign (issue 17): spec validation, batch = single, determinism across workers and
chunkings, resume after a killed run, a separate dask scheduler + two workers."""

from __future__ import annotations

import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from quad_sitl import cli  # noqa: E402
from quad_sitl.campaign import runner, trials  # noqa: E402
from quad_sitl.campaign import spec as spec_mod

HERE = Path(__file__).parent
TINY = HERE / "data" / "campaign_tiny.yaml"
BIN = Path(sys.executable).parent
#: the test's campaign: 0.25 s flights, 28 trials in two families (one per controller)
FAST = {"seeds": 2, "chunk_size": 4, "scenario": {"duration_s": 0.25, "payload": {"events": [
    {"t_s": 0.12, "delta_kg": -1.0}]}, "metrics": {"steady_start_s": 0.05,
                                                   "exclude_after_event_s": 0.05}},
        "escalations": [{"name": "wind", "factor": "wind_mean_m_s",
                         "levels": [[0, 0, 0], [8, 0, 0]], "seeds": 2},
                        {"name": "delay", "delay_margin": True, "levels": [0.0, 0.05, 0.2],
                         "seeds": 2}]}


def _spec_file(tmp_path, **over):
    import yaml

    data = yaml.safe_load(TINY.read_text())
    data.update(FAST)
    data.update(over)
    data["base"] = "paper"
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def _same(a, b):
    import pandas.testing as pdt

    pdt.assert_frame_equal(a.reset_index(drop=True), b.reset_index(drop=True), check_exact=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The campaign on an embedded 2-worker cluster, default chunks."""
    d = tmp_path_factory.mktemp("campaign")
    path = _spec_file(d)
    sp = spec_mod.load(path)
    df = runner.run(sp, d / "ref", workers=2, quiet=True)
    return path, sp, df


# ------------------------------------------------------------------ spec and bad input
def _cli(argv, capsys):
    rc = cli.main(["campaign", *map(str, argv)])
    return rc, capsys.readouterr().err.strip().splitlines()


def test_example_spec_is_valid():
    sp = spec_mod.load(Path(cli.__file__).parents[1] / "config/campaigns/example.yaml")
    assert sp.controllers == ("asmc/adrc", "se3/se3", "pid/pid")
    assert len(runner.plan(sp)) == 3  # one family (batch) per controller


def test_factor_typo_one_line(tmp_path, capsys):
    p = _spec_file(tmp_path, factors={"payload_ration": {"dist": "uniform", "low": 0.9,
                                                         "high": 1.1}})
    rc, err = _cli([p], capsys)
    assert rc == 2 and len(err) == 1
    assert "factors.payload_ration: unknown factor" in err[0]


def test_impossible_distribution_one_line(tmp_path, capsys):
    p = _spec_file(tmp_path, factors={"inertia_scale": {"dist": "uniform", "low": 1.2,
                                                        "high": 0.8}})
    rc, err = _cli([p], capsys)
    assert rc == 2 and len(err) == 1 and "impossible distribution" in err[0], err
    p = _spec_file(tmp_path, factors={"inertia_scale": {"dist": "uniform", "low": -1.0,
                                                        "high": 0.8}})
    rc, err = _cli([p], capsys)
    assert rc == 2 and len(err) == 1 and "leaves inertia_scale's range" in err[0], err


def test_one_line_per_bad_key(tmp_path, capsys):
    p = _spec_file(tmp_path, seedz=3, success={"max_eror_m": 1.0},
                   factors={"thrust_scale": {"dist": "normal", "mean": 1.0, "std": -1}})
    rc, err = _cli([p], capsys)
    assert rc == 2 and len(err) == 3, err


def test_unreachable_scheduler_one_line(tmp_path, capsys):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    rc, err = _cli([_spec_file(tmp_path), "--scheduler", f"tcp://127.0.0.1:{port}", "--out",
                    tmp_path / "o", "--quiet"], capsys)
    assert rc == 2 and len(err) == 1 and "cannot be reached" in err[0], err


# ------------------------------------------------------------------ the batch
def test_batch_equals_single_runs_to_the_bit(tmp_path):
    sp = spec_mod.load(_spec_file(tmp_path))
    cells = [c for c in trials.cells(sp) if c.controller == "asmc/adrc"]
    picks = [(cells[1], 0), (cells[-1], 1), (cells[1], 1)]  # windy and a 0.2 s delay
    batch = trials.fly(sp, picks)
    for t, row in zip(picks[:2], batch):
        one = trials.fly(sp, [t])[0]
        assert one.keys() == row.keys()
        for k in one:
            assert one[k] == row[k] or (isinstance(one[k], float) and math.isnan(one[k])
                                        and math.isnan(row[k])), k


def test_member_wind_equals_wind():
    import dataclasses

    from quad_sim_node.core.disturbances import MemberWind, Wind, WindParams

    base = WindParams(mean_m_s=(2.0, 1.0, 0.0), sigma_m_s=(0.5, 0.5, 0.2))
    seeds = np.array([3, 11, 42])
    mw = MemberWind(dataclasses.replace(base, seed=seeds, mean_m_s=(np.array([1.0, 2.0, 3.0]),
                                                                     1.0, 0.0)))
    for i, s in enumerate(seeds):
        w = Wind(dataclasses.replace(base, seed=int(s), mean_m_s=(float(i + 1), 1.0, 0.0)))
        for t in (0.0, 0.013, 7.5, 41.3, 60.0):
            assert tuple(f[i] for f in mw.force_w_n(t)) == w.force_w_n(t)


def test_trial_reproducible_from_spec_cell_seed(reference, tmp_path):
    _, sp, df = reference
    cell = [c for c in trials.cells(sp) if c.group == "delay"][2]
    row = trials.fly(sp, [(cell, 1)])[0]
    ref = df[(df["cell"] == cell.key) & (df["seed"] == 1)].iloc[0]
    assert row["flight_max_error_m"] == ref["flight_max_error_m"]
    assert (row["seed_entropy"], row["seed_spawn_key"]) == (sp.seed, ref["seed_spawn_key"])


# ------------------------------------------------------------------ execution
@pytest.fixture(scope="module")
def client1():
    """An embedded cluster of one worker."""
    c = runner.connect(workers=1)
    yield c
    cluster = c.cluster
    c.close()
    cluster.close()


def test_results_do_not_depend_on_workers_or_chunks(reference, client1, tmp_path):
    path, sp, ref = reference
    assert len(ref) == 28 and ref["success"].any()
    df = runner.run(sp, tmp_path / "w1", client=client1, chunk_size=5, quiet=True)
    _same(ref, df)
    assert (tmp_path / "w1" / "results.parquet").exists()


SHM = Path("/dev/shm")


def _remove_semaphores_of_the_dead(before: set):
    """The POSIX semaphores (``sem.mp-*``) of multiprocessing that the killed run made: its
    resource tracker died with it and cannot unlink them. Those no live process maps go."""
    from quad_sitl.launch import shm

    time.sleep(0.5)  # the group is gone: SIGKILL is delivered, maps are released
    used = shm.mapped()
    for name in set(os.listdir(SHM)) - before:
        if name.startswith("sem.mp-") and name not in used:
            try:
                (SHM / name).unlink()
            except OSError:
                pass


def test_resume_after_killed_run(reference, client1, tmp_path):
    path, sp, ref = reference
    out = tmp_path / "killed"
    cmd = [str(BIN / "quad-sitl"), "campaign", str(path), "--workers", "1", "--chunk-size", "2",
           "--out", str(out), "--quiet"]
    before = set(os.listdir(SHM))
    p = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(list((out / "chunks").glob("*.parquet"))) < 3:
            time.sleep(0.2)
    finally:
        os.killpg(p.pid, signal.SIGKILL)  # the run and its worker processes
        p.wait()
        _remove_semaphores_of_the_dead(before)
    done = {f.name: f.stat().st_mtime_ns for f in (out / "chunks").glob("*.parquet")}
    assert 3 <= len(done) < 14
    df = runner.run(sp, out, client=client1, resume=True, quiet=True)
    _same(ref, df)
    for name, mt in done.items():  # the chunks done before the kill were not flown again
        assert (out / "chunks" / name).stat().st_mtime_ns == mt


def test_separate_scheduler_and_two_workers(reference, tmp_path):
    path, sp, ref = reference
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    addr = f"tcp://127.0.0.1:{port}"
    dask = shutil.which("dask", path=str(BIN)) or str(BIN / "dask")
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen([dask, "worker", addr, "--nthreads", "1",
                                           "--no-dashboard", "--host", "127.0.0.1"],
                                          stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL))
        from dask.distributed import Client

        client = Client(addr, timeout="30s")
        try:
            client.wait_for_workers(2, timeout=60)
            df = runner.run(sp, tmp_path / "sched", client=client, quiet=True)
        finally:
            client.close()
        _same(ref, df)
    finally:
        for p in reversed(procs):  # ended by PID
            os.kill(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.kill(p.pid, signal.SIGKILL)
                p.wait()


def test_report_figures_and_summary(reference, tmp_path):
    from quad_sitl.campaign import report

    _, sp, df = reference
    md = report.build(df, sp, tmp_path)
    assert "| asmc/adrc | paper | calm | 2 |" in md and "delay margin" in md
    for f in ("report.md", "table.md", "summary.json", "box_max_error_m.png",
              "escalation_delay.png", "escalation_wind.png"):
        assert (tmp_path / f).stat().st_size > 0
    short = (tmp_path / "table.md").read_text().splitlines()  # the README's few lines
    assert len(short) == 2 + 4 and short[2].startswith("| asmc/adrc | paper calm | 2 | ")
    lo, hi = report.wilson(8, 10)
    assert 0.49 < lo < 0.5 and 0.94 < hi < 0.95  # the textbook 8/10: [0.490, 0.943]


# ------------------------------------------------------------------ traces
def _one_cell(tmp_path, success):
    """The test's campaign cut to one cell (asmc/adrc, no escalations): two trials."""
    return spec_mod.load(_spec_file(tmp_path, success=success, escalations=[],
                                    matrix={"controllers": ["asmc/adrc"]}))


def test_trace_kept_for_failed_trials_only(client1, tmp_path):
    impossible = _one_cell(tmp_path, {"max_error_m": 1e-9})  # no trial can pass
    df = runner.run(impossible, tmp_path / "fail", client=client1, quiet=True)
    assert len(df) == 2 and not df["success"].any()
    cell = trials.cells(impossible)[0]
    kept = sorted(p.name for p in (tmp_path / "fail" / "traces").iterdir())
    assert kept == [trials.trace_name(cell.key, s) for s in (0, 1)]
    with np.load(tmp_path / "fail" / "traces" / kept[1]) as z:
        assert str(z["cell"]) == cell.key and int(z["seed"]) == 1
        assert set(trials.TRACE_CHANNELS) <= set(z.files)
        assert len(z["t_s"]) == len(z["x_m"]) == len(z["mass_est_kg"]) == 25  # 0.25 s, 100 Hz
        assert np.all(np.isfinite(z["x_m"])) and z["x_m"].dtype == np.float32

    easy = _one_cell(tmp_path, {"max_error_m": 100.0})  # every trial passes
    df = runner.run(easy, tmp_path / "pass", client=client1, quiet=True)
    assert df["success"].all()
    assert list((tmp_path / "pass" / "traces").iterdir()) == []
    runner.run(easy, tmp_path / "pass", client=client1, quiet=True, keep_traces=True)
    assert len(list((tmp_path / "pass" / "traces").iterdir())) == 2  # on request: all


# ------------------------------------------------------------------ --through-graph input
def test_through_graph_refuses_factors_a_scenario_cannot_say(tmp_path, capsys):
    rc, err = _cli([_spec_file(tmp_path), "--through-graph", "1", "--out", tmp_path / "o"],
                   capsys)
    assert rc == 2 and len(err) == 1, err
    assert "initial_position_m, thrust_scale cannot be written in a scenario file" in err[0]
    assert not (tmp_path / "o").exists()  # refused before anything flew
    rc, err = _cli([_spec_file(tmp_path), "--through-graph", "0"], capsys)
    assert rc == 2 and err == ["quad-sitl campaign: error: --through-graph: 0 is not a positive "
                               "integer"]


def test_through_graph_comparison_names_a_mismatch():
    from quad_sitl.campaign import graph

    row = {"success": True, "diverged": False, "max_error_m": 0.0123, "rms_error_m": 0.01,
           "ev0_t_s": 1.0, "ev0_settle_s": float("nan"), "f_payload_ratio": 1.1}
    same = {"diverged": False, "max_error_m": 0.0123 * (1 + 1e-12), "rms_error_m": 0.01,
            "ev0_t_s": 9.0, "ev0_settle_s": float("nan")}
    assert graph.compare_row(row, same, True) == []
    assert graph.compare_row(row, {**same, "max_error_m": 0.0124}, True) == [
        "max_error_m 0.0123 != 0.0124"]
    assert graph.compare_row(row, same, False) == ["success True != False"]
