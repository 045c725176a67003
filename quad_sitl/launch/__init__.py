"""The quad-sitl launcher: start the node graph as processes, watch it, collect what it says.

* :mod:`.specs` -- what the graph is: the nodes, their parameters, the params file;
* :mod:`.sched` -- where and how its processes run: CPU plan, SCHED_FIFO / SCHED_BATCH;
* :mod:`.graph` -- process control: start, watch, stop by PID;
* :mod:`.watchdog` -- which node hangs;
* :mod:`.monitor` -- the listener; :mod:`.result` -- what a flight returns;
* :mod:`.run` -- ``quad-sitl run`` (:class:`~.run.Runner`), :mod:`.compose` -- ``--compose``;
* :mod:`.vehicles` -- ``--vehicle``; :mod:`.realtime_stats` -- the realtime table.
"""
