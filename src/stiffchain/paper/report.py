"""What the paper prints, the closed forms it gives, and the HTML report that compares them.

Three parts:

* :data:`PAPER`: the numbers the paper prints (eq. 2, 16, 20, Tables 1-3, the counts of
  equilibria it names for Fig. 11, 13 and 16), each with where it comes from;
* closed forms the paper derives, used by ``stiffchain reproduce`` as curves of their
  own and as checks of the solvers: the two-link curve and energy (eq. 1 and 3,
  :func:`two_link_branch`, :func:`two_link_energy`) and the exact symmetric U branch of
  the three-link chain (eq. 15, :func:`three_link_u_branch`);
* :class:`Comparison` / :class:`FigureReport` and :func:`write_html`, a
  self-contained page (images inlined as ``data:`` URIs).

Closed forms and our model
--------------------------
The paper's two-link mechanism (Fig. 1) is our chain ``L = (L, L)``,
``k = (0, k)`` with unloaded angles ``q0 = (alpha, -2 alpha)`` (bundled as
``paper-two-link`` and ``paper-two-link-bent``).  With the paper's angle ``q`` the
links point at ``+-(alpha + q)``, so our joint angles are
``(alpha + q, -2 (alpha + q))``; the middle spring turns by ``-2q``, storing
``E = 2 k q^2``: the paper's ``U = k (2q)^2 / 2``.  The tip sits at
``x = 2 L cos(alpha + q)``, so the shortening is ``2 L (cos alpha - cos(alpha + q))``
and virtual work ``dE = F d(Delta)`` gives ``F = 2 k q / (L sin(alpha + q))``:
eq. 1 holds with the paper's ``k`` equal to ours, and our tip force is ``(-F, 0)``.
"""

from __future__ import annotations

import base64
import html
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.errors import InputError
from stiffchain.mechanics.loading import residual_at
from stiffchain.mechanics.stability import stability
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import absolute_angles, inverse_kinematics, tip_position, wrap_angle
from stiffchain.output import write_file
from stiffchain.results import Branch, Equilibrium, Loading

