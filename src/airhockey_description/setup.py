from glob import glob

from setuptools import find_packages, setup

PACKAGE = "airhockey_description"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["models/*.xml", "config/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="airhockey maintainers",
    maintainer_email="maintainers@airhockey.dev",
    description=(
        "Single source of truth: table geometry, limits table, frames, the per-strategy "
        "workspaces, the exchange types and the MJCF robot/table description shared by MuJoCo "
        "and the Pinocchio kinematics."
    ),
    license="MIT",
    entry_points={"console_scripts": []},
)
