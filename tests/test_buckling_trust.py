"""Status 0 is a promise: every force a buckling result calls resolved is checked exactly.

The reference is exact rational arithmetic, independent of both methods: by Sylvester's
law of inertia the number of negative pivots of ``K - P G`` (``G = C^T M C``, reduced to
the roller's constraint space) counts the eigen-forces below ``P``.  A force ``P_i``
claimed to a relative accuracy ``delta`` must therefore have at most ``i - 1`` eigen-forces
below ``P_i (1 - delta)`` and at least ``i`` below ``P_i (1 + delta)``.
"""

from __future__ import annotations

import warnings
from decimal import Decimal, localcontext
from fractions import Fraction

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain import Chain, buckling, critical_force
from stiffchain.critical.modes import RESIDUAL_LIMIT
from stiffchain.model.chain import TipCondition

CLAIM = RESIDUAL_LIMIT  # a resolved mode must be within its error bound of the truth


def exact_count_below(chain: Chain, force: float) -> int:
    """Eigen-forces of ``chain`` below ``force``, in exact rational arithmetic."""
    lengths = [Fraction(v) for v in chain.link_lengths.tolist()]
    k = [Fraction(v) for v in chain.joint_stiffness.tolist()]
    n = len(lengths)
    s0 = [sum(lengths[i:], Fraction(0)) for i in range(n)]
    p = Fraction(force)
    a = [[(k[i] if i == j else 0) - p * s0[max(i, j)] for j in range(n)] for i in range(n)]
    if chain.tip == "roller":  # q_n = -sum_i s0_i q_i / s0_n: reduce to the constraint's null space
        basis = [[Fraction(int(i == j)) for j in range(n - 1)] for i in range(n - 1)]
        basis.append([-s0[j] / s0[n - 1] for j in range(n - 1)])
        an = [
            [sum((a[i][r] * basis[r][j] for r in range(n)), Fraction(0)) for j in range(n - 1)]
            for i in range(n)
        ]
        a = [
            [sum((basis[r][i] * an[r][j] for r in range(n)), Fraction(0)) for j in range(n - 1)]
            for i in range(n - 1)
        ]
    negative = 0
    for i in range(len(a)):  # LDL^T without pivoting: the signs of the pivots give the inertia
        pivot = a[i][i]
        assert pivot != 0, "the probe hit an eigen-force exactly"
        negative += pivot < 0
        for r in range(i + 1, len(a)):
            factor = a[r][i] / pivot
            if factor:
                for c in range(i + 1, len(a)):
                    a[r][c] -= factor * a[i][c]
    return negative


def assert_kept_promise(chain: Chain, method: str) -> tuple[int, int]:
    """Check every resolved mode exactly; return (modes resolved, modes flagged)."""
    result = buckling(chain, method=method)  # type: ignore[arg-type]
    flagged = [i for i, m in enumerate(result.modes) if not m.residual <= RESIDUAL_LIMIT]
    if result.status == 0:
        assert not flagged
        assert np.all(np.isfinite(result.forces)) and np.all(result.forces > 0), result
    else:
        assert flagged, result.message
        named = ", ".join(str(i + 1) for i in flagged)
        assert f"{named} of {len(result.modes)} not resolved" in result.message
    for i, mode in enumerate(result.modes):
        if i in flagged:
            continue
        assert np.isfinite(mode.load) and mode.load > 0
        below = exact_count_below(chain, mode.load * (1 - CLAIM))
        above = exact_count_below(chain, mode.load * (1 + CLAIM))
        assert below <= i < above, (chain, method, i, mode.load, mode.residual, below, above)
    return len(result.modes) - len(flagged), len(flagged)


F3_CHAINS = [
    Chain([1, 1], [1e8, 1e-8], tip="free"),
    Chain([1, 1, 1], [1e8, 1e-8, 1e8], tip="free"),
    Chain([1, 1, 1], [1e8, 1e-8, 1e-8], tip="free"),
    Chain([1, 1, 1, 1], [1e-8, 1e-8, 1e8, 1e-8]),
    Chain([1e-6, 1e3], [1e-8, 1e8], tip="free"),  # F7: structured mode 2 off by 1.65e-8 at status 0
    Chain(
        [
            0.31355072269287526,
            836.5039455585472,
            0.01444591255135411,
            3.509677561422211e-05,
            3.1999263738293455e-06,
        ],
        [2.0911503758931068e-05, 0.056262571661276926, 155.58055216431993, 97503918.43929206, 0.0],
    ),
    Chain([1.0, 1e-6, 1e-6, 1.0], [1e-3, 1e3, 1e3, 1e-3]),
]


@pytest.mark.parametrize("method", ["dense", "structured"])
@pytest.mark.parametrize("chain", F3_CHAINS, ids=lambda c: f"n{c.n}-{c.tip}")
def test_reported_chains_keep_the_promise(chain: Chain, method: str) -> None:
    assert_kept_promise(chain, method)


