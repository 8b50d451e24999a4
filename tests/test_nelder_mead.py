"""The list Nelder-Mead of mu's lower-bound search against scipy's, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize

from biped_zmp.design.nelder_mead import nelder_mead


def _rosenbrock(x):
    return sum(100.0 * (b - a * a) ** 2 + (1.0 - a) ** 2 for a, b in zip(x[:-1], x[1:]))


def _wavy(x):
    # many local minima, like the reach's sin/exp parametrisation
    return -abs(sum(math.sin(3.0 * v + k) for k, v in enumerate(x))) + 0.01 * sum(v * v for v in x)


def _first_only(x):
    # flat in every coordinate but the first: the simplex's values tie
    return (x[0] - 0.3) ** 2


def _rounded(x):
    # piecewise constant: ties everywhere
    return float(round(4.0 * (x[0] ** 2 + x[-1] ** 2)))


def _holes(x):
    # nan and -inf in parts of the space (a singular solve)
    if x[0] > 1.0:
        return math.nan
    if x[0] < -2.0:
        return -math.inf
    return _wavy(x)


@pytest.mark.parametrize("func", [_rosenbrock, _wavy, _first_only, _rounded, _holes])
@pytest.mark.parametrize("n", [1, 3, 9])
def test_same_iterates_as_scipy(func, n):
    rng = np.random.default_rng(n)
    for trial in range(6):
        x0 = rng.uniform(-3.0, 3.0, n)
        if trial == 0:
            x0[0] = 0.0  # scipy's zero-coordinate step
        ref = scipy.optimize.minimize(
            lambda t: func(list(t)),
            x0,
            method="Nelder-Mead",
            options={"maxiter": 40 * n, "xatol": 1e-5, "fatol": 1e-7},
        )
        x, fun = nelder_mead(func, x0, maxiter=40 * n, xatol=1e-5, fatol=1e-7)
        assert np.array_equal(x, ref.x)
        assert fun == ref.fun or (math.isnan(fun) and math.isnan(ref.fun))
