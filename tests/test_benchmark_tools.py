"""Helpers of the benchmark scripts that turn measurements into the reported numbers."""

import os
import sys

import numpy as np
import pytest

from helpers import REPO

sys.path.insert(0, os.path.join(REPO, "benchmarks"))
from mms_convergence import two_term_misfits  # noqa: E402

pytestmark = pytest.mark.fast  # the whole module is in the quick selection (pytest -m fast)

LEVELS = [6, 9, 12, 16]
H = 1.0 / np.array(LEVELS, float)
TOLERANCE = 1e3 * np.finfo(float).eps


@pytest.mark.parametrize("correction", [-2.0, 0.0, 3.0])
def test_design_order_with_a_higher_correction_fits_exactly(correction):
    """e = h^2 (1 + c h): its observed orders drift up (c < 0) or down (c > 0) towards 2;
    the design-order model fits it to round-off, the lower-order one does not."""
    misfits = two_term_misfits(LEVELS, list(H ** 2 * (1 + correction * H)), 2)
    assert misfits["design"] < TOLERANCE
    assert correction == 0.0 or misfits["lower"] > 100 * TOLERANCE


def test_a_lower_order_term_is_told_apart():
    """e = h^2 + 0.05 h (observed orders 1.7, 1.7, 1.6, falling towards 1): only the model
    with the lower-order term fits."""
    misfits = two_term_misfits(LEVELS, list(H ** 2 + 0.05 * H), 2)
    assert misfits["lower"] < TOLERANCE
    assert misfits["design"] > 0.01
