"""ament_python package: `colcon build` / `ros2 run quad_control <node>` on a full ROS install,
`pip install -e .` into a venv here (the Makefile does it), or `pip install .` / a wheel anywhere
(runtime dependencies from requirements.txt; `pip install 'quad_control[mujoco]'` adds MuJoCo)."""

import re
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

package_name = "quad_control"


HERE = Path(__file__).resolve().parent


def requirements(path=HERE / "requirements.txt"):
    """(install_requires, extras_require) from requirements.txt, the one list: a line tagged
    ``# extra: NAME`` goes to that extra, every other requirement is a runtime dependency."""
    required, extras = [], {}
    for line in path.read_text().splitlines():
        req, _, comment = line.partition("#")
        req = req.strip()
        if not req or req.startswith("-"):
            continue
        tag = re.search(r"extra:\s*([A-Za-z0-9_.-]+)", comment)
        if tag:
            extras.setdefault(tag.group(1), []).append(req)
        else:
            required.append(req)
    return required, extras


install_requires, extras_require = requirements()

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        # config/ (vehicle.yaml, scenarios): found by quad_common.scenario_file.config_dir() in
        # <prefix>/share/quad_control/config when installed from a wheel or with colcon
        (f"share/{package_name}/config", glob("config/*.yaml") + glob("config/*.xml")),
        (f"share/{package_name}/config/scenarios", glob("config/scenarios/*.yaml")),
        # per-node ros__parameters files (python -m quad_sitl.nodeparams writes them)
        (f"share/{package_name}/config/nodes", glob("config/nodes/*.yaml")),
        (f"share/{package_name}/config/foxglove", glob("config/foxglove/*.json")),
    ],
    install_requires=install_requires,
    extras_require=extras_require,
    python_requires=">=3.11",
    zip_safe=True,
    maintainer="quad_control developers",
    maintainer_email="dev@quad-control.local",
    description="ASMC-ADRC quadrotor SITL stack with payload changes and disturbances",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "quad-sitl = quad_sitl.cli:main",
            "quad_sim_node = quad_sim_node.node:main",
            "mujoco_sim_node = quad_sim_node.mujoco_node:main",
            "trajectory_node = quad_control.nodes.trajectory_node:main",
            "asmc_position_node = quad_control.nodes.asmc_position_node:main",
            "adrc_attitude_node = quad_control.nodes.adrc_attitude_node:main",
        ],
        # vehicles for `quad-sitl run --vehicle NAME` (quad_sitl/launch/vehicles.py); a bridge
        # package registers its own in this group
        # the pytest plugin (launch_graph, launch_graph_module, ros_domain, vehicle_check
        # fixtures; docs/testing.md): installing the package makes them available
        "pytest11": ["quad_control = quad_sitl.pytest_plugin"],
        "quad_control.vehicles": [
            "sim = quad_sim_node.node:main",
            "mujoco = quad_sim_node.mujoco_node:main",
        ],
    },
)
