"""ament_python package: `colcon build` / `ros2 run quad_control <node>` on a full ROS install,
`pip install -e .` into a venv here (the Makefile does it)."""

from glob import glob

from setuptools import find_packages, setup

package_name = "quad_control"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/config", glob("config/*.yaml") + glob("config/*.xml")),
        (f"share/{package_name}/config/scenarios", glob("config/scenarios/*.yaml")),
        # per-node ros__parameters files (python -m quad_sitl.nodeparams writes them)
        (f"share/{package_name}/config/nodes", glob("config/nodes/*.yaml")),
        (f"share/{package_name}/config/foxglove", glob("config/foxglove/*.json")),
    ],
    install_requires=["setuptools"],
    # heavy optional run-time parts: `pip install 'quad_control[foxglove]'`
    extras_require={"foxglove": ["foxglove-sdk"],
                    "campaign": ["dask[distributed]", "pyarrow", "pandas"]},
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
        "quad_control.vehicles": [
            "sim = quad_sim_node.node:main",
            "mujoco = quad_sim_node.mujoco_node:main",
        ],
    },
)
