"""bench/bench_core.py's side-by-side comparison with another revision (``--against REV``): the
revision's tree is exported and timed in a fresh process that imports that tree, not this one."""

from __future__ import annotations

import importlib.util
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _bench_core():
    spec = importlib.util.spec_from_file_location("bench_core", ROOT / "bench" / "bench_core.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _in_git_checkout() -> bool:
    return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"],
                          capture_output=True).returncode == 0


@pytest.mark.skipif(not _in_git_checkout(), reason="needs the repository's git history")
def test_a_revision_is_timed_from_its_own_tree(tmp_path):
    bench = _bench_core()
    tree = bench.export_revision("HEAD", tmp_path / "tree")
    assert (tree / "quad_sitl" / "sim.py").is_file()
    # the child imports the exported tree: a marker in it shows up in the child's import
    (tree / "quad_sitl" / "sim.py").write_text(
        (tree / "quad_sitl" / "sim.py").read_text() + "\nraise RuntimeError('exported tree')\n")
    with pytest.raises(SystemExit, match="exported tree"):
        bench.timed_tree(tree, "paper", 0.1, 0)


@pytest.mark.skipif(not _in_git_checkout(), reason="needs the repository's git history")
def test_against_gives_both_trees_times_for_every_row():
    bench = _bench_core()
    rows = bench.against("HEAD", "paper", (("float", 0.2, 0), ("batch", 0.1, 4)), 1)
    assert [r[:3] for r in rows] == [("float", 0.2, 0), ("batch", 0.1, 4)]
    for _label, _dur, _batch, w_this, w_base in rows:
        assert 0.0 < w_this < 60.0 and 0.0 < w_base < 60.0


def test_an_unknown_revision_is_one_line(tmp_path):
    bench = _bench_core()
    with pytest.raises(SystemExit, match="--against no-such-rev: git archive failed"):
        bench.export_revision("no-such-rev", tmp_path / "tree")
