"""ament_python package sss_canonical_ros (colcon build, or pip install -e . for development)."""

from glob import glob

from setuptools import find_packages, setup

package_name = "sss_canonical_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "benchmarks", "benchmarks.*"]),
    # PEP 561: the package's own type hints are for its users' type checkers too.
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
    ],
    # ROS itself (rclpy, message packages) comes from the ROS install, never from here.
    install_requires=["setuptools", "numpy", "PyYAML"],
    # Optional pip dependencies, by what they enable (README.md, "In a ROS 2 workspace").
    extras_require={
        "bags": ["rosbags", "mcap", "mcap-ros2-support", "zstandard"],
        "xtf": ["pyxtf"],
        "eval": ["opencv-python-headless", "pillow"],
        "progress": ["tqdm"],
        "plots": ["matplotlib", "pillow"],
        "geo": ["rasterio", "pyproj"],
        "test": ["pytest", "pytest-timeout", "hypothesis"],
        "batch": ["dask", "distributed", "bokeh", "tqdm"],
    },
    zip_safe=False,  # PEP 561: type checkers do not read a zipped egg
    maintainer="sss_canonical_ros maintainers",
    maintainer_email="maintainers@sss-canonical.dev",
    description="Sidescan sonar pings to a canonical representation, live (ROS 2) and offline.",
    license="MIT",
    # The Pythons the ROS 2 Jazzy wheels exist for; the Makefile refuses others.
    python_requires=">=3.10, <3.14",
    classifiers=[
        "Programming Language :: Python :: 3.10",
        "Programming Language :: Python :: 3.11",
        "Programming Language :: Python :: 3.12",
        "Programming Language :: Python :: 3.13",
        "License :: OSI Approved :: MIT License",
    ],
    entry_points={
        "console_scripts": [
            "sss_canonical_node = sss_canonical_ros.ros.node:main",
            "sss-canonical = sss_canonical_ros.commands.main:main",
        ],
    },
)
