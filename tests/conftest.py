"""Shared fixtures: model paths, figure cleanup, and XML variants written to tmp_path."""
from __future__ import annotations

from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models_xml"


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt
    plt.close("all")


@pytest.fixture
def variant(tmp_path):
    """``variant(base, (old, new), ...)`` writes a copy of ``base`` with text replaced."""

    def make(base: Path, *edits: tuple[str, str], name: str = "variant.xml") -> Path:
        text = Path(base).read_text()
        for old, new in edits:
            if old not in text:
                raise AssertionError(f"{old!r} not in {base}")
            text = text.replace(old, new, 1)
        out = tmp_path / name
        out.write_text(text)
        return out

    return make
