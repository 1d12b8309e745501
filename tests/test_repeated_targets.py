"""Requested points do not make events: repeated targets are one point, and a quasi-buckling
minimum (and the peaks quoted with it) does not depend on where the targets fall."""

from __future__ import annotations

import numpy as np
import pytest

from stiffchain import Chain, load_model
from stiffchain.continuation import curve, trace_path
from stiffchain.results import Branch


def _events(branch: Branch) -> list[tuple[str, float, str]]:
    return [(e.kind, round(e.dx, 6), e.detail) for e in branch.events]


def _chains() -> list[Chain]:
    rng = np.random.default_rng(5)
    chains = [load_model("paper-four-link-z").chain]
    for _ in range(3):
        n = int(rng.integers(3, 7))
        scale = 10.0 ** rng.uniform(-6, 6)
        chains.append(
            Chain(
                rng.uniform(0.3, 1.0, n) * scale,
                rng.uniform(0.2, 1.0, n) * scale**2,
                initial_angles=rng.normal(0.0, 0.3, n),
            )
        )
    return chains


@pytest.mark.parametrize("chain", _chains())
def test_events_do_not_depend_on_repeated_or_moved_targets(chain: Chain) -> None:
    total = chain.total_length
    base = np.array([0.025, 0.05, 0.075, 0.125]) * total
    reference = curve(chain, base)
    assert reference.status == 0, reference.message
    for extra in ([0.025, 0.025], [0.05, 0.05, 0.05], [0.01, 0.1, 0.03], [0.06, 0.06, 0.12]):
        branch = curve(chain, np.concatenate([base, np.array(extra) * total]))
        assert branch.status == 0, branch.message
        assert [k for k, _, _ in _events(branch)] == [k for k, _, _ in _events(reference)], extra
        for (_, a, _), (_, b, _) in zip(_events(branch), _events(reference), strict=True):
            assert abs(a - b) <= 1e-6 * total, extra
    for e in reference.events:
        if e.kind == "quasi_buckling":  # a real minimum: the eigenvalue is larger on both sides
            assert e.point is not None
            h = 1e-3 * total
            side = curve(chain, [e.dx - h, e.dx + h])
            assert all(p.min_eigenvalue > e.point.min_eigenvalue for p in side.points)


def test_four_link_z_repeated_at_values() -> None:
    """The reviewer's cases: --at 0.5 0.1 0.1 0.3 and 0.5 0.2 0.2 0.4 added a false minimum."""
    chain = load_model("paper-four-link-z").chain
    for values in ([0.5, 0.1, 0.1, 0.3], [0.5, 0.2, 0.2, 0.4], [0.1, 0.3, 0.5]):
        branch = curve(chain, values)
        quasi = [e for e in branch.events if e.kind == "quasi_buckling"]
        assert len(quasi) == 1 and abs(quasi[0].dx - 0.159968) < 1e-5, _events(branch)
        assert "right peak 1.095" in quasi[0].detail
    path = trace_path(chain, dx_max=0.5, targets=[0.1, 0.1, 0.2, 0.2])
    dxs = [p.dx for p in path.points]
    assert len(dxs) == len(set(dxs))
