from glob import glob

from setuptools import find_packages, setup

PACKAGE = "airhockey_ik"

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
    description="Inverse-Jacobian IK, command guard, the guarded arm and the IK node.",
    license="MIT",
    entry_points={"console_scripts": ["ik_node = airhockey_ik.node:main"]},
)
