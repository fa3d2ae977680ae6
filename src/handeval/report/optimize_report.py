"""The outputs of ``handeval optimize``: trials table, best design, figures and the report.

Every number in ``report.md`` is computed here from the search and
confirmation results passed in (the same data ``trials.csv`` holds).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from handeval.report.table import write_csv

DEG = math.pi / 180.0


def trial_rows(problem: Any, results: Sequence[Any]) -> list[dict[str, Any]]:
    """One row per trial of each search (the search's own sampler first, then the random baseline)."""
    rows = []
    for result in results:
        best = result.best_so_far()
        wall = result.wall_times()
        for t, b, w in zip(result.trials, best, wall):
            row: dict[str, Any] = {"search": result.name, "sampler": result.sampler, "trial": t.number,
                                   "feasible": "yes" if t.feasible else "no", "objective": t.value, "best_so_far": b,
                                   "wall_s": w}
            for p in problem.parameters:
                value = t.params.get(p.path, math.nan)
                row[p.column] = p.display(value)
            for r in problem.objective.radii:
                row[f"volume r={r * 1e3:g} mm [cm^3]"] = t.volumes.get(r, math.nan) * 1e6
            row.update(layouts=t.layouts, batch=t.batch, batch_s=t.batch_s, reason=t.reason)
            rows.append(row)
    return rows


def convergence_figure(out_dir: Path, results: Sequence[Any]) -> Path:
    """Best objective so far against trials and against evaluation wall time, one line per search."""
    from handeval.report.figures import _pyplot

    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for result in results:
        best = np.array(result.best_so_far(), dtype=float)
        trials = np.arange(1, len(best) + 1)
        axes[0].step(trials, best, where="post", label=f"{result.sampler} ({result.name})")
        axes[1].step(result.wall_times(), best, where="post", label=result.sampler)
    axes[0].set_xlabel("trials")
    axes[1].set_xlabel("evaluation wall time [s]")
    for ax in axes:
        ax.set_ylabel("best objective so far")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    path = out_dir / "convergence.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def slices_figure(out_dir: Path, problem: Any, result: Any) -> Path:
    """The objective of every trial against each parameter (infeasible trials as crosses at the bottom)."""
    from handeval.report.figures import _pyplot

    plt = _pyplot()
    n = len(problem.parameters)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.3 * rows), squeeze=False)
    values = np.array([t.value for t in result.trials], dtype=float)
    feasible = np.array([t.feasible for t in result.trials], dtype=bool)
    floor = np.nanmin(values) if np.any(feasible) else 0.0
    for k, p in enumerate(problem.parameters):
        ax = axes[k // cols][k % cols]
        x: Any = [p.display(t.params.get(p.path, math.nan)) for t in result.trials]
        if p.choices is not None and isinstance(p.choices[0], str):
            codes = {c: i for i, c in enumerate(p.choices)}
            x = [codes.get(v, math.nan) for v in x]
            ax.set_xticks(range(len(p.choices)), p.choices)
        x = np.array(x, dtype=float)
        ax.scatter(x[feasible], values[feasible], s=14, c=np.flatnonzero(feasible), cmap="viridis")
        if np.any(~feasible):
            ax.scatter(x[~feasible], np.full((~feasible).sum(), floor), marker="x", color="red", s=14, label="infeasible")
            ax.legend(fontsize=7)
        ax.set_xlabel(p.column)
        ax.set_ylabel("objective")
        ax.grid(alpha=0.3)
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].axis("off")
    fig.tight_layout()
    path = out_dir / "parameter_slices.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def region_panels(panels: Sequence[tuple[str, Any, Any]]) -> list[tuple[str, Any, list[np.ndarray]]]:
    """Fig. 8 panels (title, Region, the fingers' rest parts) of (title, Region, design)."""
    from handeval.design.layout import finger_transforms
    from handeval.report.figures import finger_rest_parts

    return [(title, region, finger_rest_parts(design, finger_transforms(design))) for title, region, design in panels]


def region_figure(out_dir: Path, panels: Sequence[tuple[str, Any, list[np.ndarray]]]) -> Path:
    """The winner's region beside the baseline's, ``regions.png`` (Fig. 8's drawing)."""
    from handeval.report.figures import fig8

    png = fig8(out_dir, panels)[0]
    target = out_dir / "regions.png"
    png.replace(target)
    return target


def _fmt(value: float, digits: int = 4) -> str:
    return "n/a" if value is None or not math.isfinite(value) else f"{value:.{digits}g}"


