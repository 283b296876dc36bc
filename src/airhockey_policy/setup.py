from glob import glob

from setuptools import find_packages, setup

PACKAGE = "airhockey_policy"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={
        PACKAGE: [
            "models/*.xml",
            "config/*.yaml",
            "checkpoints/*/agent.json",  # shipped policies (agent/registry.py)
            "checkpoints/*/agent.pt",
        ]
    },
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
        "DreamerV3 agents, the multi-strategy ensemble, the scripted baseline and the policy node."
    ),
    license="MIT",
    entry_points={"console_scripts": ["policy_node = airhockey_policy.node:main"]},
)
