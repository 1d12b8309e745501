"""Hencky chains under dead loads converge at O(1/n^2) to the elastica (issue 9, item 8).

The continuum references (``continuum.py`` beside this file) are checked first, each by two
independent derivations; then uniform chains of ``n`` links ``a = l / n`` with joint
stiffness ``k = EI / a`` and a base spring ``2 EI / a`` (the clamp as half a link: the
chain's link angles are then the midpoint values of ``theta(s)``) are loaded with the core
(:class:`Potential` and :func:`newton`) and compared with the continuum at ``n = 10 ... 80``:
the observed order from successive halvings of ``a`` is 2.  With a base spring ``EI / a``
the order drops to 1.

Chain link ``j`` (1-based) spans ``s in [(j - 1) a, j a]``; the tip position of the chain
is the midpoint rule of ``int e(theta) ds``, and its last link's angle stands for the
continuum's tip angle (a tip moment makes that a first-order quantity: ``theta' != 0``
there, so for the tip moment only the position is compared with the arc).
"""

from __future__ import annotations

import numpy as np
import pytest

import continuum

# --- 1. the continuum references, each two ways ------------------------------------------

AGREE = 1e-9  # two derivations of one reference agree to this (they reach ~1e-13)


@pytest.mark.parametrize("ratio", [1.02, 1.2, 2.0])
def test_axial_load_elliptic_matches_collocation_and_shooting(ratio: float) -> None:
    load = ratio * continuum.axial_critical_load()
    elliptic = continuum.axial_tip_load(load)
    bvp = continuum.elastica_bvp(force=(-load, 0.0), guess_tip_angle=1.5)
    shooting = continuum.elastica_shooting(force=(-load, 0.0), tip_angle_bracket=(0.05, 3.1))
    np.testing.assert_allclose(bvp.as_array(), elliptic.as_array(), rtol=0, atol=AGREE)
    np.testing.assert_allclose(shooting.as_array(), elliptic.as_array(), rtol=0, atol=AGREE)


def test_axial_load_near_buckling_follows_the_koiter_expansion() -> None:
    # P / P_cr = 1 + alpha^2 / 8 + O(alpha^4): the branch leaves the critical load as it must
    for ratio in (1.0001, 1.001):
        alpha = continuum.axial_tip_load(ratio * continuum.axial_critical_load()).angle
        assert alpha**2 / 8 == pytest.approx(ratio - 1.0, rel=2 * (ratio - 1.0))


def test_axial_load_below_buckling_is_refused() -> None:
    with pytest.raises(ValueError, match="not past the critical load"):
        continuum.axial_tip_load(0.99 * continuum.axial_critical_load())


@pytest.mark.parametrize("load", [0.01, 1.0, 3.0, 10.0])
def test_transverse_load_elliptic_matches_collocation_and_shooting(load: float) -> None:
    elliptic = continuum.transverse_tip_load(load)
    bvp = continuum.elastica_bvp(force=(0.0, load), guess_tip_angle=1.0)
    shooting = continuum.elastica_shooting(force=(0.0, load), tip_angle_bracket=(1e-3, 1.57))
    np.testing.assert_allclose(bvp.as_array(), elliptic.as_array(), rtol=0, atol=AGREE)
    np.testing.assert_allclose(shooting.as_array(), elliptic.as_array(), rtol=0, atol=AGREE)


def test_transverse_load_small_has_the_linear_beam_deflection() -> None:
    # y = W l^3 / (3 EI), tip angle W l^2 / (2 EI) to first order in W
    load = 1e-4
    tip = continuum.transverse_tip_load(load)
    assert tip.y == pytest.approx(load / 3.0, rel=1e-6)
    assert tip.angle == pytest.approx(load / 2.0, rel=1e-6)


@pytest.mark.parametrize("moment", [0.5, 2.0, 6.0])
def test_tip_moment_arc_matches_collocation_and_shooting(moment: float) -> None:
    arc = continuum.tip_moment(moment)
    bvp = continuum.elastica_bvp(moment=moment, guess_tip_angle=0.0)
    shooting = continuum.elastica_shooting(moment=moment, tip_angle_bracket=(moment - 1.0, moment + 1.0))
    np.testing.assert_allclose(bvp.as_array(), arc.as_array(), rtol=0, atol=AGREE)
    np.testing.assert_allclose(shooting.as_array(), arc.as_array(), rtol=0, atol=AGREE)


def test_heavy_column_critical_bessel_matches_collocation() -> None:
    assert continuum.HEAVY_COLUMN_CRITICAL == pytest.approx(7.8373, abs=1e-4)  # the textbook figure
    assert continuum.heavy_column_critical_bvp() == pytest.approx(continuum.HEAVY_COLUMN_CRITICAL, abs=AGREE)


def test_heavy_column_past_buckling_collocation_matches_shooting() -> None:
    weight = (-1.2 * continuum.HEAVY_COLUMN_CRITICAL, 0.0)
    bvp = continuum.elastica_bvp(weight=weight, guess_tip_angle=1.0)
    shooting = continuum.elastica_shooting(weight=weight, tip_angle_bracket=(0.3, 2.0))
    np.testing.assert_allclose(bvp.as_array(), shooting.as_array(), rtol=0, atol=AGREE)
    assert bvp.angle > 1.0  # well past buckling, not the straight column


def test_references_scale_with_length_and_bending_stiffness() -> None:
    # dimensionless groups P l^2 / EI, M l / EI, q l^3 / EI; lengths scale with l
    length, stiffness = 0.6, 2.0
    unit = continuum.transverse_tip_load(3.0)
    si = continuum.transverse_tip_load(3.0 * stiffness / length**2, length, stiffness)
    np.testing.assert_allclose([si.x / length, si.y / length, si.angle], unit.as_array(), rtol=0, atol=1e-12)
    q_si = continuum.heavy_column_critical(length, stiffness)
    assert q_si * length**3 / stiffness == pytest.approx(continuum.HEAVY_COLUMN_CRITICAL, rel=1e-14)
    assert continuum.heavy_column_critical_bvp(length, stiffness) == pytest.approx(q_si, rel=1e-9)