__all__ = [
    "PAPER",
    "TABLE3_SIGNS",
    "Comparison",
    "FigureReport",
    "PaperValue",
    "classified",
    "compare",
    "comparison_summary",
    "constrained_index",
    "paper_shape_name",
    "reduced_energy",
    "three_link_u_branch",
    "two_link_branch",
    "two_link_energy",
    "write_html",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PaperValue:
    """A number (or label) printed in the paper, where it is printed, and a note on it.

    ``digits`` is the number of decimals printed (``0.9240``: 4); a value of an exact
    formula (``digits=None``, e.g. ``F_c = 2k/L``) must be met to a relative ``1e-9``.
    """

    value: float | str
    where: str
    note: str = ""
    digits: int | None = None  # decimals printed (trailing zeros count); None: exact formula


#: Values the paper prints.  Forces in units of ``k/L``, lengths in units of ``L``.
PAPER: dict[str, PaperValue] = {
    "two_link_critical": PaperValue(2.0, "eq. 2", "F_c = 2k/L for the straight two-link chain"),
    "three_link_u": PaperValue(1.0, "eq. 16", "F_x^U = k/L"),
    "three_link_z": PaperValue(3.0, "eq. 20", "F_x^Z = 3k/L"),
    "table1_x0": PaperValue(3.8, "Table 1", "unloaded tip x0 of both four-link shapes", digits=1),
    "table1_y0": PaperValue(0.0, "Table 1", "unloaded tip y0 of both four-link shapes", digits=1),
    "table1_shape_u": PaperValue("U", "Table 1", "case 1"),
    "table1_shape_z": PaperValue("Z", "Table 1", "case 2"),
    "table2_lambda_1": PaperValue(-1.0822, "Table 2", "eigenvalue #1 of B^-1 A", digits=4),
    "table2_lambda_2": PaperValue(-0.4337, "Table 2", "eigenvalue #2 of B^-1 A", digits=4),
    "table2_lambda_3": PaperValue(-0.2841, "Table 2", "eigenvalue #3 of B^-1 A", digits=4),
    "table3_force_U": PaperValue(0.9240, "Table 3", "axial force, U shape", digits=4),
    "table3_force_ZU": PaperValue(2.3057, "Table 3", "axial force, ZU shape", digits=4),
    "table3_force_Z": PaperValue(
        3.5199,
        "Table 3",
        "printed 3.5199, but the same row's energy factor 3.5203 equals the force (eq. 38-39): misprint",
        digits=4,
    ),
    "table3_factor_U": PaperValue(0.9240, "Table 3", "energy factor, U shape", digits=4),
    "table3_factor_ZU": PaperValue(2.3057, "Table 3", "energy factor, ZU shape", digits=4),
    "table3_factor_Z": PaperValue(3.5203, "Table 3", "energy factor, Z shape", digits=4),
    "table3_stable_U": PaperValue("stable", "Table 3", ""),
    "table3_stable_ZU": PaperValue("unstable", "Table 3", ""),
    "table3_stable_Z": PaperValue("unstable", "Table 3", ""),
    "fig7_branches": PaperValue("U+, U-, Z+, Z-", "Fig. 7 caption", "three-link chain, initial U+ shape"),
    "fig11_critical_points": PaperValue(
        "1 min, 1 max, 1 saddle", "Fig. 11 text", "four-link U shape, dx = 0.4L"
    ),
    "fig13_critical_points": PaperValue("1 min, 1 max", "Fig. 13 text", "four-link Z shape, dx = 0.4L"),
    "fig16_equilibria": PaperValue("2 stable, 4 unstable", "Fig. 16 text", "straight four-link, dx = 0.5L"),
}

#: Table 3's sign patterns of the joint angles ``q`` (the case ``q1 < 0``).
TABLE3_SIGNS: dict[str, str] = {"U": "-+++", "Z": "-+-+", "ZU": "-++-"}


def paper_shape_name(pattern: str) -> str:
    """The paper's name of a shape given the signs of its joint angles ``q``, e.g. ``"-+-+"``.

    The paper names shapes by the sign pattern of ``q`` (Table 3, Fig. 9), the project's
    ``shape`` label (:mod:`stiffchain.model.shapes`) by the lateral deflections of the joints;
    the two agree for buckled straight chains but not always for bent ones.  With the
    pattern turned so that ``q1 < 0``: all later angles positive is a ``U``, alternating
    signs a ``Z``, and (four links) ``-++-`` the ``ZU`` of Table 3.  The suffix is the
    sign of ``q1`` (the paper's ``U+`` of Fig. 7 has ``q1 > 0`` in our angles, ``Z-`` of
    Fig. 8 ``q1 < 0``, and Fig. 9 calls ``-+-`` Z- and ``+-+`` Z+).  A pattern with a zero
    or of no named kind is returned as it is.

    >>> [paper_shape_name(p) for p in ("+--", "-++", "+-+", "-+-")]
    ['U+', 'U-', 'Z+', 'Z-']
    >>> [paper_shape_name(p) for p in ("-+++", "+-+-", "-++-", "-+--", "0+-")]
    ['U-', 'Z+', 'ZU-', '-+--', '0+-']
    """
    if len(pattern) < 2 or any(c not in "+-" for c in pattern):
        return pattern
    first = pattern[0]
    rest = pattern[1:] if first == "-" else pattern[1:].translate(str.maketrans("+-", "-+"))
    if set(rest) == {"+"}:
        name = "U"
    elif all(c == "+-"[i % 2] for i, c in enumerate(rest)):
        name = "Z"
    elif rest == "++-":
        name = "ZU"
    else:
        return pattern
    return name + first


#: Table 2's eigenvectors ``v = (q_1..q_4, F_y)``, as printed.
TABLE2_VECTORS: tuple[tuple[float, ...], ...] = (
    (0.5185, -0.0902, -0.6156, -0.5721, -0.1296),
    (0.3863, -0.6009, -0.2026, 0.6628, -0.0966),
    (0.2062, -0.5713, 0.6623, -0.4356, -0.0516),
)


# --- comparisons ----------------------------------------------------------------------


@dataclass(frozen=True)
class Comparison:
    """One number the tool computed beside the one the paper prints.

    ``agree`` is ``None`` when there is nothing to compare (the paper prints no value or
    the tool could not compute it); ``note`` says why they differ when they do.
    """

    quantity: str
    paper: float | str | None
    computed: float | str | None
    agree: bool | None
    where: str = ""
    note: str = ""

    def to_row(self) -> dict[str, object]:
        """Plain data for CSV and JSON."""
        return {
            "quantity": self.quantity,
            "paper": self.paper,
            "computed": self.computed,
            "agree": self.agree,
            "where": self.where,
            "note": self.note,
        }


def compare(
    quantity: str,
    key: str,
    computed: float | str | None,
    *,
    digits: int | None = None,
    note: str = "",
) -> Comparison:
    """Compare ``computed`` with ``PAPER[key]``: equal after rounding to the paper's printed digits.

    ``digits`` defaults to the decimals the paper prints (:class:`PaperValue`); values of
    exact formulas must agree to a relative ``1e-9``.

    >>> compare("force", "table3_force_U", 0.924027591).agree
    True
    >>> compare("force", "table3_force_Z", 3.52031468).agree
    False
    """
    ref = PAPER[key]
    if computed is None:
        agree: bool | None = None
    elif isinstance(ref.value, str) or isinstance(computed, str):
        agree = str(ref.value) == str(computed)
    else:
        places = digits if digits is not None else ref.digits
        if places is None:
            agree = abs(float(computed) - ref.value) <= 1e-9 * max(1.0, abs(ref.value))
        else:
            agree = abs(float(computed) - ref.value) <= 0.5 * 10.0 ** (-places) * (1 + 1e-9)
    text = note or ("" if agree else ref.note)
    return Comparison(quantity, ref.value, computed, agree, ref.where, text)


# --- closed forms ---------------------------------------------------------------------


def constrained_index(
    chain: Chain, q: ArrayLike, force: ArrayLike, loading: Loading = "roller"
) -> tuple[int, float]:
    """Deprecated: the stability index and smallest reduced eigenvalue from the core.

    Use :func:`stiffchain.mechanics.stability.stability` (absolute angles ``theta``); this
    name kept for one release calls it.  The eigenvalue is in the core's metric (link
    angles ``theta``), no longer in relative angles ``q``; ``inf`` when no direction is
    left free.
    """
    warnings.warn(
        "stiffchain.paper.report.constrained_index is deprecated and will be removed in the next "
        "release: use stiffchain.mechanics.stability.stability",
        DeprecationWarning,
        stacklevel=2,
    )
    if loading not in ("roller", "position", "free"):
        raise InputError("loading", loading, "must be 'roller', 'position' or 'free'")
    return classified(chain, np.asarray(q, dtype=float), np.asarray(force, dtype=float), loading)


def classified(chain: Chain, q: FloatArray, force: FloatArray, loading: Loading) -> tuple[int, float]:
    """Index and smallest reduced eigenvalue of an equilibrium by the core's one classification.

    ``q`` relative joint angles, ``force`` the total tip force (given or reaction);
    ``inf`` for the eigenvalue when the constraints leave no direction free.

    >>> classified(Chain([1.0, 1.0], [0.0, 1.0]), np.zeros(2), np.array([-3.0, 0.0]), "roller")[0]
    1
    """
    report = stability(chain, np.cumsum(q), force, loading, stiffness=False)
    smallest = report.min_eigenvalue
    return report.index, math.inf if math.isnan(smallest) else smallest


def _equilibrium(chain: Chain, q: FloatArray, force: FloatArray, loading: Loading) -> Equilibrium:
    index, smallest = classified(chain, q, force, loading)
    return Equilibrium(
        chain=chain,
        joint_angles=q,
        tip=tip_position(chain.link_lengths, q),
        force=force,
        loading=loading,
        residual=residual_at(chain, absolute_angles(q), force),  # the core's one norm
        index=index,
        min_eigenvalue=smallest,
    )


def _two_link_chain(alpha: float, length: float, stiffness: float) -> Chain:
    return Chain([length, length], [0.0, stiffness], [alpha, -2.0 * alpha])


def two_link_branch(
    alpha: float,
    q: ArrayLike,
    *,
    length: float = 1.0,
    stiffness: float = 1.0,
    label: str = "eq. 1",
    loading: Loading = "roller",
) -> Branch:
    """The paper's eq. 1 as a path: ``F = 2kq / (L sin(alpha+q))``, ``Delta = 2L(cos alpha - cos(alpha+q))``.

    Each point is a checked :class:`~stiffchain.results.Equilibrium` of the two-link chain
    (module docstring) with joint angles ``(alpha+q, -2(alpha+q))`` and tip force
    ``(-F, 0)``; its stability is that of ``loading`` (default a dead load on a roller,
    the paper's Fig. 2b; :func:`classified`).  ``q`` must keep ``0 < alpha + q < pi`` (``q != 0``
    when ``alpha = 0``, where eq. 1 is the buckled branch).

    >>> b = two_link_branch(0.0, [0.5])
    >>> round(b.points[0].dx, 6), round(-b.points[0].fx, 6), b.points[0].stable
    (0.244835, 2.08583, True)
    """
    qv = np.atleast_1d(np.asarray(q, dtype=float))
    angle = alpha + qv
    if np.any(angle <= 0) or np.any(angle >= math.pi) or np.any(np.abs(angle) < 1e-12):
        raise InputError("q", qv.tolist(), "alpha + q must lie strictly between 0 and pi")
    chain = _two_link_chain(alpha, length, stiffness)
    force = 2.0 * stiffness * qv / (length * np.sin(angle))
    points = tuple(
        _equilibrium(chain, np.array([a, -2.0 * a]), np.array([-f, 0.0]), loading)
        for a, f in zip(angle, force, strict=True)
    )
    return Branch(points=points, label=label)


def two_link_energy(
    alpha: float, force: float, q: ArrayLike, *, length: float = 1.0, stiffness: float = 1.0
) -> tuple[FloatArray, FloatArray]:
    """Eq. 3: ``V(q) = 2kq^2 - 2FL(cos alpha - cos(alpha+q))``; returns ``(Delta(q), V(q))``, each ``(m,)``.

    >>> delta, v = two_link_energy(0.0, 1.0, [0.0, 1.0])
    >>> v.round(6).tolist()
    [0.0, 1.080605]
    """
    qv = np.asarray(q, dtype=float)
    delta = 2.0 * length * (math.cos(alpha) - np.cos(alpha + qv))
    return delta, 2.0 * stiffness * qv**2 - force * delta


def three_link_u_branch(
    phi: ArrayLike,
    *,
    length: float = 1.0,
    stiffness: float = 1.0,
    label: str = "U exact",
    loading: Loading = "position",
) -> Branch:
    """The exact symmetric U branch of the three-link chain (eq. 15): ``F = k phi / (L sin phi)``.

    Pinned base, springs ``k`` at joints 2 and 3, equal links; joint angles
    ``(phi, -phi, -phi)``, shortening ``2L(1 - cos phi)``, tip force ``(-F, 0)``;
    stability that of ``loading`` (default the tip held, as the paper's energy method).

    >>> p = three_link_u_branch([1.0]).points[0]
    >>> round(p.dx, 6), round(-p.fx, 6), p.stable
    (0.919395, 1.188395, True)
    """
    pv = np.atleast_1d(np.asarray(phi, dtype=float))
    if np.any(np.abs(pv) < 1e-12) or np.any(np.abs(pv) >= math.pi):
        raise InputError("phi", pv.tolist(), "must be non-zero and below pi in magnitude")
    chain = Chain([length] * 3, [0.0, stiffness, stiffness])
    force = stiffness * pv / (length * np.sin(pv))
    points = tuple(
        _equilibrium(chain, np.array([p, -p, -p]), np.array([-f, 0.0]), loading)
        for p, f in zip(pv, force, strict=True)
    )
    return Branch(points=points, label=label)


def reduced_energy(chain: Chain, dx: float, dy: float, leading: ArrayLike) -> FloatArray:
    """Strain energy with the tip held at ``(x0 - dx, y0 + dy)``, over the first ``n - 2`` joint angles.

    The paper's reduction (eq. 9-10, section 3.2): the first ``n - 2`` relative joint
    angles ``leading : (m, n - 2)`` are free; the last two follow from the one inverse
    kinematics (:func:`~stiffchain.model.kinematics.inverse_kinematics`), with both elbow
    solutions.  Each spring's turn ``q_i - q0_i`` is taken within half a turn
    (:func:`~stiffchain.model.kinematics.wrap_angle`).

    Returns
    -------
    (2, m)
        Energy for the elbow ``q_n >= 0`` (row 0) and ``q_n <= 0`` (row 1); ``nan`` where
        the last two links cannot reach the tip (beyond ``REACH_SLACK``).

    Examples
    --------
    The straight two-link-plus-one chain held at its unloaded tip has zero energy there:

    >>> chain = Chain([1.0, 1.0, 1.0], [0.0, 1.0, 1.0])
    >>> reduced_energy(chain, 0.0, 0.0, [[0.0]]).round(12).tolist()
    [[0.0], [0.0]]
    """
    n = chain.n
    if n < 3:
        raise InputError("chain", chain, "the reduced energy needs at least three links")
    lead = np.asarray(leading, dtype=float)
    if lead.ndim != 2 or lead.shape[1] != n - 2:
        raise InputError("leading", lead.shape, f"must have shape (m, {n - 2})")
    lengths, k, q0 = chain.link_lengths, chain.joint_stiffness, chain.initial_angles
    x0, y0 = tip_position(lengths, q0)
    target = np.array([x0 - dx, y0 + dy])
    out = np.full((2, lead.shape[0]), np.nan)
    for row, elbow in enumerate((1, -1)):
        q = inverse_kinematics(lengths, lead, target, elbow)  # nan rows where it cannot reach
        out[row] = 0.5 * (wrap_angle(q - q0) ** 2) @ k
    return out


# --- the HTML report ------------------------------------------------------------------


@dataclass(frozen=True)
class FigureReport:
    """One figure or table of the paper as reproduced.

    ``status`` is ``"ok"`` or ``"failed"`` (``reason`` says why); ``images`` and ``data``
    are file names relative to the report folder.
    """

    key: str
    title: str
    status: str
    images: tuple[str, ...] = ()
    data: tuple[str, ...] = ()
    comparisons: tuple[Comparison, ...] = ()
    notes: tuple[str, ...] = ()
    reason: str = ""
    seconds: float = 0.0


def _fmt(value: object) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}" if abs(float(value)) >= 1e-3 or value == 0 else f"{float(value):.3e}"
    return str(value)


