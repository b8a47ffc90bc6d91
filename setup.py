"""Build of mobman_ros (ament_python). pyproject.toml only configures ruff and pytest.

`pip install .` and `colcon build` both install the share/ files below; `pip install -e .`
(what `make venv` does) installs only the importable package and the console scripts, so
the code and tests read config/ from the source tree.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "mobman_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "bench", "bench.*"]),
    package_data={f"{PACKAGE}.nodes": ["fastdds_profile.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        # glob() returns [] for a missing folder, so the build works before config/ exists.
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/scenarios", glob("config/scenarios/*.yaml")),
        (f"share/{PACKAGE}/msg_docs", glob("msg_docs/*.md")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="mobman_ros maintainers",
    maintainer_email="maintainers@users.noreply.mobmanros.example",
    description="Genetic-based mobile-manipulator motion planning (Chen & Zalzala 1995).",
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "mobman-plan = mobman_ros.cli.plan:main",
            "mobman-paper-table = mobman_ros.cli.paper_table:main",
            "mobman-review = mobman_ros.review.cli:main",
            "planner_node = mobman_ros.nodes.planner_node:main",
            "fake_robot_node = mobman_ros.nodes.fake_robot_node:main",
            "recorder_node = mobman_ros.nodes.recorder_node:main",
        ],
    },
)