def test_dense_never_returns_minus_inf_or_negative_forces() -> None:
    result = buckling(F3_CHAINS[0], method="dense")
    assert result.status == 1 and "mode 2 of 2 not resolved" in result.message
    assert np.isnan(result.forces[1]) and result.forces[0] == pytest.approx(1e-8, rel=1e-12)
    unresolved = result.modes[1]
    assert not unresolved.stable and unresolved.index == -1 and unresolved.shape == "unresolved"
    assert "dense" not in buckling(F3_CHAINS[2]).message  # structured flags; no advice to use dense


def random_extreme_chain(rng: np.random.Generator) -> Chain:
    n = int(rng.integers(2, 6))
    tip: TipCondition = "free" if rng.random() < 0.4 else "roller"
    lengths = 10.0 ** rng.uniform(-6, 3, n)
    k = 10.0 ** rng.uniform(-8, 8, n)
    if tip == "roller" and rng.random() < 0.3:
        k[int(rng.integers(n))] = 0.0
    return Chain(lengths, k, tip=tip)


def campaign(count: int, seed: int) -> dict[str, list[int]]:
    rng = np.random.default_rng(seed)
    totals = {"dense": [0, 0], "structured": [0, 0]}
    for _ in range(count):
        chain = random_extreme_chain(rng)
        for method, total in totals.items():
            resolved, flagged = assert_kept_promise(chain, method)
            total[0] += resolved
            total[1] += flagged
    return totals


def test_random_extreme_chains_keep_the_promise() -> None:
    """k over 16 decades and L over 9 (the fuzzers' ranges): no resolved mode is wrong."""
    totals = campaign(300, seed=7)
    # most modes are still resolved (seed 7: 596 and 498 of 867): the checks flag only what
    # the rounding floor of double precision hides
    assert totals["structured"][0] > 2 * totals["structured"][1]
    assert totals["dense"][0] > totals["dense"][1]


@pytest.mark.parametrize("decades", [24, 30, 36])
def test_roller_chains_with_an_elastic_base_over_many_decades_keep_the_promise(decades: int) -> None:
    """No passive joint, k and L each over ``decades``: the modes' constraint solved, not projected
    (the projection's modes were off by up to 100 % with a bound of 2e-16, status 0)."""
    rng = np.random.default_rng(decades)
    for _ in range(40):
        n = int(rng.integers(2, 7))
        half = decades / 2
        chain = Chain(10.0 ** rng.uniform(-half, half, n), 10.0 ** rng.uniform(-half, half, n))
        assert_kept_promise(chain, "structured")


@pytest.mark.slow
def test_random_extreme_chains_keep_the_promise_long() -> None:
    campaign(5000, seed=11)


def test_dense_agrees_with_structured_on_moderate_random_chains() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(2, 9))
        chain = Chain(
            rng.uniform(0.1, 1.0, n),
            rng.uniform(0.04, 1.0, n),
            tip="free" if rng.random() < 0.4 else "roller",
        )
        dense, structured = buckling(chain, method="dense"), buckling(chain)
        assert dense.status == structured.status == 0
        assert_allclose(dense.forces, structured.forces, rtol=1e-10)
        for d, s in zip(dense.modes, structured.modes, strict=True):
            assert d.shape == s.shape and d.index == s.index


