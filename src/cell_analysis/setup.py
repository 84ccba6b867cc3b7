"""ament_python package cell_analysis: built by colcon on a Jazzy install, installed editable in the venv here."""
from glob import glob

from setuptools import find_packages, setup

package_name = "cell_analysis"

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
    install_requires=["setuptools", "numpy", "PyYAML", "matplotlib", "mcap", "mcap-ros2-support"],
    zip_safe=False,
    maintainer="Disassembly cell team",
    maintainer_email="cell@example.com",
    description="Empirical stability-margin analysis: recorded bags or typed-in peaks to the paper's tables and figures (cell-margins).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "cell-margins = cell_analysis.cli:main",
            "cell-identify = cell_analysis.identify_cli:main",
        ],
    },
)
