"""quad_sitl: the tooling on top of the controllers and the vehicle.

The in-process runner (``sim``), the batched sweep, scenarios, metrics and plots, the launcher of
the node graph, the bag tools and the ``quad-sitl`` command line. It imports quad_control,
quad_sim_node and quad_common; nothing below imports it.
"""
