"""The results of a flight as every command prints and writes them: the table, ``--json``,
``--plot``."""

from __future__ import annotations

import json

from quad_sitl import metrics, plots


def trace_results(trace, sc) -> dict:
    """The metrics of an in-process :class:`quad_sitl.sim.Trace` of scenario ``sc`` (the events
    it reached, the scenario's windows)."""
    return metrics.compute_for(trace.data, [e.t_s for e in sc.events if e.t_s < trace.sim_s],
                               sc.metrics, real_time_factor=trace.real_time_factor)


def write_outputs(results, data, sc, title, *, json_path=None, plot_path=None):
    """Print the results table; write the results as JSON to ``json_path`` and the overview
    figure of ``data`` to ``plot_path`` (each when given)."""
    print(metrics.format_table(results, title))
    if json_path:
        with open(json_path, "w") as f:
            json.dump({"scenario": sc.name, **results}, f, indent=2, allow_nan=True)
        print(f"wrote {json_path}")
    if plot_path:
        plots.overview(data, [e.t_s for e in sc.events], plot_path,
                       title=f"{sc.name}: {title}")
        print(f"wrote {plot_path}")
