"""
Buckling of a custom chain
==========================

A tapered column of ten links on a pinned base.

The joints get stiffer towards the base (joints 2 to 10: 9 down to 1 N m/rad), the links are
0.1 m long, and the tip slides on a roller.  The example prints every buckling force
with its shape, compares the fast structured solver with the paper's dense
Algorithm 1, and draws the lowest modes when run as a script.

Run it with ``python examples/buckling_custom_chain.py``.
"""

from __future__ import annotations

import numpy as np

import stiffchain as sc


def build_chain() -> sc.Chain:
    """Ten links of 0.1 m, joint stiffness falling from 10 to 1 N m/rad, pinned base."""
    stiffness = np.arange(10, 0, -1, dtype=float)
    stiffness[0] = 0.0  # pinned base
    return sc.Chain.from_lists([0.1] * 10, stiffness)


def main() -> float:
    """The critical (lowest buckling) force of the tapered chain, in newtons."""
    chain = build_chain()
    result = sc.buckling(chain)
    reference = sc.buckling(chain, method="dense")
    assert result.status == 0 and np.allclose(result.forces, reference.forces, rtol=1e-10)
    return result.critical_force


if __name__ == "__main__":
    import matplotlib.pyplot as plt

    from stiffchain.plotting import plot_mode_shapes

    chain = build_chain()
    result = sc.buckling(chain, modes=4)
    for i, mode in enumerate(result.modes, 1):
        print(
            f"mode {i}: P = {mode.load:10.4f} N, shape {mode.shape:<6} "
            f"{'stable' if mode.stable else 'unstable'}"
        )
    print(f"critical force {main():.6f} N")
    plot_mode_shapes(result)
    plt.show()
