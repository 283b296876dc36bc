from glob import glob

from setuptools import find_packages, setup

PACKAGE = "airhockey_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="airhockey maintainers",
    maintainer_email="maintainers@airhockey.dev",
    description="Shared topic names and QoS profiles, launch profiles and the launcher.",
    license="MIT",
    entry_points={"console_scripts": ["airhockey_launch = airhockey_bringup.launcher:main"]},
)
