"""ament_python package balloon_hand_io: built by colcon on a Jazzy install, installed editable in the venv here."""
from glob import glob

from setuptools import find_packages, setup

package_name = "balloon_hand_io"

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
    description="Balloon-hand I/O: CANopen height modules (CiA 402) and vacuum I/O (CiA 401 style), simulator, watchdog and node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "balloon_hand_io = balloon_hand_io.entry_points:balloon_hand_io",
            "balloon-hand-sim = balloon_hand_io.sim.sim_cli:main",
        ],
    },
)