def test_dense_cli_reports_unresolved_modes_without_a_traceback(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from stiffchain.cli import main

    chain = F3_CHAINS[5]
    argv = [
        "critical",
        "--lengths",
        *map(repr, chain.link_lengths.tolist()),
        "--stiffness",
        *map(repr, chain.joint_stiffness.tolist()),
        "--method",
        "dense",
    ]
    assert main(argv) == 1
    out, err = capsys.readouterr()
    assert "not resolved" in out and out.count("unresolved") >= 3 and "Traceback" not in err
    assert main([*argv, "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == 1 and "not resolved" in data["message"]
    assert data["modes"][3]["force"] is None  # the -inf of old is no force at all


def bordered_count_below(chain: Chain, force: float, digits: int = 160) -> int:
    """Eigen-forces of a roller ``chain`` below ``force`` in O(n), to ``digits`` decimal digits.

    In link angles ``theta = C q`` the problem is ``(D^T K D - P M) theta`` (tridiagonal, ``D =
    C^{-1}``) on the tip constraint ``L . theta = 0``; bordered by that row its inertia has one
    negative pivot more than the constrained problem's (Sylvester), and eliminating the
    tridiagonal part first leaves the border's fill in its own row.
    """
    with localcontext() as context:
        context.prec = digits
        lengths = [Decimal(v) for v in chain.link_lengths.tolist()]
        k = [Decimal(v) for v in chain.joint_stiffness.tolist()] + [Decimal(0)]
        p = Decimal(force)
        border = list(lengths)
        corner, negative = Decimal(0), 0
        pivot = k[0] + k[1] - p * lengths[0]
        for i in range(len(lengths)):
            assert pivot != 0, "the probe hit an eigen-force"
            negative += pivot < 0
            corner -= border[i] * border[i] / pivot
            if i + 1 < len(lengths):  # the off-diagonal entry is -k[i + 1]
                border[i + 1] += k[i + 1] * border[i] / pivot
                pivot = k[i + 1] + k[i + 2] - p * lengths[i + 1] - k[i + 1] * k[i + 1] / pivot
        assert corner != 0, "the probe hit an eigen-force"
        return negative + (corner < 0) - 1


def test_bordered_count_agrees_with_the_exact_count() -> None:
    rng = np.random.default_rng(5)
    for _ in range(30):
        n = int(rng.integers(2, 6))
        chain = Chain(10.0 ** rng.uniform(-6, 6, n), 10.0 ** rng.uniform(-8, 8, n))
        for force in buckling(chain, method="dense").forces[:3]:
            for probe in (force * (1 - 1e-6), force * (1 + 1e-6)):
                assert bordered_count_below(chain, probe) == exact_count_below(chain, probe)


TIGHT = 4e-15  # a resolved force is within its own bound or this, whichever is larger


def long_roller_chain(rng: np.random.Generator, links: int, decades: float, outlier: int) -> Chain:
    """k and L log-uniform over ``decades`` each; ``outlier`` 1: a joint 20 decades softer near the
    base, 2: the base joint so, 3: a link 20 decades longer (the joints beyond it stiffer)."""
    half = decades / 2
    lengths, k = 10.0 ** rng.uniform(-half, half, links), 10.0 ** rng.uniform(-half, half, links)
    j = int(rng.integers(links // 4))
    if outlier == 1:
        k[j] = 10.0 ** (-half - 20)
    elif outlier == 2:
        k[0] = 10.0 ** (-half - 20)
    elif outlier == 3:
        lengths[j] = 10.0 ** (half + 20)
        k[j + 1 :] *= 1e3
    return Chain(lengths, k)


def assert_long_chain_kept_promise(chain: Chain) -> int:
    """buckling(modes=3) and critical_force checked by the O(n) count; the modes resolved."""
    result = buckling(chain, modes=3)
    resolved = 0
    for i, mode in enumerate(result.modes):
        if not mode.residual <= RESIDUAL_LIMIT:
            assert result.status != 0
            continue
        bound = max(mode.residual, TIGHT)
        below = bordered_count_below(chain, mode.load * (1 - bound))
        above = bordered_count_below(chain, mode.load * (1 + bound))
        assert below <= i < above, (chain.n, i, mode.load, mode.residual, below, above)
        resolved += 1
    force = critical_force(chain)
    assert force == pytest.approx(result.forces[0], rel=max(result.modes[0].residual, TIGHT))
    return resolved


def assert_scales(chain: Chain) -> None:
    """k -> c k and L -> c L scale the forces as k / L, within both results' bounds."""
    result = buckling(chain, modes=3)
    for c_length, c_stiffness in ((1e-3, 2e11), (7.0, 1.0), (1.0, 1e-7)):
        scaled = buckling(Chain(chain.link_lengths * c_length, chain.joint_stiffness * c_stiffness), modes=3)
        for mode, other in zip(result.modes, scaled.modes, strict=True):
            bound = mode.residual + other.residual + 2 * TIGHT
            assert other.load == pytest.approx(mode.load * (c_stiffness / c_length), rel=bound)


@pytest.mark.parametrize("outlier", [0, 1, 2, 3])
def test_long_roller_chains_with_an_elastic_base_over_many_decades_keep_the_promise(outlier: int) -> None:
    """No passive joint, 200 to 600 links, k and L over 30 to 40 decades: the constraint solved in
    the Lanczos products too (the projection's forces were off by 1e-10, or flagged, with an outlier)."""
    rng = np.random.default_rng(10 + outlier)
    for decades in (30, 40):
        chain = long_roller_chain(rng, int(rng.integers(201, 600)), decades, outlier)
        assert assert_long_chain_kept_promise(chain) == 3
        assert_scales(chain)


@pytest.mark.slow
def test_long_roller_chains_keep_the_promise_long() -> None:
    rng = np.random.default_rng(17)
    resolved = 0
    for decades in (30, 36, 45):
        for outlier in range(4):
            chain = long_roller_chain(rng, int(rng.integers(200, 5000)), decades, outlier)
            resolved += assert_long_chain_kept_promise(chain)
    assert resolved >= 30


def test_tiny_eigenvalues_raise_no_warning() -> None:
    """Over 40 decades some eigenvalues are tiny: their modes are flagged, without a numpy warning."""
    rng = np.random.default_rng(0)
    flagged = 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for i in range(200):
            n = int(rng.integers(2, 12))
            lengths, k = 10.0 ** rng.uniform(-20, 20, n), 10.0 ** rng.uniform(-20, 20, n)
            chain = Chain(lengths, k, tip=("roller", "free")[i % 2])
            flagged += buckling(chain).status != 0
    assert flagged
