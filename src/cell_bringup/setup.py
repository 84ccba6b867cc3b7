"""ament_python package cell_bringup: built by colcon on a Jazzy install, installed editable in the venv here."""
from glob import glob

from setuptools import find_packages, setup

package_name = "cell_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Disassembly cell team",
    maintainer_email="cell@example.com",
    description="Bringup, stage sequencer, cell-ctl and the end-to-end demo of the disassembly cell.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "cell-ctl = cell_bringup.cell_ctl:main",
            "cell_sequencer = cell_bringup.entry_points:cell_sequencer",
            "cell-bringup = cell_bringup.bringup:main",
            "cell-demo = cell_bringup.demo:main",
        ],
    },
)
