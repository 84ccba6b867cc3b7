"""ament_python package ft_sensor_node: built by colcon on a Jazzy install, installed editable in the venv here."""
from glob import glob

from setuptools import find_packages, setup

package_name = "ft_sensor_node"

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
    description="DynPick 6-axis force/torque sensor driver, pty emulator and node publishing WrenchStamped.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "ft_sensor = ft_sensor_node.entry_points:ft_sensor",
            "dynpick-emulator = ft_sensor_node.sim.emulator_cli:main",
        ],
    },
)
