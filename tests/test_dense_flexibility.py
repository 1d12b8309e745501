"""The flexibility matrix written entry by entry (``critical_force``'s small-chain path).

:func:`~stiffchain.linalg.flexibility.dense_flexibility` must give the operator's own dense
matrix (:meth:`FlexibilityOperator.dense`, the matvec on the identity) to rounding, on chains
with wide spreads of ``k`` and ``L`` and the passive joint anywhere, and for a roller chain
without a passive joint the operator's non-zero eigenvalues; its critical force must match the
paper's algorithm, an exact count of the eigen-forces on either side of it (rational arithmetic),
and the closed form of a uniform pinned-pinned chain.
"""

from __future__ import annotations

import numpy as np
import pytest

from stiffchain import Chain, critical_force
from stiffchain.critical.modes import DENSE_LIMIT, _eigenvalues
from stiffchain.linalg.flexibility import (
    dense_flexibility,
    folded_roller_flexibility,
    folded_roller_operator,
    operator_of,
    suffix_sums,
)
from test_buckling_trust import exact_count_below


def _random_chain(rng: np.random.Generator, n: int, kind: str) -> tuple[np.ndarray, np.ndarray, str]:
    lengths = 10.0 ** rng.uniform(-3, 3, n)
    k = 10.0 ** rng.uniform(-4, 4, n)
    if kind == "passive":
        k[int(rng.integers(0, n))] = 0.0
    elif kind == "base":
        k[0] = 0.0
    return lengths, k, "free" if kind == "free" else "roller"


@pytest.mark.parametrize("kind", ["free", "base", "passive", "roller"])
def test_matches_the_operators_dense_matrix(kind: str) -> None:
    rng = np.random.default_rng(7)
    worst_entry = worst_force = 0.0
    for _ in range(60):
        n = int(rng.integers(2, 40)) if rng.random() < 0.8 else int(rng.integers(40, DENSE_LIMIT + 1))
        lengths, k, tip = _random_chain(rng, n, kind)
        units = (float(lengths.mean()), float(k.max()))
        reference = operator_of(lengths, k, tip, *units).dense()
        h = dense_flexibility(lengths, k, tip, *units)
        if kind == "roller":  # the constraint eliminated: one coordinate fewer, the zero eigenvalue gone
            assert h.shape == (n - 1, n - 1)
            values, expected = _eigenvalues(h)[::-1], _eigenvalues(reference)[::-1][: n - 1]
            assert np.all(values > 0)
            # every mode's eigenvalue, to the rounding of either matrix (eps times the largest)
            worst_entry = max(worst_entry, float(np.abs(values - expected).max() / expected[0]))
        else:
            assert h.shape == reference.shape
            worst_entry = max(worst_entry, float(np.abs(h - reference).max() / np.abs(reference).max()))
        top, top_reference = _eigenvalues(h)[-1], _eigenvalues(reference)[-1]
        worst_force = max(worst_force, abs(top - top_reference) / top_reference)
    assert worst_entry < 1e-14
    assert worst_force < 1e-14


@pytest.mark.parametrize("n", [2, 3, 7])
def test_joints_either_side_of_an_inner_passive_joint_decouple(n: int) -> None:
    rng = np.random.default_rng(n)
    for p in range(n):
        lengths, k = rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n)
        k[p] = 0.0
        h = dense_flexibility(lengths, k, "roller")
        np.testing.assert_allclose(h, operator_of(lengths, k, "roller").dense(), rtol=0, atol=1e-14 * h.max())
        assert not h[:p, p:].any() and not h[p:, :p].any()
        np.testing.assert_array_equal(h, h.T)


@pytest.mark.parametrize("scale", [1.0, 1e-3, 1e4])
def test_uniform_pinned_chain_against_its_closed_form(scale: float) -> None:
    # P = 2 (k / L) (1 - cos(pi / n)) for n equal links pinned at the base; k -> c k, L -> c L keeps it
    for n in (2, 3, 10, 57):
        chain = Chain(np.full(n, 0.5 * scale), np.r_[0.0, np.full(n - 1, 3.0 * scale)])
        expected = 2.0 * 6.0 * (1.0 - np.cos(np.pi / n))
        assert critical_force(chain) == pytest.approx(expected, rel=1e-13)


def test_critical_force_agrees_with_the_papers_algorithm() -> None:
    rng = np.random.default_rng(3)
    for kind in ("free", "base", "passive", "roller"):
        for n in (2, 5, 12):
            lengths, k, tip = _random_chain(rng, n, kind)
            lengths, k = lengths**0.2, k**0.2  # a spread the non-symmetric solve resolves
            chain = Chain(lengths, k, tip=tip)  # type: ignore[arg-type]
            dense = critical_force(chain, method="dense")
            assert critical_force(chain) == pytest.approx(dense, rel=1e-10)


@pytest.mark.parametrize("base", ["tiny", "huge", "spread"])
def test_elastic_roller_chain_within_4e15_by_an_exact_count(base: str) -> None:
    # no passive joint: one spring dominating the constraint (a tiny or huge base spring) made the
    # closed form through the constraint's unit normal lose 7e-13; scaled copies give the same force
    # (exactly: no eigen-force below P (1 - 4e-15), one at least below P (1 + 4e-15))
    rng = np.random.default_rng({"tiny": 1, "huge": 2, "spread": 3}[base])
    for n in (2, 3, 6, 10, 10, 17):
        lengths, k = 10.0 ** rng.uniform(-3, 3, n), 10.0 ** rng.uniform(-4, 4, n)
        k[0] *= {"tiny": 1e-8, "huge": 1e8, "spread": 1.0}[base]
        chain = Chain(lengths, k)
        force = critical_force(chain)
        assert exact_count_below(chain, force * (1.0 - 4e-15)) == 0
        assert exact_count_below(chain, force * (1.0 + 4e-15)) >= 1
        for scale in (1e-4, 3.0):
            assert critical_force(Chain(scale * lengths, scale * k)) == pytest.approx(force, rel=1e-14)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_folded_operator_is_the_folded_matrix_and_meets_the_constraint(seed: int) -> None:
    """The O(n) folded operator's products are the dense fold's columns (to rounding), blocks and
    vectors alike, and its joint angles meet the tip constraint to rounding of their terms."""
    rng = np.random.default_rng(seed)
    n = 12
    lengths, k = 10.0 ** rng.uniform(-15, 15, n), 10.0 ** rng.uniform(-15, 15, n)
    h, to_joint_angles = folded_roller_flexibility(lengths, k, 3.0, 1e-5)
    op = folded_roller_operator(lengths, k, 3.0, 1e-5)
    identity = np.eye(op.dim)
    block = op.matvec(identity)
    scale = np.abs(h).max()
    assert np.abs(block - h).max() <= 1e-14 * scale
    assert np.abs(op.matvec(identity[:, 3]) - h[:, 3]).max() <= 1e-14 * scale
    y = rng.standard_normal(op.dim)
    q = op.to_joint_angles(y)
    assert np.abs(q - to_joint_angles(y)).max() <= 1e-14 * np.abs(q).max()
    terms = suffix_sums(lengths) * q
    assert abs(terms.sum()) <= 1e-14 * np.abs(terms).max()