def _layout_text(design: Any) -> str:
    from handeval.study.sweep import paper_layout_of

    layout = paper_layout_of(design)
    if layout is None:
        return ", ".join(f"{p.angle / DEG:.4g} deg at {p.spacing * 1e3:.4g} mm" for p in design.fingers)
    return f"theta {layout[0] / DEG:.4g} deg, s {layout[1] * 1e3:.4g} mm"


def normalisation_text(problem: Any, reference: dict[float, float]) -> str:
    """What each volume was divided by, in words (``reference``: the search's, by radius)."""
    from handeval.optimize.search import normalisation_used

    if normalisation_used(problem, reference) == "base":
        return "each divided by the base design's volume (its file layout, at the search resolution)"
    if problem.objective.normalise == "base":
        return ("each divided by the sphere's volume (`normalise = \"base\"` asked for the base design's, but its region "
                "is empty for at least one sphere at the search resolution, where that ratio is undefined)")
    return "each divided by the sphere's volume"


def report_markdown(problem: Any, results: Sequence[Any], confirmation: Any, stage_rows: Sequence[dict[str, Any]],
                    timings: dict[str, float], figures: Sequence[str]) -> str:
    """The report's Markdown (every number from the arguments)."""
    main = results[0]
    lines = [f"# Design optimisation: {problem.name}", ""]
    o, s = problem.objective, problem.search
    radii = ", ".join(f"{r * 1e3:g}" for r in o.radii)
    lines += [
        f"Base design `{problem.design.name}`; {len(problem.parameters)} parameters; objective: {o.combine} of the "
        f"region volumes for spheres of {radii} mm (weights {', '.join(f'{w:g}' for w in o.weights)}), "
        f"{normalisation_text(problem, main.reference)}; goal `{o.goal}`. Search: "
        f"{s.sampler}, seed {s.seed}, {s.trials} trials in batches of {s.parallel}, at `{s.resolution.name}` resolution"
        f"{'; an inner layout search of ' + str(s.inner_trials) + ' layouts per finger design' if problem.nested else ''}.",
        "",
        "## Parameters",
        "",
        "| parameter | range |",
        "| --- | --- |",
    ]
    for p in problem.parameters:
        if p.choices is not None:
            rng = ", ".join(str(p.display(c)) if isinstance(c, str) else f"{p.display(c):.4g}" for c in p.choices)
        else:
            rng = f"{p.display(p.low):.4g} to {p.display(p.high):.4g} {p.unit}" + (
                f", step {p.display(p.step) if p.step else 0:.4g}" if p.step else "")
        lines.append(f"| `{p.path}` | {rng} |")
    lines += ["", "## Search", "", "| search | sampler | trials | feasible | infeasible | best objective | at trial | layouts evaluated | evaluation wall time [s] |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in results:
        best = r.best
        feasible = sum(t.feasible for t in r.trials)
        wall = r.wall_times()[-1] if r.trials else 0.0
        lines.append(f"| {r.name} | {r.sampler} | {len(r.trials)} | {feasible} | {len(r.trials) - feasible} | "
                     f"{_fmt(best.value if best else math.nan)} | {best.number if best else 'n/a'} | "
                     f"{sum(t.layouts for t in r.trials)} | {wall:.1f} |")
    reasons: dict[str, int] = {}
    for t in main.trials:
        if not t.feasible:
            key = t.reason.split("(")[0].strip()
            reasons[key] = reasons.get(key, 0) + 1
    if reasons:
        lines += ["", "Infeasible trials (never scored, never the best): " +
                  "; ".join(f"{k}: {v}" for k, v in sorted(reasons.items())) + "."]
    best = main.best
    if best is not None:
        lines += ["", f"Best trial of the search: {best.number}, objective {_fmt(best.value)}:", ""]
        for p in problem.parameters:
            value = best.params.get(p.path)
            lines.append(f"- `{p.path}` = {value if isinstance(value, str) else _fmt(p.display(value))} {p.unit}".rstrip())
    if confirmation is not None:
        c = confirmation
        lines += ["", f"## Confirmation at `{c.resolution}` resolution ({c.hand_points} hand points)", "",
                  f"| design | search objective | superposition (mean of {problem.search.confirm_rotations} rotations) | "
                  "sd / mean over the rotations | whole-hand field | confirmed |",
                  "| --- | --- | --- | --- | --- | --- |"]
        for cand in [*c.candidates, c.baseline]:
            spread = cand.rotation_spread
            if cand.whole_hand is None:
                whole = "not computed"
            elif cand.whole_hand_confirms:
                whole = _fmt(cand.whole_hand_value)
            else:
                scope = ", near the superposed region" if cand.whole_hand_scope == "region" else ""
                whole = (f"{_fmt(cand.whole_hand_value)} at `{cand.whole_hand_resolution}`{scope}, "
                         f"{cand.whole_hand_points} points simulated"
                         f"{'' if cand.whole_hand_converged else ' (the region still reaches the seam: not converged)'}"
                         " (superposition there, 0 deg: "
                         f"{_fmt(cand.whole_hand_superposed_value)})")
            lines.append(f"| {cand.label} | {_fmt(cand.search_value)} | {_fmt(cand.superposed_value)} | "
                         f"{f'{spread:.0%}' if math.isfinite(spread) else '-'} | {whole} | "
                         f"{_fmt(cand.confirmed_value)} |")
        scope = problem.search.whole_hand_scope
        if c.whole_hand_resolution is not None and c.top is not None and c.top.whole_hand_scope == "region":
            lines += ["", f"The whole-hand field (one alignment) of the top candidate and the baseline is simulated at "
                      f"`{c.whole_hand_resolution}` resolution on each one's superposed region and the points within "
                      f"{_margin_text(problem, c)} of it, the superposition elsewhere (`whole_hand_scope = \"region\"`), "
                      "the simulated set grown until the region found keeps that margin from the rest: how much of the "
                      "superposed region the whole hand keeps. The confirmed value is the superposed one."]
        elif c.whole_hand_resolution is not None and c.whole_hand_resolution != c.resolution:
            lines += ["", f"The confirmation grid has {c.hand_points} hand points, more than `whole_hand_max_points` = "
                      f"{problem.search.whole_hand_max_points}: the whole-hand field is computed at the search resolution "
                      f"(`{c.whole_hand_resolution}`, {c.whole_hand_points} hand points, one alignment) for the top "
                      "candidate and the baseline, beside their superposition there; the confirmed value is the superposed one."]
        elif c.whole_hand_resolution is None and problem.search.whole_hand:
            lines += ["", f"The whole-hand field was not computed (scope `{scope}`)."]
        lines += ["", "Region volumes at the confirmation resolution [cm^3] (confirmed method):", "",
                  "| design | " + " | ".join(f"r = {r * 1e3:g} mm" for r in o.radii) + " |",
                  "| --- |" + " --- |" * len(o.radii)]
        for cand in [*c.candidates, c.baseline]:
            vol = cand.confirmed_volumes
            lines.append(f"| {cand.label} | " + " | ".join(_fmt(vol[r] * 1e6) for r in o.radii) + " |")
        if c.direct is not None:
            d = c.direct
            if d.get("starts") == "region":
                lines += ["", f"Direct test (method 1, r = {d['radius_m'] * 1e3:g} mm) at up to {d['samples']} starts drawn "
                          "from each design's method 3 region (element centroids, in proportion to volume): the share "
                          "acquired times the region's volume is the directly confirmed volume.", "",
                          "| design | starts | acquired | failed | acquired share | method 3's region [cm^3] | "
                          "confirmed by method 1 [cm^3] |", "| --- | --- | --- | --- | --- | --- | --- |"]
                for who in [w for w in ("candidate", "baseline") if w in d]:
                    x = d[who]
                    share = f"{x['fraction']:.0%}" if math.isfinite(x["fraction"]) else "-"
                    lines.append(f"| {x['design']} | {x['starts']} | {x['acquired']} | {x['failed']} | {share} | "
                                 f"{_fmt(x['method3_volume_m3'] * 1e6)} | {_fmt(x['volume_m3'] * 1e6)} "
                                 f"± {_fmt(x['stderr_m3'] * 1e6)} |")
            else:
                lines += ["", f"Direct test (method 1, r = {d['radius_m'] * 1e3:g} mm, starts every "
                          f"{d['spacing_m'] * 1e3:g} mm; starts beyond every finger's reach are not simulated: missed):", "",
                          "| design | starts (simulated) | acquired | failed | acquired volume [cm^3] | method 3's region [cm^3] |",
                          "| --- | --- | --- | --- | --- | --- |"]
                for who in [w for w in ("candidate", "baseline") if w in d]:
                    x = d[who]
                    lines.append(f"| {x['design']} | {x['starts']} ({x['simulated']}) | {x['acquired']} | {x['failed']} | "
                                 f"{_fmt(x['volume_m3'] * 1e6)} | {_fmt(x['method3_volume_m3'] * 1e6)} |")
        lines += [""]
        lines += [f"- {m}" for m in c.demotions] or ["- No candidate was demoted."]
        lines += verdict_markdown(c)
    lines += ["", "## Figures", ""] + [f"![{name}]({name})" for name in figures]
    lines += ["", "## Cost", "", "| stage | wall [s] | computed | from the store | flagged |", "| --- | --- | --- | --- | --- |"]
    merged: dict[str, list[float]] = {}
    for row in stage_rows:
        entry = merged.setdefault(row["name"], [0.0, 0, 0, 0])
        entry[0] += row["wall_s"]
        entry[1] += row["points_computed"]
        entry[2] += row["points_cached"]
        entry[3] += row.get("flagged_points", 0)
    for name, (wall, computed, cached, flagged) in merged.items():
        lines.append(f"| {name} | {wall:.1f} | {int(computed)} | {int(cached)} | {int(flagged)} |")
    lines += ["", "Wall time: " + ", ".join(f"{k} {v:.1f} s" for k, v in timings.items()) + "."]
    lines += ["", "Reproduce: `handeval optimize FILE -o DIR` (same file, same seed: the same trials; rerun after an "
              "interruption resumes from `optuna.journal`). `best_design.toml` runs in `handeval model`, "
              "`handeval compare` and `handeval paper --design` (the paper's Analysis II on it), and "
              "`best_study.toml` is that sweep as a study file (`handeval study`).", ""]
    return "\n".join(lines)


def _margin_text(problem: Any, confirmation: Any) -> str:
    from handeval.optimize.problem import resolution

    margin = problem.search.whole_hand_margin
    if margin is None:
        margin = 2 * resolution(confirmation.whole_hand_resolution, "search.resolution").hand_spacing
    return f"{margin * 1e3:g} mm"


def verdict_markdown(confirmation: Any) -> list[str]:
    """The verdict section: the verdict in bold, a table of its checks, and what ``best_design.toml`` is."""
    from handeval.optimize.verdict import CONFIRMED, INCONCLUSIVE

    c, v = confirmation, confirmation.verdict
    lines = ["", "## Verdict", ""]
    if v is None or c.top is None:
        return lines + [f"**No confirmed gain**: no feasible candidate; `best_design.toml` is the baseline, {c.baseline.label}."]
    lines += [f"Top candidate: {c.top.label} ({_layout_text(c.top.design)}); baseline: {c.baseline.label}.", "",
              "| check | how | top candidate | baseline | says |", "| --- | --- | --- | --- | --- |"]
    for check in v.checks:
        scale = 1e6 if check.unit == "cm^3" else 1.0
        def show(value: float, se: float) -> str:
            text = _fmt(value * scale)
            return text + (f" ± {_fmt(se * scale, 2)}" if math.isfinite(se) else "") + (f" {check.unit}" if check.unit else "")
        says = {"candidate": c.top.label, "baseline": "the baseline"}.get(check.outcome, check.outcome)
        lines.append(f"| {check.name} | {check.how} | {show(check.candidate, check.candidate_se)} | "
                     f"{show(check.baseline, check.baseline_se)} | {says} |")
    gain = c.top.confirmed_value / c.baseline.confirmed_value - 1 if c.baseline.confirmed_value > 0 else math.nan
    gain_text = f"{gain * 100:+.1f} %" if math.isfinite(gain) else "the baseline's region is empty"
    lines.append("")
    if v.status == CONFIRMED:
        lines.append(f"**Verdict: confirmed gain.** {c.top.label}: confirmed objective {_fmt(c.top.confirmed_value)} "
                     f"against the baseline's {_fmt(c.baseline.confirmed_value)} ({gain_text}); every check that "
                     "decides says so. `best_design.toml` is this design.")
    elif v.status == INCONCLUSIVE:
        lines.append("**Verdict: inconclusive.** The checks disagree (or none decides): "
                     + "; ".join(v.check_lines()) + ". No gain is confirmed, so `best_design.toml` is the baseline, "
                     f"{c.baseline.label}; the top candidate is `candidate_design.toml`.")
    else:
        lines.append("**Verdict: no confirmed gain.** " + "; ".join(v.check_lines()) + ". `best_design.toml` is the "
                     f"baseline, {c.baseline.label}, confirmed objective {_fmt(c.baseline.confirmed_value)}; the top "
                     "candidate is `candidate_design.toml`.")
    return lines


def verdict_json(confirmation: Any) -> dict[str, Any]:
    """``verdict.json``: the verdict, its checks, and the files of the result and the candidate."""
    from handeval.optimize.verdict import CONFIRMED, NO_GAIN

    c = confirmation
    out = c.verdict.to_dict() if c.verdict is not None else {"verdict": NO_GAIN, "candidate": None, "checks": []}
    out["candidate_trial"] = c.top.trial if c.top is not None else None
    out["baseline_design"] = c.baseline.label
    out["best_design"] = "best_design.toml"
    out["best_design_is"] = "candidate" if out["verdict"] == CONFIRMED else "baseline"
    out["candidate_design"] = "candidate_design.toml" if c.top is not None and out["verdict"] != CONFIRMED else None
    return out


def best_study_toml(design_file: str, radii: Sequence[float]) -> str:
    """A study file that runs the paper's Analysis II sweep on ``design_file``."""
    return (
        "# The paper's Analysis II layout sweep on the optimised design (handeval study best_study.toml -o DIR)\n"
        'name = "best_design_analysis2"\n\n[[series]]\nname = "best"\n'
        f'design = "{design_file}"\n'
        f'object_radii = "{", ".join(f"{r * 1e3:g}" for r in radii)} mm"\n'
        '[series.vary]\n"layout.theta" = "100, 120, 140, 160 deg"\n"layout.spacing" = "0:70:10 mm"\n'
    )


def write_optimize_outputs(out_dir: str | Path, problem: Any, results: Sequence[Any], confirmation: Any,
                           region_panel_inputs: Sequence[tuple[str, Any, Any]], stage_rows: Sequence[dict[str, Any]],
                           timings: dict[str, float]) -> list[Path]:
    """Write ``best_design.toml``, ``best_study.toml``, ``trials.csv``, the figures, ``report.md`` and ``report.html``.

    ``region_panel_inputs``: (title, Region, design) of the winner and the baseline.
    """
    from handeval.optimize.problem import design_with

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    if confirmation is not None:
        best_design = confirmation.winner.design
    elif results[0].best is not None:
        best_design = design_with(problem.design, dict(results[0].best.params))
    else:
        best_design = problem.design
    best_design = best_design.replace(name=f"{problem.name}_best", object_radii=problem.objective.radii)
    (out / "best_design.toml").write_text(best_design.to_toml())
    (out / "best_study.toml").write_text(best_study_toml("best_design.toml", problem.objective.radii))
    files += [out / "best_design.toml", out / "best_study.toml"]
    (out / "candidate_design.toml").unlink(missing_ok=True)
    if confirmation is not None:
        import json

        verdict = verdict_json(confirmation)
        if verdict["candidate_design"] is not None:
            candidate = confirmation.top.design.replace(name=f"{problem.name}_candidate",
                                                        object_radii=problem.objective.radii)
            (out / "candidate_design.toml").write_text(candidate.to_toml())
            files.append(out / "candidate_design.toml")
        (out / "verdict.json").write_text(json.dumps(verdict, indent=2) + "\n")
        files.append(out / "verdict.json")
    files.append(write_csv(trial_rows(problem, results), out / "trials.csv"))
    figures = [convergence_figure(out, results), slices_figure(out, problem, results[0])]
    panels = region_panels(region_panel_inputs) if region_panel_inputs else []
    if panels:
        figures.append(region_figure(out, panels))
    files += figures
    markdown = report_markdown(problem, results, confirmation, stage_rows, timings, [f.name for f in figures])
    (out / "report.md").write_text(markdown)
    files.append(out / "report.md")
    files.append(write_html(out, f"Design optimisation: {problem.name}", markdown, panels))
    return files


def write_html(out: Path, title: str, markdown: str, panels: Sequence[tuple[str, Any, list[np.ndarray]]]) -> Path:
    """``report.html``: the Markdown (its images) and the regions as an interactive figure."""
    from handeval.report.figures import fig8_figure
    from handeval.report.html import ReportFigure, write_html_report

    figures = [ReportFigure(fig8_figure(panels), "The winner's region beside the baseline's (interactive).")] if panels else []
    return write_html_report(out, title=title, markdown=markdown, figures=figures, figures_title="Interactive figures")
