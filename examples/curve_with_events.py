"""
A force-deflection curve with events
====================================

The paper's four-link chain in its initial Z shape.

The tip is pushed towards the base on its roller (displacement control, Table 1 case 2,
Fig. 14).  The path follower reports what happens on the way as events: a
quasi-buckling point, where the chain's stiffness drops steeply without losing
stability, and the change of shape from Z to U that follows it.  Run as a script it
prints the events and draws the curve and the shapes.

Run it with ``python examples/curve_with_events.py``.
"""

from __future__ import annotations

import stiffchain as sc
from stiffchain.continuation import curve


def main() -> float:
    """The compressive tip force (in units of k/L) at a shortening of 0.3 L."""
    chain = sc.load_model("paper-four-link-z").chain
    path = curve(chain, [0.1, 0.3])
    end = path.points[-1]
    assert end.residual < 1e-9 and end.stable
    return -end.fx


if __name__ == "__main__":
    import matplotlib.pyplot as plt

    from stiffchain.plotting import plot_force_deflection, plot_shapes

    chain = sc.load_model("paper-four-link-z").chain
    path = curve(chain, dx_max=1.0, points=41)
    for event in path.events:
        print(f"{event.kind:>14} at dx = {event.dx:.5f} L, -fx = {-event.fx:.5f} k/L  {event.detail}")
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    plot_force_deflection(path, ax=left)
    plot_shapes(path.points[::5], ax=right)
    print(f"compression at dx = 0.3 L: {main():.8f} k/L")
    plt.show()
