"""ament_python package cell_twin: built by colcon on a Jazzy install, installed editable in the venv here."""

from setuptools import find_packages, setup

package_name = "cell_twin"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    include_package_data=True,
    package_data={package_name: ["data/*.yaml", "data/scenarios/*.yaml"]},
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Disassembly cell team",
    maintainer_email="cell@example.com",
    description="MuJoCo physics twin of the fixture cell (plain Python library).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "cell_twin = cell_twin.entry_points:cell_twin",
        ],
    },
)
