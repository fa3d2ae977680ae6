"""The cross-validation report of :func:`handeval.methods.compare.compare_methods`: Markdown and PNG figures,
and the regions as an interactive 3-D figure (:func:`regions_figure`, for ``report.html``).

Every number in ``report.md`` is formatted by :func:`fmt` from
``summary.json`` (written beside it with the data files by
:meth:`~handeval.methods.compare.Comparison.save`); the sentences under
"Findings" are chosen by comparing those numbers, never written by hand.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from handeval.field.engine import STATUS_NAMES
from handeval.methods.motion import flag_names
from handeval.methods.pullout import PULL_STATUS_NAMES

#: Jaccard index at or above which the two regions count as agreeing.
AGREE_JACCARD = 0.8
#: Method 3 / method 2 force ratio range counted as agreeing.
AGREE_FORCE_RATIO = (0.5, 2.0)


def fmt(value: float, digits: int = 4) -> str:
    """A number as the report prints it (``digits`` significant digits; "n/a" for NaN)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    return f"{value:.{digits}g}"


def _largest(parts: dict) -> tuple[str, float]:
    key = max(parts, key=lambda k: parts[k])
    return key, parts[key]


def region_findings(case: dict) -> list[str]:
    """Sentences on method 1 against method 3 for one friction case of the summary."""
    r = case["regions"]
    mu = fmt(case["friction"])
    out = []
    if r["compared_elements"] == 0:
        return [f"mu = {mu}: no element has all its vertices usable by both methods; nothing to compare."]
    if r["method1_volume_cm3"] == 0 and r["method3_volume_cm3"] == 0:
        return [f"mu = {mu}: both regions are empty (method 1 0 cm^3, method 3 0 cm^3 under the {r['goal']} goal, "
                f"over {r['compared_elements']} compared elements): nothing to compare. Two empty regions agree on "
                "nothing; choose a design and sphere that the hand can hold."]
    verdict = "agree" if r["jaccard"] >= AGREE_JACCARD else "disagree"
    out.append(
        f"mu = {mu}: the regions {verdict} (Jaccard {fmt(r['jaccard'])}, {r['goal']} goal): method 1 "
        f"{fmt(r['method1_volume_cm3'])} cm^3, method 3 {fmt(r['method3_volume_cm3'])} cm^3, both "
        f"{fmt(r['both_volume_cm3'])} cm^3 over {r['compared_elements']} compared elements; method 3's precision "
        f"{fmt(r['precision'])} (share of its region that method 1 acquires), recall {fmt(r['recall'])} "
        "(share of method 1's region that it predicts)."
    )
    for key, label in (("method3_only", "method 3 acquires but method 1 does not"), ("method1_only", "method 1 acquires but method 3 does not")):
        w = r["where"][key]
        if w["volume_cm3"] <= 0:
            continue
        side, side_v = _largest(w["side_cm3"])
        band, band_v = _largest(w["height_cm3"])
        share = w["volume_cm3"] / max(r["method1_volume_cm3"] + r["method3_volume_cm3"] - r["both_volume_cm3"], 1e-300)
        text = (
            f"mu = {mu}: {fmt(w['volume_cm3'])} cm^3 ({fmt(100 * share, 3)}% of the union) {label}; "
            f"most of it {band} ({fmt(band_v)} cm^3) and on the side of {side} ({fmt(side_v)} cm^3), "
            f"mean position ({', '.join(fmt(v, 3) for v in w['mean_centroid_mm'])}) mm"
        )
        if w["goal_cm3"] > 0:
            text += f"; {fmt(w['goal_cm3'])} cm^3 of it is method 3's goal at the palm, in the region by definition"
        out.append(text + ".")
        if key == "method3_only":
            seen = {k: v for k, v in r["method3_only_vertex_outcomes"].items() if v}
            if seen:
                out.append(
                    f"mu = {mu}: at those elements' vertices method 1 ended "
                    + ", ".join(f"{k} {v}" for k, v in seen.items())
                    + " (starts)."
                )
    return out


