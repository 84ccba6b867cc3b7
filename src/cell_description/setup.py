"""ament_python package cell_description: built by colcon on a Jazzy install, installed editable in the venv here."""
from glob import glob

from setuptools import find_packages, setup

package_name = "cell_description"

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
    package_data={package_name: ["**/*.yaml", "**/*.urdf", "**/*.stl"]},
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Disassembly cell team",
    maintainer_email="cell@example.com",
    description="The cell's one description: product format and built-in products, the balloon-hand "
                "catalogue, the cell geometry, the iiwa 14 URDF, and the shared vocabulary (operation "
                "kinds, the 11 directional tests, topic names, QoS profiles).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [],
    },
)
