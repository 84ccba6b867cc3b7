"""ament_python package iiwa_bridge: built by colcon on a Jazzy install, installed editable in the venv here."""
from glob import glob

from setuptools import find_packages, setup

package_name = "iiwa_bridge"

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
    description="KUKA LBR iiwa 14 bridge: Pinocchio kinematics, disassembly motions, tool drivers, safety guard and node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "iiwa_bridge = iiwa_bridge.entry_points:iiwa_bridge",
            "iiwa-virtual-screwdriver = iiwa_bridge.sim.virtual_screwdriver:main",
            "iiwa-virtual-hande = iiwa_bridge.sim.virtual_hande:main",
        ],
    },
)
