"""ament_python build of the surfclass_ros package (colcon build --packages-select surfclass_ros)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "surfclass_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="surfclass maintainers",
    maintainer_email="surfclass@example.com",
    description="Live surface classification from an IMU and wheel joint states with a surfclass bundle",
    license="MIT",
    entry_points={"console_scripts": [f"surface_node = {PACKAGE}.node:main"]},
)
