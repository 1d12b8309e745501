"""The steps of ``stiffchain reproduce`` for the paper's Tables 1-3 (the four-link chain).

Table 1: the two bent initial shapes and their unloaded tips; Table 2: the eigenvalues
and eigenvectors of ``B^-1 A``, by the dense and the structured buckling analysis;
Table 3: the buckled shapes' forces, energy factors, stability and joint-angle signs.
Each step takes a :class:`~stiffchain.paper.recorder.Recorder`.
"""

from __future__ import annotations

import numpy as np

from stiffchain.critical.modes import BucklingResult, buckling
from stiffchain.model.files import load_model
from stiffchain.model.kinematics import tip_position
from stiffchain.paper.recorder import Recorder, new_figure
from stiffchain.paper.report import TABLE2_VECTORS, TABLE3_SIGNS, Comparison, compare, paper_shape_name
from stiffchain.plotting import plot_mode_shapes, plot_shapes, units_caption
from stiffchain.results import Equilibrium

__all__ = ["step_table1", "step_table2", "step_table3"]


def step_table1(rec: Recorder) -> None:
    rows: list[dict[str, object]] = []
    fig, axes = new_figure(1, 2, size=(11.0, 3.4))
    for ax, (model, case) in zip(
        axes[0], (("paper-four-link-u", "u"), ("paper-four-link-z", "z")), strict=True
    ):
        chain = load_model(model).chain
        x0, y0 = tip_position(chain.link_lengths, chain.initial_angles)
        point = Equilibrium(
            chain=chain,
            joint_angles=chain.initial_angles,
            tip=np.array([x0, y0]),
            force=np.zeros(2),
            loading="position",
            residual=0.0,
            index=0,
        )
        rec.compare(compare(f"{model}: unloaded tip x0/L", "table1_x0", float(x0), digits=3))
        rec.compare(
            compare(
                f"{model}: unloaded tip y0/L",
                "table1_y0",
                float(y0),
                digits=3,
                note="the printed 4-digit angles leave the tip 1e-4 L off the axis",
            )
        )
        rec.compare(compare(f"{model}: initial shape", f"table1_shape_{case}", point.shape))
        rows.append(
            {
                "model": model,
                "x0": float(x0),
                "y0": float(y0),
                "shape": point.shape,
                "sign_pattern": point.sign_pattern,
                **{f"q{i}": float(q) for i, q in enumerate(chain.initial_angles, 1)},
            }
        )
        plot_shapes([point], ax=ax, colorbar=False)
        ax.set_title(f"{model}: {point.shape} shape, tip ({x0:.4f}, {y0:.1e})", fontsize=10)
    fig.supxlabel(units_caption(chain), fontsize=8, color="0.3")
    rec.csv("", rows)
    rec.figure(fig)


def _table2_vectors(result: BucklingResult) -> list[np.ndarray]:
    out = []
    for mode in result.modes:
        v = np.append(mode.joint_angles, -mode.tip_reaction)  # the paper's F_y is -f_y
        out.append(v / np.linalg.norm(v))
    return out


def step_table2(rec: Recorder) -> None:
    chain = load_model("paper-four-link").chain
    dense = buckling(chain, method="dense")
    structured = buckling(chain)
    rows: list[dict[str, object]] = []
    for i, (md, ms, v, printed) in enumerate(
        zip(dense.modes, structured.modes, _table2_vectors(dense), TABLE2_VECTORS, strict=True), 1
    ):
        lam = -1.0 / md.load
        rec.compare(compare(f"eigenvalue #{i} (dense, B^-1 A)", f"table2_lambda_{i}", lam))
        rec.compare(compare(f"eigenvalue #{i} (structured)", f"table2_lambda_{i}", -1.0 / ms.load))
        err = float(np.max(np.abs(v - np.asarray(printed))))
        rec.compare(
            Comparison(
                f"eigenvector #{i}: max |v - v_paper|",
                "printed to 4 decimals",
                err,
                err <= 5e-5 * (1 + 1e-9),
                "Table 2",
                "v = (q, F_y) of unit norm, F_y = -f_y (the paper's sign)",
            )
        )
        rows.append(
            {"mode": i, "lambda": lam, "force": md.load, **{f"v{j}": float(x) for j, x in enumerate(v, 1)}}
        )
    rec.csv("", rows)
    rec.note(
        "The paper's characteristic polynomial λ^5 + 9/5 λ^4 + 9/10 λ^3 + 2/15 λ^2 has the roots "
        + ", ".join(f"{r:.6f}" for r in sorted(np.roots([1, 9 / 5, 9 / 10, 2 / 15]).real))
        + " besides the double zero."
    )


def step_table3(rec: Recorder) -> None:
    result = buckling(load_model("paper-four-link").chain)
    rows: list[dict[str, object]] = []
    for mode in result.modes:
        s = mode.shape
        rec.compare(compare(f"{s}: axial force F_x L/k", f"table3_force_{s}", mode.load))
        rec.compare(compare(f"{s}: energy factor", f"table3_factor_{s}", mode.energy_factor))
        rec.compare(compare(f"{s}: stability", f"table3_stable_{s}", "stable" if mode.stable else "unstable"))
        signs = mode.sign_pattern
        turned = signs if signs.startswith("-") else signs.translate(str.maketrans("+-", "-+"))
        rec.compare(
            Comparison(
                f"{s}: signs of q (case q1 < 0)",
                TABLE3_SIGNS.get(s),
                turned,
                turned == TABLE3_SIGNS.get(s),
                "Table 3",
                f"the paper's name for these signs: {paper_shape_name(turned)[:-1]}",
            )
        )
        rows.append(
            {
                "shape": s,
                "sign_pattern": signs,
                "paper_name": paper_shape_name(signs),
                "force": mode.load,
                "energy_factor": mode.energy_factor,
                "stable": mode.stable,
                "stability_index": mode.index,
                "postbuckling_slope": mode.postbuckling_slope,
            }
        )
    z = next(m for m in result.modes if m.shape == "Z")
    rec.note(
        f"The Z force is {z.load:.10f} k/L: the paper's 3.5199 is a misprint; its own energy factor "
        "3.5203 (which equals the force, eq. 38-39) confirms the value computed here."
    )
    fig, axes = new_figure(size=(7.5, 5.0))
    ax = plot_mode_shapes(result, ax=axes[0, 0])
    ax.set_title("Table 3: buckling modes, 4 links (roller tip)", fontsize=10)
    fig.supxlabel("paper-four-link; " + units_caption(result.chain), fontsize=8, color="0.3")
    rec.csv("", rows)
    rec.figure(fig)
