"""ament_python package fixture_planner_node: built by colcon on a Jazzy install, installed editable in the venv here."""
from glob import glob

from setuptools import find_packages, setup

package_name = "fixture_planner_node"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    include_package_data=True,
    package_data={package_name: ["**/*.yaml", "**/*.eds", "**/*.urdf", "**/*.stl", "**/*.json"]},
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Disassembly cell team",
    maintainer_email="cell@example.com",
    description="Shared fixture-layout planner: products, stage surface model, cross-stage physics evaluator, DDPM + mixed-kernel BO search, CLI and the planner node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "fixture-planner = fixture_planner_node.cli:main",
            "planner = fixture_planner_node.entry_points:planner",
        ],
    },
)
