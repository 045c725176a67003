"""Bad input a user can give the stack, each answered by one line naming the problem and what
would be accepted, and a non-zero exit (never a traceback): unknown or mistyped parameter names
on every node, an empty or missing scenario file, a duration that is not > 0."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from quad_sitl import cli

NODES = {"quad_sim_node": "quad_sim_node.node",
         "trajectory_node": "quad_control.nodes.trajectory_node",
         "asmc_position_node": "quad_control.nodes.asmc_position_node",
         "adrc_attitude_node": "quad_control.nodes.adrc_attitude_node"}


@pytest.mark.parametrize("node", sorted(NODES))
def test_an_unknown_parameter_name_stops_the_node_with_one_line(node, ros_domain):
    """rclpy drops an override nobody declared without a word: ``rate:=50`` for ``rate_hz``
    would fly the default. Every node refuses it, names it and the nearest declared name."""
    env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain)}
    r = subprocess.run([sys.executable, "-m", NODES[node], "--ros-args", "-p", "rate:=50.0",
                        "-p", "mode:=lockstep"], env=env, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = [x for x in r.stderr.splitlines() if "error" in x]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith(f"{node}: error: unknown parameter 'rate'"), lines[0]
    assert f"config/nodes/{node}.yaml" in lines[0]
    if node != "quad_sim_node":  # the vehicle has no rate_hz
        assert "did you mean 'rate_hz'?" in lines[0], lines[0]


def test_a_declared_parameter_is_not_refused(ros_domain):
    """The check is not a blanket refusal: the declared ``rate_hz`` and ``use_sim_time`` (rclpy's
    own) start the node (it then waits for its inputs; ended by SIGINT with exit 0)."""
    import signal
    import time

    env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain)}
    p = subprocess.Popen([sys.executable, "-m", NODES["trajectory_node"], "--ros-args",
                          "-p", "rate_hz:=50.0", "-p", "use_sim_time:=true"], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(3.0)  # not a synchronisation: the node must still be running after it
        assert p.poll() is None, p.communicate()
    finally:
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
    assert p.returncode == 0 and "Traceback" not in err and "FATAL" not in err, err


@pytest.mark.parametrize("argv,expected", [
    (["sim", "{empty}"], "expected a mapping at the top level"),
    (["run", "{empty}"], "expected a mapping at the top level"),
    (["sim", "{missing}"], "cannot read (No such file or directory)"),
    (["run", "{missing}"], "cannot read (No such file or directory)"),
    (["sim", "paper", "--duration", "0"], "a duration must be a finite number > 0"),
    (["run", "paper", "--duration", "-1"], "a duration must be a finite number > 0"),
    (["run", "paper", "--duration", "nan"], "a duration must be a finite number > 0"),
    (["sim", "paper", "--duration", "ten"], "'ten' is not a number of seconds"),
])
def test_bad_scenario_files_and_durations_are_one_line(tmp_path, capsys, argv, expected):
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    argv = [a.format(empty=empty, missing=tmp_path / "nope.yaml") for a in argv]
    try:
        code = cli.main(argv)  # a bad file: returned
    except SystemExit as exc:  # a bad flag: argparse's exit
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    errors = [x for x in err.splitlines() if "error" in x]
    assert len(errors) == 1 and expected in errors[0], err
    assert "Traceback" not in err


def test_the_launcher_gives_a_vehicle_only_the_parameters_the_contract_names():
    """A vehicle may tolerate what the launcher passes (contract.LAUNCHER_VEHICLE_PARAMETERS,
    the bridge template's TOLERATED_PARAMETERS); the launcher must not pass anything else."""
    from quad_common.ros import contract
    from quad_sitl import scenario
    from quad_sitl.launch import specs

    sc = scenario.load("paper")
    for mode in contract.MODES:
        vehicle = specs.node_specs(sc, scenario.resolve("paper"), mode)[0]
        assert set(vehicle.params) <= set(contract.LAUNCHER_VEHICLE_PARAMETERS), mode
