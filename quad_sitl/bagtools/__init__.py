"""Bag tools of ``quad-sitl``: record a run, play a bag back, check a replay, report a bag.

* :mod:`.record` -- :class:`Recorder`, the sink that ``quad-sitl run --record`` hands to the
  launcher's listener: every message it receives is written to a rosbag2 (Jazzy) MCAP bag folder
  (quad_sitl.bag.BagWriter) from a writer thread, with log times in sim time (lockstep) or
  wall time (realtime); messages the writer cannot keep up with are counted as dropped, never lost
  silently.
* :mod:`.source` -- :class:`BagSource`, a bag opened for the tools: one-line errors for bad input,
  the decoded messages per topic (the same ``decoded(topic)`` as the listener, so the trace of
  quad_sitl.launch.monitor is built the same way from a bag), the recorded scenario, and the
  completeness of a lockstep recording.
* :mod:`.report` -- ``quad-sitl report``: results table, JSON (keys of ``quad-sitl sim --json``)
  and the figures.
* :mod:`.replay` -- ``quad-sitl replay-check``: the recorded inputs through the controllers, the
  outputs compared with the recorded ones.
* :mod:`.play` -- ``quad-sitl play``: publish a bag with its recorded timing and QoS, optionally
  with /clock.

docs/bags.md describes the layout, the time base and the commands.
"""

from .source import BagSource, open_bag

__all__ = ["BagSource", "open_bag"]
