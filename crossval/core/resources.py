"""Where the bundled MJCF files are: ``models_xml/`` of a checkout, or the installed package data."""
from __future__ import annotations

from pathlib import Path

_CHECKOUT = Path(__file__).resolve().parents[2] / "models_xml"


def models_dir() -> Path:
    """The folder of the bundled models (``models_xml/`` in a checkout or the installed wheel)."""
    if _CHECKOUT.is_dir():
        return _CHECKOUT
    from importlib.resources import files
    return Path(str(files("crossval_models")))


def model_path(name: str) -> Path:
    """The bundled MJCF file ``name`` (e.g. ``"shell_pendulum.xml"`` or ``"variants/x.xml"``)."""
    return models_dir() / name


def display_path(path: str | Path) -> str:
    """A path as shown in reports: relative to the models folder's parent when inside it, else
    to the working folder when inside it, else the file's name with its folder's (a report
    never shows a machine's absolute path)."""
    p = Path(path).resolve()
    for base in (models_dir().parent, Path.cwd().resolve()):
        try:
            return str(p.relative_to(base))
        except ValueError:
            pass
    return str(Path(p.parent.name) / p.name)
