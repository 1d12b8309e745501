"""The second-order start of a step aimed at a target (``continuation.arclength``)."""

from __future__ import annotations

import numpy as np
import pytest

from stiffchain import Chain
from stiffchain.continuation import arclength, kernels, trace_path


@pytest.mark.parametrize(("gap", "slope", "turn"), [(0.3, 1.2, 0.4), (-0.3, -1.2, 0.4), (0.05, 2.0, -3.0)])
def test_aim_solves_the_quadratic_near_the_linear_step(gap: float, slope: float, turn: float) -> None:
    s = arclength._aim(gap, slope, turn)
    assert slope * s + 0.5 * turn * s**2 == pytest.approx(gap, rel=1e-13)
    assert abs(s - gap / slope) < 0.5 * abs(gap / slope)  # the root that tends to the linear one


def test_aim_keeps_the_linear_step_when_the_bend_term_is_large() -> None:
    assert arclength._aim(1.0, 1.0, 5.0) == 1.0  # 2 turn gap / slope^2 = 10: curvature not trusted
    assert arclength._aim(1.0, 1.0, -5.0) == 1.0  # no real root


def test_second_order_start_lands_on_the_same_targets_in_fewer_iterations(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # on the numpy path: the compiled one's counts of this short chain move by about ten
    # either way with the rounding of its sums (a residual that lands a hair above or below
    # the tolerance changes one step, and the step sequence after it), more than is saved here
    monkeypatch.setenv(kernels.KERNEL_ENV, "numpy")
    q0 = 0.05 * np.sin(np.linspace(0.0, np.pi, 9))
    q0[0] = 0.0
    chain = Chain.uniform(9, length=1.0, stiffness=1.0, initial_angles=q0)
    targets = np.linspace(0.0, 2.0, 41)[1:]
    second = trace_path(chain, control="dx", dx_max=2.0, steps=40, targets=targets)
    monkeypatch.setattr(arclength, "_bend", lambda *args: (None, 0.0))  # the first-order start
    first = trace_path(chain, control="dx", dx_max=2.0, steps=40, targets=targets)
    assert len(second.points) == len(first.points)
    for a, b in zip(second.points, first.points, strict=True):
        np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-10)
        assert a.fx == pytest.approx(b.fx, rel=1e-10, abs=1e-12)
    assert second.newton_iterations < first.newton_iterations
