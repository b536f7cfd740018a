"""Package layout that pyproject.toml cannot state alone: ``models_xml/`` ships as ``crossval_models``.

The MJCF files stay at the top of the repository (``models_xml/``) and are
installed as the package data of ``crossval_models``, found at run time through
:func:`importlib.resources.files` (``crossval.core.resources``).
"""
from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["analytic", "analytic.*", "crossval", "crossval.*"])
    + ["crossval_models", "crossval_models.variants",     # variants/ named too: no setuptools warning
       "crossval.templates.robot"],                         # the skeleton of `crossval new`
    package_dir={"crossval_models": "models_xml"},
    package_data={"crossval_models": ["*.xml"], "crossval_models.variants": ["*.xml"],
                  "crossval.templates.robot": ["*.tmpl"]},
)
