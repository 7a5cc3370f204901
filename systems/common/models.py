"""The one place that knows where the project's models live (``urdf/``).

All models are addressed as ``package://compliant_manipulation/<file>``; the package is
registered from ``urdf/package.xml``. The folder is the Python package ``urdf`` whose model
files are package data, found with ``importlib.resources``, so the same code works from the
source tree, an editable install and a regular ``pip install .``. Nothing here downloads
anything, so the helpers work with ``DRAKE_ALLOW_NETWORK=none``.
"""
from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

PACKAGE_NAME = "compliant_manipulation"
#: The installed ``urdf`` package folder (a real directory: Drake's parser needs file paths).
MODELS_DIR = Path(str(importlib.resources.files("urdf")))


def model_path(filename: str) -> Path:
    """Absolute path of a model file in ``urdf/``; ``FileNotFoundError`` if absent."""
    path = MODELS_DIR / filename
    if not path.is_file():
        available = sorted(p.name for p in MODELS_DIR.iterdir() if p.suffix in (".urdf", ".sdf", ".xml"))
        raise FileNotFoundError(f"model {filename!r} not found in {MODELS_DIR}; available: {available}")
    return path


def require_model_file(name: str, value: object) -> str:
    """``value`` if it names a model file of ``urdf/``; ``ValueError`` naming the parameter
    ``name`` and the available files otherwise (checked where the parameter is set, before a
    plant is built)."""
    if not isinstance(value, str) or not value or Path(value).name != value or not (MODELS_DIR / value).is_file():
        available = sorted(p.name for p in MODELS_DIR.iterdir() if p.suffix in (".urdf", ".sdf"))
        raise ValueError(f"{name} = {value!r} is not a model file of urdf/; available: {available}")
    return value


def make_parser(plant: MultibodyPlant) -> Parser:
    """A ``pydrake.multibody.parsing.Parser`` for ``plant`` that knows the project package.

    Drake's default package map registers the remote package ``drake_models``, and with
    ``DRAKE_ALLOW_NETWORK=none`` (the tests' setting) Drake refuses that registration, so no
    Parser could be made at all. The parser is therefore constructed with ``package_map``
    allowed (registration only; nothing is downloaded), the caller's setting is restored, and
    the remote ``drake_models`` package is removed from the parser's package map: a
    ``package://drake_models`` URL then fails as an unknown package instead of downloading.
    """
    key = "DRAKE_ALLOW_NETWORK"
    saved = os.environ.get(key)
    if saved is not None and "package_map" not in saved.split(":"):
        os.environ[key] = "package_map"
    try:
        parser = Parser(plant)
    finally:
        if saved is not None:
            os.environ[key] = saved
    if parser.package_map().Contains("drake_models"):
        parser.package_map().Remove("drake_models")
    parser.package_map().AddPackageXml(str(MODELS_DIR / "package.xml"))
    return parser


def add_model(plant: MultibodyPlant, filename: str, model_name: str | None = None) -> list[ModelInstanceIndex]:
    """Load ``urdf/<filename>`` into ``plant``; returns the list of model instances."""
    parser = make_parser(plant)
    if model_name is not None:
        parser.SetAutoRenaming(True)
    url = f"package://{PACKAGE_NAME}/{model_path(filename).name}"
    instances = parser.AddModels(url=url)
    if model_name is not None and len(instances) == 1:
        plant.RenameModelInstance(instances[0], model_name)
    return instances
