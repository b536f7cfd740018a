"""What the butterfly's test files share: the bundled model, a reference outline, the seed, the
scenarios and the parameters fixture (``SYSTEM.load`` of the bundled file)."""
from __future__ import annotations

import numpy as np
import pytest

from analytic.butterfly.geometry import Outline
from crossval.systems.butterfly import SYSTEM

XML = SYSTEM.model_paths()[0]
RHO = float(np.sqrt(0.01655**2 - 0.0125**2))
OUT = Outline(0.1095, 0.0405, RHO)
RNG_SEED = 20240604
SCENARIOS = ("pulse", "pd_turn", "contact_loss")


@pytest.fixture(scope="module")
def params():
    """The bundled model's parameters, as ``SYSTEM.load`` reads them."""
    return SYSTEM.load(XML)
