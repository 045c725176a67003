"""Private ROS domain ids (quad_sitl.launch.domains): a graph started without one claims an id
that no other graph of this machine holds, the fixtures and ``quad-sitl run`` alike, and gives
it back when it is closed or its process ends."""

from __future__ import annotations

import subprocess
import sys

import pytest

from quad_sitl import testing
from quad_sitl.launch import domains, graph

ALL = domains.LAST - domains.FIRST + 1


def _claim_all(lock_dir):
    got = []
    with pytest.raises(RuntimeError, match=r"no free ROS domain id in 1\.\.101"):
        while True:
            got.append(domains.claim(lock_dir=lock_dir))
    return got


def test_graphs_without_a_domain_id_never_share_one(monkeypatch, tmp_path):
    monkeypatch.setattr(domains, "LOCK_DIR", str(tmp_path))
    a, b = graph.Graph([], workdir=tmp_path / "a"), graph.Graph([], workdir=tmp_path / "b")
    assert a.domain_id != b.domain_id
    rest = _claim_all(str(tmp_path))
    assert len(rest) == ALL - 2
    assert {c.domain for c in rest} == set(range(1, 102)) - {a.domain_id, b.domain_id}
    a.close()  # given back: the next claim finds it
    again = domains.claim(lock_dir=str(tmp_path))
    assert again.domain == a.domain_id
    for c in rest + [again]:
        c.release()
    b.close()
    assert graph.Graph([], domain_id=7, workdir=tmp_path / "c").domain_claim is None


def test_an_id_held_by_another_process_is_skipped_until_it_ends(tmp_path):
    code = ("import sys; from quad_sitl.launch import domains; "
            f"c = domains.claim(lock_dir={str(tmp_path)!r}); print(c.domain, flush=True); "
            "sys.stdin.read()")
    p = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, text=True)
    try:
        held = int(p.stdout.readline())
        mine = _claim_all(str(tmp_path))
        assert held not in {c.domain for c in mine} and len(mine) == ALL - 1
    finally:
        p.stdin.close()
        p.wait(10)
    for c in mine:
        c.release()
    # the process has ended (the kernel dropped its lock): every id is free again
    assert len(_claim_all(str(tmp_path))) == ALL


def test_the_fixtures_and_the_launcher_claim_from_one_pool(monkeypatch, tmp_path):
    monkeypatch.setattr(domains, "LOCK_DIR", str(tmp_path))
    monkeypatch.setattr(testing, "_claimed", [])
    d = testing.private_domain_id()
    g = graph.Graph([], workdir=tmp_path / "g")
    assert g.domain_id != d and testing.domain_held(d)
    testing.release_domain_id(d)
    assert not testing.domain_held(d)
    g.close()
