"""Packages for setuptools: the code, plus config/ shipped as ``sea_hil.configs``.

The rest of the metadata is in pyproject.toml; setuptools' pyproject ``packages.find`` cannot
add a package whose folder lives elsewhere, hence this file.
"""

from setuptools import find_namespace_packages, setup

code = find_namespace_packages(include=["sea_hil*", "drivers*"], exclude=["*__pycache__"])
setup(packages=[*code, "sea_hil.configs"])
