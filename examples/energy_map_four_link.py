"""
An energy map of the four-link chain
====================================

The straight four-link chain with its tip held at a shortening of 0.5 L.

The strain energy over the first two joint angles, the last two following from the
inverse kinematics of the last two links (the paper's Fig. 16, on the elbow branch
``q4 < 0``).  Its critical points are polished by Newton and classified: the minimum
is the stable U shape, the saddle and the maximum are the unstable ZU and Z shapes.
Run as a script it lists them and draws the map.

Run it with ``python examples/energy_map_four_link.py``.
"""

from __future__ import annotations

import stiffchain as sc
from stiffchain.search.energy_map import energy_map


def main() -> float:
    """The compressive tip force (in units of k/L) at the map's minimum."""
    chain = sc.Chain.uniform(4, length=1.0, stiffness=1.0)
    landscape = energy_map(chain, dx=0.5, elbow=-1)
    minimum = next(p for p in landscape.critical_points if p.kind == "minimum")
    assert minimum.equilibrium.stable and minimum.equilibrium.residual < 1e-9
    return -minimum.equilibrium.fx


if __name__ == "__main__":
    import matplotlib.pyplot as plt

    from stiffchain.plotting import plot_energy_map

    chain = sc.Chain.uniform(4, length=1.0, stiffness=1.0)
    landscape = energy_map(chain, dx=0.5, elbow=-1)
    for p in landscape.critical_points:
        e = p.equilibrium
        print(
            f"{p.kind:>8} at (q1, q2) = ({p.coordinates[0]:+.4f}, {p.coordinates[1]:+.4f}): "
            f"E = {p.energy:.5f} k, shape {e.shape}, -fx = {-e.fx:.5f} k/L"
        )
    print(f"force at the minimum: {main():.8f} k/L")
    plot_energy_map(landscape)
    plt.show()