def _verdict(c: Comparison) -> str:
    if c.agree is None:
        return '<td class="na">n/a</td>'
    return '<td class="ok">agrees</td>' if c.agree else '<td class="diff">differs</td>'


def _comparison_table(rows: Sequence[Comparison], with_figure: Sequence[str] | None = None) -> str:
    head = (
        "<tr>"
        + ("<th>figure</th>" if with_figure else "")
        + (
            "<th>quantity</th><th>paper</th><th>computed</th><th>verdict</th><th>source</th><th>note</th></tr>"
        )
    )
    body = []
    for i, c in enumerate(rows):
        fig = f"<td>{html.escape(with_figure[i])}</td>" if with_figure else ""
        body.append(
            f"<tr>{fig}<td>{html.escape(c.quantity)}</td><td>{html.escape(_fmt(c.paper))}</td>"
            f"<td>{html.escape(_fmt(c.computed))}</td>{_verdict(c)}<td>{html.escape(c.where)}</td>"
            f"<td>{html.escape(c.note)}</td></tr>"
        )
    return f"<table>{head}{''.join(body)}</table>"


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 2em; }
table { border-collapse: collapse; margin: .6em 0; font-size: .9em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
td.ok { color: #146c2e; font-weight: 600; } td.diff { color: #b00020; font-weight: 600; }
td.na { color: #777; }
.status { display: inline-block; padding: .1em .5em; border-radius: .3em; font-size: .85em; }
.status.ok { background: #d8f0dd; } .status.failed { background: #f8d7da; }
img { max-width: 100%; border: 1px solid #eee; margin: .4em 0; }
.notes li { margin: .2em 0; } .small { color: #666; font-size: .85em; }
"""


def comparison_summary(comparisons: Sequence[Comparison]) -> str:
    """The counts of a run's comparisons, in words; they add up to the total.

    >>> rows = [Comparison("a", 1.0, 1.0, True), Comparison("b", 1.0, 2.0, False),
    ...         Comparison("c", None, 3, None)]
    >>> for part in comparison_summary(rows).split(", "):
    ...     print(part)
    3 comparisons: 1 agrees with the paper to the digits it prints
    1 differs (each explained)
    1 has no printed value to compare (n/a: computed only)
    """
    agree = sum(1 for c in comparisons if c.agree is True)
    differ = sum(1 for c in comparisons if c.agree is False)
    other = len(comparisons) - agree - differ

    def verb(n: int, one: str, many: str) -> str:
        return f"{n} {one if n == 1 else many}"

    text = (
        f"{len(comparisons)} comparisons: {verb(agree, 'agrees', 'agree')} with the paper to the digits "
        f"it prints, {verb(differ, 'differs', 'differ')} (each explained)"
    )
    if other:
        text += f", {verb(other, 'has', 'have')} no printed value to compare (n/a: computed only)"
    return text


def _badge(status: str) -> str:
    """A step's status as a coloured label (``ok`` green, ``failed`` red)."""
    return f"<span class='status {html.escape(status)}'>{html.escape(status)}</span>"


def write_html(
    path: Path,
    figures: Sequence[FigureReport],
    *,
    folder: Path,
    title: str = "stiffchain: the paper's figures and tables, reproduced",
    preamble: Sequence[str] = (),
    links: Sequence[tuple[str, str]] = (),
) -> None:
    """Write one self-contained HTML page for ``figures`` to ``path``.

    Images listed in each :class:`FigureReport` are read from ``folder`` and inlined as
    base64 ``data:`` URIs, so the page can be moved or mailed on its own.  ``links`` are
    ``(text, relative address)`` pairs listed under "Interactive explorers" (the pages of
    ``stiffchain explore`` written beside the report).  Every string is HTML-escaped.
    """
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    parts.extend(f"<p>{html.escape(p)}</p>" for p in preamble)
    all_rows = [c for f in figures for c in f.comparisons]
    parts.append(
        f"<p>{html.escape(comparison_summary(all_rows))}; figures: "
        + ", ".join(f"{html.escape(f.title.split(':')[0])} ({html.escape(f.status)})" for f in figures)
        + ".</p>"
    )
    parts.append("<h2>Contents</h2><ul>")
    parts.append("<li><a href='#summary'>Summary of the comparisons</a></li>")
    parts.extend(
        f"<li><a href='#{html.escape(f.key)}'>{html.escape(f.title)}</a> {_badge(f.status)}</li>"
        for f in figures
    )
    parts.append("</ul>")
    if links:
        parts.append("<h2 id='explorers'>Interactive explorers</h2><ul>")
        parts.extend(
            f"<li><a href='{html.escape(quote(address), quote=True)}'>{html.escape(text)}</a></li>"
            for text, address in links
        )
        parts.append("</ul>")
    parts.append("<h2 id='summary'>Summary of the comparisons</h2>")
    names = [f.title.split(":")[0] for f in figures for _ in f.comparisons]
    parts.append(_comparison_table(all_rows, names))
    for f in figures:
        parts.append(f"<h2 id='{html.escape(f.key)}'>{html.escape(f.title)} {_badge(f.status)}</h2>")
        if f.reason:
            parts.append(f"<p><b>{html.escape(f.status)}:</b> {html.escape(f.reason)}</p>")
        for image in f.images:
            data = base64.b64encode((folder / image).read_bytes()).decode("ascii")
            parts.append(f"<img alt='{html.escape(f.title)}' src='data:image/png;base64,{data}'>")
        if f.comparisons:
            parts.append(_comparison_table(f.comparisons))
        if f.notes:
            items = "".join(f"<li>{html.escape(n)}</li>" for n in f.notes)
            parts.append(f"<ul class='notes'>{items}</ul>")
        files = list(f.images) + list(f.data)
        if files:
            parts.append(
                "<p class='small'>files: "
                + ", ".join(html.escape(x) for x in files)
                + f"; computed in {f.seconds:.2f} s</p>"
            )
    parts.append("</body></html>")
    write_file(path, "\n".join(parts))