def rest_findings(case: dict) -> list[str]:
    """Findings of the rest checks of one friction case (:mod:`handeval.methods.rest_checks`), from the summary."""
    checks = case.get("rest_checks")
    friction = float(case["friction"])
    mu = fmt(friction)
    if not checks:
        return [f"mu = {mu}: the rests were not checked."]
    out = []
    rests = [r for r in checks["method1_rests"] if r["along_palm_N"] is not None and r["status"] <= 2]
    if not checks["method1_rests"]:
        out.append(f"mu = {mu}: method 1 holds the sphere on the palm nowhere: no rest of method 1 to check.")
    elif not rests:
        out.append(f"mu = {mu}: method 3 has no usable point at method 1's {len(checks['method1_rests'])} rests "
                   "(infeasible starts or failed simulations).")
    else:
        share = np.array([r["along_palm_N"] / max(r["into_palm_N"], 1e-12) for r in rests])
        along = [r["along_palm_N"] for r in rests]
        text = (f"mu = {mu}: at method 1's {len(rests)} most common rests (where the free sphere lies still on the palm) "
                f"method 3's force along the palm is {fmt(min(along), 2)}–{fmt(max(along), 2)} N, median "
                f"{share_text(float(np.median(share)))} of the force into the palm")
        if friction > 0:
            inside = int(np.sum(share <= friction))
            text += (f"; it lies inside the friction cone (at most {share_text(friction)}), as a rest with friction needs, "
                     f"at {inside} of {len(rests)}.")
        else:
            text += ("; a frictionless rest has none (where it is large, the force depends on how the fingers got there, "
                     "e.g. fingers that meet while closing).")
        out.append(text)
    seats = checks["method3_seats"]
    if not seats:
        out.append(f"mu = {mu}: method 3's region has no stable seat at the palm to check.")
    else:
        what = "largest stable seat" if len(seats) == 1 else f"{len(seats)} largest stable seats"
        out.append(f"mu = {mu}: method 1 released at rest at method 3's {what} holds the sphere at "
                   f"{checks['seats_held']} of {len(seats)}.")
    return out


def share_text(value: float) -> str:
    """A share as a percentage with two significant digits, e.g. '0.05 %', '73 %'."""
    return f"{fmt(100 * value, 2)} %"


def pullout_findings(case: dict) -> list[str]:
    """Sentences on method 2 against method 3 for one friction case."""
    mu = fmt(case["friction"])
    rows = case["pullout"]
    pulled = [p for p in rows if p["status"] == 0 and np.isfinite(p["method3_max_restoring_N"])]
    if not pulled:
        statuses = sorted({PULL_STATUS_NAMES[p["status"]] for p in rows})
        return [f"mu = {mu}: no direction has both a pull-out force and a method 3 restoring force (method 2: {', '.join(statuses)})."]
    ratio = np.array([p["method3_max_restoring_N"] / p["pullout_force_N"] for p in pulled])
    lo, hi = AGREE_FORCE_RATIO
    inside = int(np.sum((ratio >= lo) & (ratio <= hi)))
    worst = pulled[int(np.argmax(np.abs(np.log(np.maximum(ratio, 1e-300)))))]
    return [
        f"mu = {mu}: method 3's largest restoring force / method 2's pull-out force: median {fmt(float(np.median(ratio)))}, "
        f"range {fmt(float(ratio.min()))} to {fmt(float(ratio.max()))} over {len(pulled)} directions; "
        f"{inside} of {len(pulled)} within {fmt(lo)}-{fmt(hi)}. Furthest apart: direction "
        f"({', '.join(fmt(v, 3) for v in worst['direction'])}), pull-out {fmt(worst['pullout_force_N'])} N against "
        f"{fmt(worst['method3_max_restoring_N'])} N."
    ]


def superposition_findings(sup: dict) -> list[str]:
    if sup["compared_points"] == 0:
        return ["No point has a usable force in both the whole-hand and the superposed field."]
    empty = sup["full_volume_m3"] == 0 and sup["superposed_volume_m3"] == 0
    text = (
        f"Whole hand against superposition: relative force difference median {fmt(sup['median_relative_difference'])}, "
        f"95th percentile {fmt(sup['p95_relative_difference'])} over {sup['compared_points']} points "
        f"(largest {fmt(sup['max_abs_difference_N'])} N); region volume {fmt(sup['full_volume_m3'] * 1e6)} cm^3 (whole hand) "
        f"against {fmt(sup['superposed_volume_m3'] * 1e6)} cm^3 (superposed), "
        + ("both regions empty: nothing to compare for the regions." if empty else f"Jaccard {fmt(sup['volume_jaccard'])}.")
    )
    cause = (
        "The fingers of this design touch each other when they close (handeval.methods.fingers_interfere), "
        "so superposition is not exact here."
        if sup["fingers_interfere"]
        else "The fingers of this design never touch each other, so the difference is interpolation and settling error."
    )
    return [text, cause]


