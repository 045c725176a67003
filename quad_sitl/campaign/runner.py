"""Chunks of trials on Dask distributed, streamed to Parquet as they finish.

A chunk is a run of consecutive seeds of one cell (``chunk_size`` trials, flown as batches by
:func:`quad_sitl.campaign.trials.fly`). Its rows are written by the client to
``OUT/chunks/<chunk>.parquet`` (written to a temporary name, then renamed) the moment it
finishes, so a crash costs at most the chunks in flight and ``--resume`` skips every chunk whose
file exists. Chunk names are the cell's hash and the seed range, so they are the same on every
run of the spec with the same chunk size (kept in ``OUT/manifest.json``). The trace of every
failed trial (of every trial with ``keep_traces``) comes back with its chunk and is written by
the client to ``OUT/traces/<cell>_s<seed>.npz`` (:func:`quad_sitl.campaign.trials.trace_name`).

Why Parquet (pyarrow): columnar, typed, compressed, read as is by pandas, polars, DuckDB and
Spark; one small file per chunk makes each write atomic and append-only without a database, and
``results.parquet`` is their union at the end.
"""

from __future__ import annotations

import json
import os
import resource
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from quad_sitl.campaign import trials as trials_mod
from quad_sitl.campaign.spec import SpecError, scenario_data


@dataclass(frozen=True)
class Chunk:
    name: str
    family: str
    trials: tuple  #: ((Cell, seed), ...), all of one family


def plan(spec, chunk_size=None) -> list[Chunk]:
    """The chunks: each family's trials (its cells in order, then seeds) cut every chunk_size."""
    size = chunk_size or spec.chunk_size
    fams = {}
    for cell in trials_mod.cells(spec):
        fams.setdefault(trials_mod.family(cell), []).extend((cell, i) for i in range(cell.seeds))
    out = []
    for fam, trials in fams.items():
        for start in range(0, len(trials), size):
            stop = min(start + size, len(trials))
            out.append(Chunk(f"{trials_mod.crc(fam):08x}-{start:06d}-{stop:06d}", fam,
                             tuple(trials[start:stop])))
    return out


def run_chunk(spec, trials, data, duration_s=None, keep_traces=False):
    """On a worker: fly the chunk; (rows, worker stats, traces of the failed trials, of all
    with ``keep_traces``)."""
    t0 = time.perf_counter()
    traces = {}
    rows = trials_mod.fly(spec, list(trials), duration_s=duration_s, data=data, traces=traces,
                          keep_traces=keep_traces)
    wall = time.perf_counter() - t0
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return rows, {"wall_s": wall, "max_rss_mb": rss_mb, "pid": os.getpid()}, traces


def write_traces(traces_dir: Path, traces: dict):
    """Each trace as ``traces_dir/<trace_name>.npz`` (compressed; written to a temporary name,
    then renamed)."""
    import numpy as np

    for name, arrays in traces.items():
        path = traces_dir / name
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)
        os.replace(tmp, path)


def _write(path: Path, rows):
    import pyarrow as pa
    import pyarrow.parquet as pq

    tmp = path.with_suffix(".tmp")
    pq.write_table(pa.Table.from_pylist(rows), tmp)
    os.replace(tmp, path)


def read_results(out: Path):
    """Every chunk's rows as one pandas DataFrame (sorted by cell and seed)."""
    import pandas as pd
    import pyarrow.parquet as pq

    files = sorted((Path(out) / "chunks").glob("*.parquet"))
    if not files:
        return pd.DataFrame()
    df = pd.concat([pq.read_table(f).to_pandas() for f in files], ignore_index=True)
    return df.sort_values(["cell", "seed"], kind="stable").reset_index(drop=True)


class Progress:
    def __init__(self, total, done, stream=sys.stderr, quiet=False):
        self.total, self.done0, self.done = total, done, done
        self.t0 = time.perf_counter()
        self.stream, self.quiet = stream, quiet
        self.last = 0.0

    def add(self, n, force=False):
        self.done += n
        now = time.perf_counter()
        if self.quiet or (not force and now - self.last < 0.5 and self.done < self.total):
            return
        self.last = now
        el = now - self.t0
        rate = (self.done - self.done0) / el if el > 0 else 0.0
        left = self.total - self.done
        eta = f"{left / rate:.0f} s" if rate > 0 else "?"
        self.stream.write(f"\rcampaign: {self.done}/{self.total} trials, {rate:.1f} trials/s, "
                          f"ETA {eta}   ")
        if self.done >= self.total:
            self.stream.write("\n")
        self.stream.flush()


def connect(workers=None, scheduler=None):
    """A dask Client: to ``scheduler`` or to an embedded LocalCluster of ``workers`` processes
    (default: the machine's cores), one thread each."""
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="5s")
        except (OSError, TimeoutError) as exc:
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise SpecError([f"--scheduler {scheduler}: cannot be reached ({msg})"]) from None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=40)
    return Client(cluster)


def run(spec, out, *, workers=None, scheduler=None, resume=False, chunk_size=None,
        duration_s=None, quiet=False, client=None, stats=None, keep_traces=False):
    """Fly every chunk of ``spec`` not yet in ``out``; returns the results DataFrame. The
    traces of the failed trials (of every trial with ``keep_traces``) go to ``out/traces/``."""
    out = Path(out)
    chunks_dir = out / "chunks"
    traces_dir = out / "traces"
    manifest = out / "manifest.json"
    if resume and manifest.exists():
        chunk_size = json.loads(manifest.read_text())["chunk_size"]
    else:
        for d in (chunks_dir, traces_dir):
            if d.exists():
                for f in d.iterdir():
                    f.unlink()
    chunks_dir.mkdir(parents=True, exist_ok=True)
    traces_dir.mkdir(parents=True, exist_ok=True)
    size = chunk_size or spec.chunk_size
    manifest.write_text(json.dumps({"spec": spec.source, "name": spec.name, "chunk_size": size,
                                    "seed": spec.seed}, indent=1))
    todo = plan(spec, size)
    total = sum(len(c.trials) for c in todo)
    todo = [c for c in todo if not (chunks_dir / f"{c.name}.parquet").exists()]
    done = total - sum(len(c.trials) for c in todo)
    prog = Progress(total, done, quiet=quiet)
    own = client is None
    if own:
        client = connect(workers, scheduler)
    try:
        from dask.distributed import as_completed

        datas = {}
        futs = []
        for c in todo:
            cell = c.trials[0][0]
            if c.family not in datas:
                datas[c.family] = scenario_data(spec, cell.scenario, cell.scenario_overrides,
                                                cell.controller)
            futs.append(client.submit(run_chunk, spec, c.trials, datas[c.family], duration_s,
                                      keep_traces, key=f"chunk-{spec.name}-{c.name}",
                                      pure=False))
        names = {f.key: c.name for f, c in zip(futs, todo)}
        for fut in as_completed(futs):
            rows, st, traces = fut.result()
            write_traces(traces_dir, traces)  # before the chunk: --resume then has them
            _write(chunks_dir / f"{names[fut.key]}.parquet", rows)
            if stats is not None:
                stats.append({**st, "trials": len(rows)})
            prog.add(len(rows))
            fut.release()
        if prog.done < total or not todo:
            prog.add(0, force=True)
    finally:
        if own:
            cluster = getattr(client, "cluster", None)
            client.close()
            if cluster is not None:
                cluster.close()
    df = read_results(out)
    df.to_parquet(out / "results.parquet", index=False)
    return df
