"""Nearly straight (imperfect) chains: the path from the unloaded state tends to the perfect
chain's stable post-buckling branch as the imperfection goes to zero.

The unloaded tip of a chain bent by 1e-9 sits at full stretch in floating point; that used to
be refused as the edge of the reach, the force rising to the buckling load with almost no dx
was called a lock-up, and long steps across the sharp knee landed on the complementary branch
(a fold with no change of stability, then a false lock-up).
"""

from __future__ import annotations

import numpy as np
import pytest

from stiffchain import Chain, InputError
from stiffchain.cli import main
from stiffchain.continuation import buckled_branches, curve, trace_path
from stiffchain.model.reach import check_shortening

EPSILONS = [1e-12, 1e-9, 1e-7, 1e-5, 1e-3]


def _cases(seed: int, count: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float, float]]:
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(count):
        n = int(rng.integers(2, 9))
        k = rng.uniform(0.04, 1.0, n)
        if rng.random() < 0.3:
            k[0] = 0.0
        pattern = rng.normal(size=n)
        if i % 3 == 0:  # one joint only: the imperfection is mostly outside mode 1
            pattern = np.zeros(n)
            # (not the base joint alone: that only tilts a straight chain, a perfect one)
            pattern[int(rng.integers(1, n))] = 1.0
        cases.append(
            (rng.uniform(0.1, 1.0, n), k, pattern, 10.0 ** rng.uniform(-6, 6), 10.0 ** rng.uniform(-6, 6))
        )
    return cases


# one case in the default run, all six in the slow run
DEFAULT_CASES = 1


@pytest.mark.parametrize(
    "lengths,k,pattern,ck,cl",
    [
        case if i < DEFAULT_CASES else pytest.param(*case, marks=pytest.mark.slow)
        for i, case in enumerate(_cases(11, 6))
    ],
)
def test_imperfect_path_tends_to_the_perfect_branch(
    lengths: np.ndarray, k: np.ndarray, pattern: np.ndarray, ck: float, cl: float
) -> None:
    total = float(lengths.sum()) * cl
    targets = np.array([0.0, 0.02, 0.1]) * total
    (perfect,) = buckled_branches(
        Chain(lengths * cl, k * ck), modes=1, dx_max=targets[-1], targets=targets[1:], signs=(1,)
    )
    expected = np.array([min(perfect.points, key=lambda p: abs(p.dx - t)).fx for t in targets[1:]])
    for eps in EPSILONS:
        chain = Chain(lengths * cl, k * ck, initial_angles=eps * pattern)
        branch = curve(chain, targets)
        assert branch.status == 0, (eps, branch.message)
        kinds = {e.kind for e in branch.events}
        assert not kinds & {"fold", "jump", "stability_change", "bifurcation"}, (eps, kinds)
        assert all(p.stable for p in branch.points)
        assert branch.points[0].fx == 0.0
        error = float(np.abs(np.array([p.fx for p in branch.points[1:]]) / expected - 1).max())
        assert error <= 1e3 * eps + 1e-9, (eps, error)
        # the traced path itself, unloaded to dx_max, without targets
        path = trace_path(chain, dx_max=0.1 * total)
        assert path.status == 0, (eps, path.message)
        assert not {e.kind for e in path.events} & {"fold", "jump"}


@pytest.mark.parametrize("eps", [0.0, 1e-15, 1e-12, 1e-9, 1e-7])
def test_the_unloaded_state_is_never_the_edge(eps: float) -> None:
    """dx = 0 (and any shortening) is valid; tension past the reach is still refused."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(2, 9))
        scale = 10.0 ** rng.uniform(-6, 6)
        chain = Chain(
            rng.uniform(0.1, 1.0, n) * scale,
            rng.uniform(0.04, 1.0, n),
            initial_angles=eps * rng.normal(size=n),
        )
        for dx in (0.0, 1e-12 * chain.total_length, 0.5 * chain.total_length):
            check_shortening(chain, dx, "dx")
        with pytest.raises(Exception, match="dx"):
            check_shortening(chain, -1e-6 * chain.total_length, "dx")


@pytest.mark.parametrize(
    "argv",
    [
        ["--initial-angles", "1e-9", "--dx-max", "1"],
        ["--initial-angles", "1e-9", "--at", "0.3", "0.5"],
        ["--initial-angles", "0", "0", "1e-9", "0", "--at", "0.3"],
        ["--initial-angles", "1e-12", "--dx-max", "2"],
    ],
)
def test_cli_serves_nearly_straight_chains(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["curve", "--links", "4", "--stiffness", "1", *argv]) == 0
    out = capsys.readouterr()
    assert "fold" not in out.out and "locks up" not in out.err and "error" not in out.err


@pytest.mark.parametrize("q0", [[1e-3, 0, 0, 0], [1e-9, 0, 0], [0.2, 0.0]])
def test_a_tilted_straight_chain_is_refused(q0: list[float]) -> None:
    """Only the base joint bent: the roller reaction lines the force up with the chain, so it
    is a perfect column; tracing it from rest gave status 0 with a string of false events."""
    for k1 in (1.0, 0.0):
        chain = Chain(np.ones(len(q0)), np.r_[k1, np.ones(len(q0) - 1)], initial_angles=q0)
        with pytest.raises(InputError, match=r"initial_angles.*base joint"):
            curve(chain, [0.1])