def _case_panels(comparison, path: Path, height: float, draw) -> None:
    """One panel per friction case, ``draw(ax, case)`` in each, saved as PNG to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(comparison.cases)
    fig, axes = plt.subplots(1, n, figsize=(5.5 * n, height), squeeze=False)
    for ax, case in zip(axes[0], comparison.cases):
        draw(ax, case)
        ax.set_title(f"mu = {case.friction:g}")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _draw_regions(ax, case) -> None:
    """Element centroids (x-z projection) by which method acquires them."""
    r = case.regions
    c = r.centroids * 1e3
    groups = [
        (r.compared & ~r.method1 & ~r.method3, "neither", "0.85"),
        (r.method1 & r.method3, "both", "tab:green"),
        (r.method3 & ~r.method1, "method 3 only", "tab:orange"),
        (r.method1 & ~r.method3, "method 1 only", "tab:blue"),
    ]
    for mask, label, colour in groups:
        ax.scatter(c[mask, 0], c[mask, 2], s=12, c=colour, label=f"{label} ({int(mask.sum())})")
    ax.set_xlabel("element centroid x (mm)")
    ax.set_ylabel("z above the palm (mm)")


def regions_figure(comparison):
    """The two regions in 3-D, one interactive plotly scene per friction case: the element centroids (mm) of
    :func:`_draw_regions`, by which method acquires them."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    n = len(comparison.cases)
    fig = make_subplots(rows=1, cols=n, specs=[[{"type": "scene"}] * n],
                        subplot_titles=[f"mu = {case.friction:g}" for case in comparison.cases])  # fmt: skip
    colours = {"neither": "#bbbbbb", "both": "#2ca02c", "method 3 only": "#ff7f0e", "method 1 only": "#1f77b4"}
    for k, case in enumerate(comparison.cases):
        r = case.regions
        c = r.centroids * 1e3
        groups = (
            (r.compared & ~r.method1 & ~r.method3, "neither"),
            (r.method1 & r.method3, "both"),
            (r.method3 & ~r.method1, "method 3 only"),
            (r.method1 & ~r.method3, "method 1 only"),
        )
        for mask, label in groups:
            fig.add_trace(go.Scatter3d(x=c[mask, 0], y=c[mask, 1], z=c[mask, 2], mode="markers", legendgroup=label,
                                       name=f"{label}", showlegend=k == 0, opacity=0.35 if label == "neither" else 0.9,
                                       marker=dict(size=3, color=colours[label])), row=1, col=k + 1)  # fmt: skip
    fig.update_scenes(xaxis_title="x [mm]", yaxis_title="y [mm]", zaxis_title="z above the palm [mm]", aspectmode="data")
    fig.update_layout(height=550)
    return fig


def _draw_pullout(ax, case) -> None:
    """Pull-out force and largest method 3 restoring force per direction."""
    idx = np.arange(len(case.pullout.directions))
    ax.bar(idx - 0.2, case.pullout.pullout_force, 0.4, label="method 2: pull-out force")
    ax.bar(idx + 0.2, case.restoring.max_restoring, 0.4, label="method 3: largest restoring force")
    ax.set_xlabel("direction (0 = closest to the palm normal)")
    ax.set_ylabel("force (N)")


