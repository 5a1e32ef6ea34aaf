"""Small helpers for the tests."""

import numpy as np


def observed_orders(sizes, errors):
    """log(e_i / e_{i+1}) / log(h_i / h_{i+1}) for consecutive refinements."""
    sizes, errors = np.asarray(sizes, float), np.asarray(errors, float)
    return np.log(errors[:-1] / errors[1:]) / np.log(sizes[:-1] / sizes[1:])
