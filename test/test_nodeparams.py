"""The committed config/nodes/*.yaml: generated from the nodes' declarations, the launcher's values
for the paper scenario, and read by rcl itself as a ``--params-file``."""

from __future__ import annotations

from pathlib import Path

import pytest
import rclpy
import yaml
from rclpy.signals import SignalHandlerOptions

from quad_sitl import nodeparams
from quad_sitl.launch import domains

NODES_DIR = Path(__file__).resolve().parents[1] / "config" / "nodes"


@pytest.fixture(scope="module")
def generated():
    return nodeparams.expected()


def _committed(name):
    return yaml.safe_load((NODES_DIR / name).read_text())["/**"]["ros__parameters"]


def test_committed_files_are_the_generated_ones(generated):
    """Fails when a node adds, drops or changes a parameter and the files were not regenerated."""
    committed = sorted(p.name for p in NODES_DIR.glob("*.yaml"))
    assert committed == sorted(generated), f"config/nodes/ is stale: run {nodeparams.COMMAND}"
    for name, text in generated.items():
        assert (NODES_DIR / name).read_text() == text, \
            f"config/nodes/{name} is stale: run {nodeparams.COMMAND}"
    assert {"quad_sim_node.yaml", "trajectory_node.yaml", "asmc_position_node.yaml",
            "adrc_attitude_node.yaml"} <= set(committed)


def test_files_carry_what_the_launcher_passes_for_paper(tmp_path):
    """Every parameter ``quad-sitl run paper`` gives a node has that value in its file, but for
    the three documented differences (nodeparams' docstring)."""
    from quad_sitl import scenario as scenario_mod
    from quad_sitl.launch.run import Runner, RunOptions

    runner = Runner("paper", RunOptions(workdir=str(tmp_path)))  # builds the specs only
    sc = scenario_mod.load(runner.scenario_path)
    for spec in runner.graph.specs:
        values = _committed(f"{spec.name}.yaml")
        for key, launched in spec.params.items():
            mine = values[key]
            if key == "scenario":
                assert str(scenario_mod.resolve(mine).resolve()) == launched
            elif key == "duration_s":
                assert mine == 0.0 and launched == sc.duration_s
            elif key == "expected_clock_subscribers":
                assert mine == launched - 1  # the launcher's listener
            else:
                assert mine == (list(launched) if isinstance(launched, tuple) else launched), \
                    f"{spec.name}.{key}"


def test_rcl_reads_the_files_as_params_file():
    """Each file passed as ``--ros-args --params-file`` (as ros2 run does) sets every parameter
    of the node, to the file's value: each key is one the node declares."""
    for name in sorted(p.name for p in NODES_DIR.glob("*.yaml")):
        stem = name[:-5]
        spec = nodeparams.specs()[stem]
        cls = nodeparams.node_class(spec.module, spec.name)
        ctx = rclpy.context.Context()
        claim = domains.claim()
        rclpy.init(context=ctx, domain_id=claim.domain,
                   args=["--ros-args", "--params-file", str(NODES_DIR / name)],
                   signal_handler_options=SignalHandlerOptions.NO)
        try:
            node = cls(context=ctx, enable_rosout=False, start_parameter_services=False)
            try:
                for key, value in _committed(name).items():
                    assert node.has_parameter(key), f"{name}: {key} is not declared"
                    got = node.get_parameter(key).value
                    got = list(got) if not isinstance(got, (str, bool, int, float)) else got
                    assert got == value and type(got) is type(value), f"{name}: {key}"
            finally:
                node.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)
            claim.release()
