"""The Markdown report of ``handeval readings``: which reading of the paper reproduces which finding.

Every number in it is formatted from the data passed in (the findings of each
reading's own results, :func:`handeval.report.findings.paper_findings`), never typed.
"""

from __future__ import annotations

import math
import platform
import time
from pathlib import Path
from typing import Any


def _verdict(data: dict[str, Any]) -> str:
    """A finding's verdict (:func:`handeval.report.findings.verdict`): agrees, disagrees or box only."""
    from handeval.report.findings import verdict

    return verdict(data)


def _s(value: float) -> str:
    return "-" if value is None or math.isnan(value) else f"{value:g}"


def write_readings_report(path: Path, data: dict[str, Any]) -> Path:
    """Write ``report.md`` from :func:`handeval.analysis.readings_run.run_readings`'s data; returns its path."""
    lines: list[str] = []
    add = lines.append
    settings = data["settings"]
    findings = data["findings"]
    titles = data["finding_titles"]
    add("# Readings of the paper: which one reproduces its findings")
    add("")
    add(f"Resolution `{data['resolution']}`: finger field grid {settings['finger_spacing_mm']:g} mm, hand points "
        f"{settings['hand_spacing_mm']:g} mm, {settings['tendon_levels']} tendon levels; theta "
        f"{', '.join(f'{t:g}' for t in settings['thetas_deg'])} deg; spacing s "
        f"{', '.join(f'{s:g}' for s in settings['spacings_mm'])} mm (past the paper's 0-70 mm, so that the best "
        f"spacing is bracketed). Goals: {', '.join(data['goals'])}. Run on {platform.node()} "
        f"({platform.machine()}), {time.strftime('%Y-%m-%d')}, in {data['timings'].get('total', math.nan):.0f} s. "
        "Every verdict is computed from that reading's own results with the rules of `handeval.report.findings` "
        "(the same as `handeval paper`).")
    add("")
    add("## The readings")
    add("")
    add("| reading | what it changes | why |")
    add("| --- | --- | --- |")
    for r in data["readings"]:
        add(f"| `{r.name}` | {r.changes} | {r.why} |")
    add("")
    add("## Verdicts")
    add("")
    add("| reading | goal | " + " | ".join(titles[f] for f in findings) + " | agree |")
    add("| --- | --- | " + " | ".join("---" for _ in findings) + " | --- |")
    for v in data["verdicts"]:
        cells = [_verdict(v["findings"][f]) for f in findings]
        add(f"| `{v['reading']}` | {v['goal']} | " + " | ".join(cells) + f" | {v['agrees']} of {len(findings)} |")
    add("")
    add("The numbers behind each verdict:")
    add("")
    for v in data["verdicts"]:
        add(f"- **{v['variant']}**")
        for f in findings:
            add(f"  - {titles[f]}: {_verdict(v['findings'][f])}. {v['evidence'][f]}")
    add("")
    add("## Best spacing per radius")
    add("")
    add("The spacing with the largest volume averaged over the orientations (mm; `-`: every region of that radius "
        "is empty). A best s at the end of the sweep "
        f"({settings['spacings_mm'][-1]:g} mm) means the optimum lies beyond it.")
    add("")
    radii = sorted({float(r) for v in data["verdicts"] for r in v["findings"]["spacing"]["per_radius"]})
    add("| reading | goal | " + " | ".join(f"r {r:g} mm" for r in radii) + " | overall |")
    add("| --- | --- | " + " | ".join("---" for _ in radii) + " | --- |")
    for v in data["verdicts"]:
        per = v["findings"]["spacing"]["per_radius"]
        overall = v["findings"]["spacing"]["overall"]
        cells = [_s(per[r]["best_s_mm"]) if r in per else "" for r in radii]
        add(f"| `{v['reading']}` | {v['goal']} | " + " | ".join(cells)
            + f" | {_s(overall['best_s_mm']) if overall else '-'} |")
    add("")
    best = data["best"]
    add("## The reading that agrees best")
    add("")
    add(f"**{best['variant']}** agrees with {best['agrees']} of {len(findings)} findings (the first such reading in "
        f"the table's order). Its figures (Figs. 7-9), results and a full paper-style report are in "
        f"`{data['best_folder']}/`: `{data['best_folder']}/fig9_volume_curves.png`, "
        f"`{data['best_folder']}/fig8_regions.png`, `{data['best_folder']}/fig7_force_fields.png`, "
        f"`{data['best_folder']}/report.md`.")
    add("")
    add(f"![Fig. 9 of the best reading]({data['best_folder']}/fig9_volume_curves.png)")
    add("")
    add("## Confirmation at a finer resolution")
    add("")
    agreeing = data.get("to_confirm", [])
    if data["confirm"] is None:
        add("Not run. The readings that agree with at least one finding ("
            f"{', '.join(f'`{n}`' for n in agreeing) or 'none'}) are confirmed with "
            f"`handeval readings -o DIR --resolution {data['resolution']} --confirm fine"
            + (f" --only {','.join(agreeing)}`" if agreeing else "`")
            + " (`--only` names fewer; with the same store the first resolution is not simulated again).")
    else:
        flips = [c for c in data["confirmation"] if c["flips"]]
        confirmed = list(dict.fromkeys(c["reading"] for c in data["confirmation"]))
        add(f"The readings of this run that agree with at least one finding "
            f"({', '.join(f'`{n}`' for n in confirmed) or 'none'}) ran again at `{data['confirm']}`. "
            f"{len(flips)} of {len(data['confirmation'])} verdicts flip"
            + (": " + "; ".join(f"`{c['reading']}`, {c['goal']} goal, {titles[c['finding']]}: "
                                f"{c[data['resolution']]} at {data['resolution']}, "
                                f"{c[data['confirm']]} at {data['confirm']}" for c in flips) + "." if flips else "."))
        add("")
        add(f"| reading | goal | finding | {data['resolution']} | {data['confirm']} | numbers at {data['resolution']} | "
            f"numbers at {data['confirm']} |")
        add("| --- | --- | --- | --- | --- | --- | --- |")
        for c in data["confirmation"]:
            flip = " **(flips)**" if c["flips"] else ""
            add(f"| `{c['reading']}` | {c['goal']} | {titles[c['finding']]} | {c[data['resolution']]} | "
                f"{c[data['confirm']]}{flip} | {c['evidence_' + data['resolution']]} | "
                f"{c['evidence_' + data['confirm']]} |")
    add("")
    add("## Work done")
    add("")
    add("| reading | fields | layouts | hand points | seconds |")
    add("| --- | --- | --- | --- | --- |")
    for r in data["readings"]:
        add(f"| `{r.name}` | {settings['fields'][r.name]} | {settings['layouts'][r.name]} | "
            f"{settings['hand_points'][r.name]} | {data['timings'].get(r.name, math.nan):.1f} |")
    add("")
    for name, stages in settings["field_stages"].items():
        for stage in stages:
            shared = " (shared with an earlier reading, or an earlier run)" if stage["points_cached"] else ""
            add(f"- `{name}`, stage `{stage['name']}`: {stage['points_computed']} computed, "
                f"{stage['points_cached']} taken from the store{shared}.")
    extra = {k: v for k, v in data["timings"].items() if k not in {r.name for r in data["readings"]}}
    if extra:
        add("")
        add("Other stages: " + ", ".join(f"{k} {v:.1f} s" for k, v in extra.items()) + ".")
    path.write_text("\n".join(lines) + "\n")
    return path


__all__ = ["write_readings_report"]
