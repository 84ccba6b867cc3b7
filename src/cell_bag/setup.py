"""ament_python package cell_bag: built by colcon on a Jazzy install, installed editable in the venv here."""
from setuptools import find_packages, setup

package_name = "cell_bag"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "PyYAML", "mcap", "mcap-ros2-support"],
    zip_safe=False,
    maintainer="Disassembly cell team",
    maintainer_email="cell@example.com",
    description="The cell's bag library, without rclpy: rosbag2-compatible MCAP writer, reader and "
                "recovery, ros2msg definitions, and the one peak extractor of recorded wrench trials.",
    license="Apache-2.0",
)
