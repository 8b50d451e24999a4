"""Roots compared as roots: each expected root matched one to one with an actual root by
distance, so a conjugate pair is matched as a pair whatever order roundoff puts it in
(sorting by real part, then imaginary part, swaps the two when their real parts differ in the
last bits, which depends on the CPU)."""

import numpy as np
from scipy.optimize import linear_sum_assignment


def assert_same_roots(actual, expected, atol):
    """Every expected root has its own actual root within ``atol``."""
    actual, expected = (
        np.ravel(np.asarray(actual, complex)),
        np.ravel(np.asarray(expected, complex)),
    )
    assert actual.shape == expected.shape, (actual, expected)
    cost = np.abs(actual[:, None] - expected[None, :])
    rows, cols = linear_sum_assignment(cost)
    assert np.max(cost[rows, cols]) <= atol, (actual[rows], expected[cols])
