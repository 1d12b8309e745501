"""The short-chain shortcuts of describing buckling modes give what the general code gives.

``_new_mode`` skips the frozen dataclass's ``__init__``, ``_quotient`` divides floats as numpy
does, ``_normalised`` skips ``np.errstate`` and ``np.where`` when every norm is positive: each is
checked against the general form, including the unresolved and degenerate cases.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from stiffchain.critical.modes import (
    RESIDUAL_LIMIT,
    BucklingMode,
    _flags_ignored,
    _new_mode,
    _normalised,
    _quotient,
)

FIELDS = ("load", "tip_reaction", "energy_factor", "shape", "half_waves", "index", "postbuckling_slope")


@pytest.mark.parametrize(
    ("load", "residual"),
    [(2.5, 1e-16), (math.nan, 1e-16), (2.5, 10 * RESIDUAL_LIMIT), (2.5, math.nan), (2.5, RESIDUAL_LIMIT)],
)
def test_new_mode_is_the_dataclass(load: float, residual: float) -> None:
    angles = np.array([0.6, 0.8])
    values = (load, angles, 0.1, 2.4, "U", 1, 0, -0.3, residual)
    fast, built = _new_mode(*values), BucklingMode(*values)
    assert type(fast) is BucklingMode
    assert fast.__dict__.keys() == built.__dict__.keys()
    for name in FIELDS:
        assert getattr(fast, name) == getattr(built, name) or math.isnan(getattr(built, name))
    assert fast.joint_angles is angles
    assert (fast.status, fast.message, repr(fast)) == (built.status, built.message, repr(built))
    assert fast.stable == built.stable


@pytest.mark.parametrize("numerator", [3.0, -3.0, 0.0, -0.0, math.inf, math.nan])
@pytest.mark.parametrize("denominator", [2.0, -2.0, 0.0, -0.0])
def test_quotient_divides_as_numpy(numerator: float, denominator: float) -> None:
    with np.errstate(divide="ignore", invalid="ignore"):
        expected = float(np.float64(numerator) / np.float64(denominator))
    got = _quotient(numerator, denominator)
    assert got == expected or (math.isnan(got) and math.isnan(expected))
    assert math.isnan(got) or math.copysign(1.0, got) == math.copysign(1.0, expected)


def test_flags_are_ignored_only_where_a_divisor_can_raise_one() -> None:
    assert isinstance(_flags_ignored([1.0, 0.0]), np.errstate)
    assert isinstance(_flags_ignored([1.0, math.nan]), np.errstate)
    assert isinstance(_flags_ignored([-math.inf, 2.0]), np.errstate)
    assert not isinstance(_flags_ignored([1.0, -2.0, 1e-300]), np.errstate)
    assert isinstance(_flags_ignored([1.0, 1e-310]), np.errstate)  # 1 / 1e-310 overflows
    assert isinstance(_flags_ignored([1e40, 1e-290]), np.errstate)  # eps 1e40 / 1e-290 too


def _normalised_in_general(q: np.ndarray) -> np.ndarray:
    """The rule written plainly: unit columns, the first clearly non-zero entry positive, zeros zero."""
    norms = np.sqrt((q * q).sum(axis=0))
    with np.errstate(divide="ignore", invalid="ignore"):
        unit = q / norms
    first = np.argmax(np.abs(unit) > 1e-8 * np.max(np.abs(unit), axis=0), axis=0)
    sign = np.where(unit[first, np.arange(q.shape[1])] > 0, 1.0, -1.0)
    return np.where(norms > 0, unit * sign, 0.0)


@pytest.mark.parametrize("zero_column", [False, True])
def test_normalised_columns(zero_column: bool) -> None:
    rng = np.random.default_rng(5)
    q = rng.standard_normal((7, 5)) * 10.0 ** rng.uniform(-100, 100, 5)
    q[0, 1] = 1e-12 * np.abs(q[:, 1]).max()  # not "clearly non-zero": row 1 gives the sign
    q[:, 2] = -np.abs(q[:, 2])
    if zero_column:
        q[:, 3] = 0.0
    out = _normalised(q)
    np.testing.assert_allclose(out, _normalised_in_general(q), rtol=1e-15, atol=0)
    assert np.array_equal(out[:, 3] == 0, np.full(7, zero_column))
    np.testing.assert_allclose(np.linalg.norm(out[:, [0, 1, 2, 4]], axis=0), 1.0, rtol=1e-15)
    assert out[1, 1] > 0 and np.all(out[:, 2] > 0)