def _figure_superposition(comparison, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sup = comparison.superposition
    fig, (ax_h, ax_s) = plt.subplots(1, 2, figsize=(10, 4))
    rel = sup.relative_difference[np.isfinite(sup.relative_difference)]
    ax_h.hist(rel, bins=20)
    ax_h.set_xlabel("|F_full - F_superposed| / max(|F|)")
    ax_h.set_ylabel("points")
    full = np.linalg.norm(sup.full_force[sup.valid], axis=1)
    superposed = np.linalg.norm(sup.superposed_force[sup.valid], axis=1)
    ax_s.scatter(full, superposed, s=10)
    top = max(float(full.max(initial=0)), float(superposed.max(initial=0)), 1e-9)
    ax_s.plot([0, top], [0, top], "k--", lw=1)
    ax_s.set_xlabel("|F| whole hand (N)")
    ax_s.set_ylabel("|F| superposed (N)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def report_markdown(summary: dict) -> str:
    """The report text from the summary (see :meth:`Comparison.summary`)."""
    s = summary
    lines = [
        f"# Cross-validation of method 3: {s['design']}, sphere r = {fmt(s['object_radius_mm'])} mm",
        "",
        f"Resolution `{s['resolution']}`: {s['points']} hand points at {fmt(s['spacing_mm'])} mm; medium `{s['medium']}`; "
        + ("method 1 in its quasi-static mode (a viscous medium and a 4 s ramp: the limit method 3 describes; method 2 "
           f"in `{s['medium']}`). " if s.get("method1_mode") == "quasi-static" else "method 1 in that medium, its "
           "resolution's ramp. ") +
        f"Fingers touch at rest: {'yes' if s['fingers_touch_at_rest'] else 'no'}; "
        f"fingers touch while closing: {'yes' if s['superposition']['fingers_interfere'] else 'no'}.",
        "",
        "Method 1 (free object) and method 3 (fixed object, whole hand, no superposition) run on the same points; "
        "an element is acquired by method 1 when at least half its vertices are, and elements with a failed method 1 start "
        "or an invalid method 3 point are left out of the comparison.",
        "",
        "## 1. Method 1 region against method 3 region",
        "",
    ]
    rows = []
    for case in s["cases"]:
        r = case["regions"]
        rows.append([fmt(case["friction"]), fmt(r["method1_volume_cm3"]), fmt(r["method3_volume_cm3"]), fmt(r["both_volume_cm3"]),
                     fmt(r["jaccard"]), fmt(r["method3_only_volume_cm3"]), fmt(r["method1_only_volume_cm3"]),
                     str(r["compared_elements"]), str(r["excluded_method1_elements"]), str(r["excluded_method3_elements"])])  # fmt: skip
    lines += _table(
        ["mu", "method 1 (cm^3)", "method 3 (cm^3)", "both (cm^3)", "Jaccard", "method 3 only (cm^3)",
         "method 1 only (cm^3)", "compared", "left out (m1 failed)", "left out (m3 invalid)"], rows)  # fmt: skip
    lines += ["", f"Method 3's region under each goal (the table above uses the `{s['goal']}` goal; "
              "`stable`: paths that end at a stable rest against the palm, `paper`: the paper's disc at the palm, "
              "acquired by definition):", ""]
    rows = []
    for case in s["cases"]:
        for goal, r in case["regions_by_goal"].items():
            rows.append([fmt(case["friction"]), goal, fmt(r["method1_volume_cm3"]), fmt(r["method3_volume_cm3"]),
                         "nothing to compare" if r["nothing_to_compare"] else fmt(r["jaccard"]),
                         fmt(r["precision"]), fmt(r["recall"]), str(r["compared_elements"])])
    lines += _table(["mu", "goal", "method 1 (cm^3)", "method 3 (cm^3)", "Jaccard", "precision", "recall", "compared"], rows)
    lines += ["", "Method 1 outcomes per start, and flags:", ""]
    for case in s["cases"]:
        flags = {k: v for k, v in case["method1_flags"].items() if v}
        lines.append(f"- mu = {fmt(case['friction'])}: " + ", ".join(f"{k} {v}" for k, v in case["method1_outcomes"].items())
                     + ("; flags: " + ", ".join(f"{k} {v}" for k, v in flags.items()) if flags else ""))  # fmt: skip
    lines += ["", "Method 3 status per point at full actuation (whole hand):", ""]
    for case in s["cases"]:
        lines.append(f"- mu = {fmt(case['friction'])}: "
                     + ", ".join(f"{STATUS_NAMES[int(k)]} {v}" for k, v in case["method3_status"].items()))  # fmt: skip
    lines += ["", "![regions](regions.png)", "", "Findings:", ""]
    for case in s["cases"]:
        lines += [f"- {text}" for text in region_findings(case)]
    lines += ["", "### Rests checked by the other method", "",
              "Where method 1's free sphere comes to rest on the palm (its most common end points, 5 mm bins, raised to "
              "touch the palm), method 3's whole-hand force at full tension; and method 1 released at rest at method 3's "
              "largest stable seats (stable goal).", ""]
    rows = []
    for case in s["cases"]:
        checks = case.get("rest_checks") or {"method1_rests": [], "method3_seats": []}
        for r in checks["method1_rests"]:
            usable = r["along_palm_N"] is not None and r["status"] <= 2  # a failed point's force is no data
            rows.append([fmt(case["friction"]), "method 1 rest", ", ".join(fmt(v, 3) for v in r["position_mm"]),
                         f"{fmt(r['weight'])} start{'' if r['weight'] == 1 else 's'}", fmt(r["along_palm_N"]) if usable else "-",
                         fmt(r["into_palm_N"]) if usable else "-", STATUS_NAMES[r["status"]], "-"])
        for r in checks["method3_seats"]:
            rows.append([fmt(case["friction"]), "method 3 seat", ", ".join(fmt(v, 3) for v in r["position_mm"]),
                         f"basin {fmt(r['weight'] * 1e6)} cm^3", "-", "-", "-",
                         r["outcome"] + (", at rest on the palm" if r["held_on_palm"] else "")])
    if rows:
        lines += _table(["mu", "rest", "position (mm)", "weight", "method 3 along the palm (N)", "method 3 into the palm (N)",
                         "method 3 status", "method 1 released there"], rows)
        lines += [""]
    lines += ["Findings:", ""]
    for case in s["cases"]:
        lines += [f"- {text}" for text in rest_findings(case)]
    lines += ["", "## 2. Method 2 pull-out force beside method 3 restoring force", "",
              "Method 3's restoring force along a direction d is the largest -F3 . d met on the ray from method 2's "
              "grasp position along d (the method 3 field interpolated on its grid).", ""]  # fmt: skip
    rows = []
    for case in s["cases"]:
        for i, p in enumerate(case["pullout"]):
            rows.append([fmt(case["friction"]), str(i), ", ".join(fmt(v, 3) for v in p["direction"]), fmt(p["pullout_force_N"]),
                         PULL_STATUS_NAMES[p["status"]], ", ".join(flag_names(p["flags"])) or "-",
                         fmt(p["method3_max_restoring_N"]), fmt(p["method3_at_mm"])])  # fmt: skip
    lines += _table(["mu", "#", "direction", "pull-out (N)", "status", "flags", "method 3 restoring (N)", "at (mm)"], rows)
    lines += ["", "![pull-out](pullout.png)", ""]
    lines += ["Force-displacement curves: " + ", ".join(f"[mu = {fmt(c['friction'])}](pullout_curves_mu{c['friction']:g}.png)" for c in s["cases"]), ""]
    lines += ["Findings:", ""]
    for case in s["cases"]:
        lines += [f"- {text}" for text in pullout_findings(case)]
    sup = s["superposition"]
    lines += ["", "## 3. Whole hand against superposition (frictionless)", "",
              f"One finger's field on {sup['finger_points']} finger-frame points, superposed onto the hand points.", ""]  # fmt: skip
    lines += _table(
        ["median rel. diff.", "95th pct rel. diff.", "max diff (N)", "volume whole hand (cm^3)", "volume superposed (cm^3)",
         "volume difference", "Jaccard", "compared points"],
        [[fmt(sup["median_relative_difference"]), fmt(sup["p95_relative_difference"]), fmt(sup["max_abs_difference_N"]),
          fmt(sup["full_volume_m3"] * 1e6), fmt(sup["superposed_volume_m3"] * 1e6), fmt(sup["volume_difference"]),
          fmt(sup["volume_jaccard"]), str(sup["compared_points"])]],
    )  # fmt: skip
    lines += ["", "![superposition](superposition.png)", "", "Findings:", ""]
    lines += [f"- {text}" for text in superposition_findings(sup)]
    lines += ["", "## Cost", ""]
    lines += _table(["stage", "seconds"], [[k, fmt(v)] for k, v in s["seconds"].items()])
    lines += ["", "Data: `summary.json` (every number above) and `data/*.nc` (method 1 and 2 results, method 3 fields).", ""]
    return "\n".join(lines)


def write_report(comparison, folder: "str | Path") -> Path:
    """Save the comparison's data, figures and ``report.md`` under ``folder``; returns the report path."""
    import json

    folder = Path(folder)
    comparison.save(folder)
    summary = json.loads((folder / "summary.json").read_text())
    _case_panels(comparison, folder / "regions.png", 4.5, _draw_regions)
    _case_panels(comparison, folder / "pullout.png", 4.0, _draw_pullout)
    _figure_superposition(comparison, folder / "superposition.png")
    import matplotlib.pyplot as plt

    for case in comparison.cases:
        fig = case.pullout.plot(folder / f"pullout_curves_mu{case.friction:g}.png")
        plt.close(fig)
    path = folder / "report.md"
    path.write_text(report_markdown(summary))
    return path
