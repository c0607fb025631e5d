"""ament_python package: scenarios through the real nodes or offline, their analysis, plots
and pictures; the demo and the chapter 6 experiments."""

from setuptools import find_packages, setup

PACKAGE = "saip_experiments"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    # colcon test runs pytest only for a package that names it as a test dependency.
    extras_require={"test": ["pytest"]},
    zip_safe=True,
    maintainer="SAIP developers",
    maintainer_email="saip-dev@example.org",
    description="Scenario runner (DDS and offline), bag analysis, plots, the demo and the "
                "thesis' chapter 6 experiments",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "demo = saip_experiments.demo:main",
            "experiments = saip_experiments.experiments:main",
        ],
    },
)
