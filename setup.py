"""ament_python package grasp_nodes: installs the grasp_nodes and sim_bridge Python packages."""

import runpy
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "grasp_nodes"

# console-script name -> (entry point, summary); the same table `grasp nodes` prints
NODES = {name: entry for name, (entry, _) in
         runpy.run_path("grasp_nodes/node_catalog.py")["NODE_EXECUTABLES"].items()}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["grasp_nodes", "grasp_nodes.*", "sim_bridge", "sim_bridge.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")),
        (f"share/{PACKAGE}/config/hands", glob("config/hands/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="grasp_nodes developers",
    maintainer_email="dev@grasp-nodes.invalid",
    description="Sensing and control for robust grasping with simple compliant hands.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [f"{name} = {target}" for name, target in NODES.items()]
        + ["grasp = grasp_nodes.cli.main:main"],
    },
)
