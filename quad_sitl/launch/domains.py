"""ROS domain ids for private graphs, claimed so that no two graphs of this machine share one.

A graph hears every participant of its ROS_DOMAIN_ID: a second graph in the same domain on the
same machine adds readers that the simulator counts at start-up (it may start before the
launcher's own listener is matched, which then never hears /clock) and writers whose messages
the controllers take for their own. An id is claimed with an exclusive, non-blocking ``flock`` on
``$TMPDIR/quad_control-domains/<id>.lock`` (:func:`quad_sitl.launch.sched.claim_lock`): the
kernel drops the lock when the holder closes it or ends, however it ends, so a crashed run
leaves nothing claimed. ``quad-sitl run``, the campaign's graphs and the test fixtures
(quad_sitl.testing.private_domain_id) all claim here.

Ids are in 1..101, the range ROS 2 recommends on Linux (higher ids can meet the ephemeral
ports). The search starts at a pid-dependent offset, so that even without the lock directory two
processes rarely try the same id first.
"""

from __future__ import annotations

import os
import tempfile

from quad_sitl.launch.sched import claim_lock

__all__ = ["LOCK_DIR", "FIRST", "LAST", "Claim", "claim"]

LOCK_DIR = os.path.join(tempfile.gettempdir(), "quad_control-domains")
FIRST, LAST = 1, 101

_counter = [0]


class Claim:
    """A claimed domain id; :meth:`release` (or the process's end) gives it back."""

    def __init__(self, domain: int, fd: int):
        self.domain = domain
        self._fd = fd

    @property
    def held(self) -> bool:
        return self._fd is not None

    def release(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __del__(self):  # a claim nobody refers to any more is given back
        self.release()

    def __repr__(self):
        return f"Claim(domain={self.domain}, held={self.held})"


def claim(lock_dir: str | None = None) -> Claim:
    """Claim a domain id in FIRST..LAST that no process of this machine holds (this one
    included: a second flock on an id it holds fails too); RuntimeError if every one is held."""
    lock_dir = LOCK_DIR if lock_dir is None else lock_dir
    n = LAST - FIRST + 1
    _counter[0] += 1
    start = (os.getpid() * 7 + _counter[0] * 13) % n
    for k in range(n):
        domain = FIRST + (start + k) % n
        fd = claim_lock(lock_dir, f"{domain}.lock")
        if fd is not None:
            return Claim(domain, fd)
    raise RuntimeError(f"no free ROS domain id in {FIRST}..{LAST} (all locked under "
                       f"{lock_dir}): end some graphs, or pass a domain id")
