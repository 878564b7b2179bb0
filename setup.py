"""Package layout beside pyproject.toml: the KBTNH tables of `tables/` ship as the package
`wheelrail_jax._tables` (package data), found by `wheelrail_jax.tables_location`."""

from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["wheelrail_jax*"]) + ["wheelrail_jax._tables"],
    package_dir={"wheelrail_jax._tables": "tables"},
)
