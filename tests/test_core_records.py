"""Records holding arrays compare by identity (``eq=False``): ``==`` answers, never raises."""

from __future__ import annotations

import numpy as np

from stiffchain.continuation.tracer import Node, make_tracer
from stiffchain.model.chain import Chain
from stiffchain.search.reference import newton as reference_newton


def test_tracer_and_node_compare_by_identity() -> None:
    chain = Chain.uniform(3, stiffness=1.0, base_stiffness=0.0)
    tracer = make_tracer(chain, "dx")
    u = np.zeros(chain.n + 1)
    tangent = np.zeros(chain.n + 2)
    tangent[-1] = 1.0
    node = Node(u, 0.0, tangent, tracer.equilibrium(u, 0.0))
    twin = Node(u.copy(), 0.0, tangent.copy(), node.point)
    assert node == node and node != twin  # arrays of equal values: identity decides
    assert tracer == tracer and tracer != tracer.fresh()
    assert len({node, twin, tracer}) == 3  # hashable


def test_reference_solve_compares_by_identity() -> None:
    chain = Chain.uniform(3, stiffness=1.0, base_stiffness=1.0)
    target = np.array([2.9, 0.3])
    a = reference_newton(chain, target, np.array([0.1, 0.0, 0.0]))
    b = reference_newton(chain, target, np.array([0.1, 0.0, 0.0]))
    assert a == a and a != b  # eq=True would compare the arrays and raise
    assert len({a, b}) == 2
