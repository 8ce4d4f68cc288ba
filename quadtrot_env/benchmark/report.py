"""``report.md`` and a self-contained ``report.html`` (plots inline as base64 PNG) from the scores.

Plots: per-metric bars of every policy against the ladder, cell by cell (pass rate, fall rate,
RMS tilt, tracking error); the frontiers (``full``); a tracking trace (commanded and measured
forward velocity and yaw rate of the joystick's first seed) and a gait diagram (each foot's
contact, from MuJoCo's contact list, over the last seconds of the paper protocol's first seed), for
the policies this run computed. Every number comes from ``scores.json``.
"""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path
from typing import Any

import numpy as np

from quadtrot_env.constants import LEG_NAMES

BAR_METRICS = (
    ("pass_rate", "pass rate (cell floor)"),
    ("fall_rate", "fall rate"),
    ("rms_attitude_deg", "RMS tilt (deg)"),
    ("tracking_error_mps", "tracking error (m/s)"),
)
TABLE_COLUMNS = ("pass", "falls", "trots", "RMS tilt (deg)", "tracking error (m/s)")


def _png(fig: Any) -> bytes:
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    return buffer.getvalue()


def _figure(*args: Any, **kwargs: Any) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(*args, **kwargs)


def bars(scores: dict[str, Any]) -> bytes:
    """Per-metric bars: one group per cell, one bar per policy."""
    cells = [c["name"] for c in scores["suite"]["cells"]]
    names = list(scores["policies"])
    fig, axes = _figure(len(BAR_METRICS), 1, figsize=(max(8, 0.7 * len(cells) * len(names) / 2), 10), sharex=True)
    x = np.arange(len(cells))
    width = 0.8 / len(names)
    for ax, (metric, label) in zip(axes, BAR_METRICS, strict=True):
        for k, name in enumerate(names):
            values = [scores["policies"][name]["cells"][c][metric] for c in cells]
            ax.bar(x + (k - (len(names) - 1) / 2) * width, values, width, label=name)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    axes[-1].set_xticks(x, cells, rotation=35, ha="right")
    axes[0].legend(ncol=len(names), fontsize=8)
    fig.suptitle(f"{scores['suite']['name']} {scores['suite']['version']}: per cell, mean over its seeds")
    fig.tight_layout()
    return _png(fig)


def frontier_plot(scores: dict[str, Any]) -> bytes | None:
    """Horizontal bars: each axis's frontier (fraction of the axis), one bar per policy."""
    if not scores["suite"]["frontier"]:
        return None
    axes_names = list(scores["suite"]["frontier"]["axes"])
    names = list(scores["policies"])
    fig, ax = _figure(figsize=(8, 0.5 * len(axes_names) * max(1, len(names) / 2) + 1))
    y = np.arange(len(axes_names))
    height = 0.8 / len(names)
    for k, name in enumerate(names):
        values = [scores["policies"][name]["frontiers"][a]["frontier"] for a in axes_names]
        ax.barh(y + (k - (len(names) - 1) / 2) * height, values, height, label=name)
    ax.set_yticks(y, axes_names)
    ax.set_xlim(0, 1)
    ax.set_xlabel("frontier (fraction of the axis, nominal 0 to hardest 1)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _png(fig)


def tracking_plot(trace: dict[str, Any], title: str) -> bytes:
    t = np.array(trace["time"])
    command, velocity = np.array(trace["command"]), np.array(trace["velocity"])
    fig, axes = _figure(2, 1, figsize=(8, 5), sharex=True)
    for ax, i, label in ((axes[0], 0, "forward velocity (m/s)"), (axes[1], 2, "yaw rate (rad/s)")):
        ax.plot(t, command[:, i], "k--", label="command")
        ax.plot(t, velocity[:, i], label="measured")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    return _png(fig)


def gait_plot(trace: dict[str, Any], title: str) -> bytes:
    t = np.array(trace["time"])
    fig, ax = _figure(figsize=(8, 2.5))
    for leg, contacts in enumerate(trace["contact"]):
        on = np.frombuffer(contacts.encode(), dtype=np.uint8) == ord("1")
        edges = np.flatnonzero(np.diff(np.r_[0, on.astype(np.int8), 0]))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            ax.broken_barh([(t[a], t[min(b, len(t) - 1)] - t[a])], (leg - 0.4, 0.8), color="tab:blue")
    ax.set_yticks(range(len(LEG_NAMES)), LEG_NAMES)
    ax.set_xlabel("time (s); bars: foot in contact")
    ax.set_title(title)
    fig.tight_layout()
    return _png(fig)


def _cell_text(row: dict[str, Any]) -> list[str]:
    n = row["episodes"]
    return [
        f"{row['passes']}/{n}",
        f"{row['falls']}/{n}",
        f"{row['trots']}/{n}",
        f"{row['rms_attitude_deg']:.2f}",
        f"{row['tracking_error_mps']:.3f}",
    ]


def _tables(scores: dict[str, Any]) -> list[tuple[str, list[str], list[list[str]]]]:
    """(title, header, rows) of every table of the report."""
    names = list(scores["policies"])
    out = []
    summary = [
        [
            name,
            p["source"],
            str(p["summary"]["episodes"]),
            f"{p['summary']['pass_rate']:.2f}",
            f"{p['summary']['fall_rate']:.2f}",
            f"{p['summary']['trot_rate']:.2f}",
        ]
        for name, p in scores["policies"].items()
    ]
    out.append(("Summary", ["policy", "source", "episodes", "pass rate", "fall rate", "trot rate"], summary))
    for cell in scores["suite"]["cells"]:
        seeds = cell["seeds"]
        title = f"{cell['label']} ({cell['env_id']}, floor: {cell['floor']}, seeds {seeds[0]}-{seeds[-1]})"
        rows = [[name, *_cell_text(scores["policies"][name]["cells"][cell["name"]])] for name in names]
        out.append((title, ["policy", *TABLE_COLUMNS], rows))
    if scores["suite"]["frontier"]:
        axes_names = list(scores["suite"]["frontier"]["axes"])
        rows = []
        for name in names:
            cells = []
            for a in axes_names:
                f = scores["policies"][name]["frontiers"][a]
                mark = "≥ " if f["status"] == "all_pass" else ""
                cells.append(f"{mark}{f['level']:.3g} {f['unit']}")
            rows.append([name, *cells])
        seeds = scores["suite"]["frontier"]["seeds"]
        out.append((f"Frontiers (seeds {seeds[0]}-{seeds[-1]})", ["policy", *axes_names], rows))
    return out


def _plots(scores: dict[str, Any], traces: dict[str, dict[str, Any]]) -> list[tuple[str, str, bytes]]:
    """(file stem, caption, PNG) of every plot."""
    out = [("bars", "Per-metric bars: every policy against the ladder", bars(scores))]
    frontier = frontier_plot(scores)
    if frontier is not None:
        out.append(("frontiers", "Failure frontiers", frontier))
    for key, trace in traces.items():
        name, cell = key.split("|")
        stem = "".join(ch if ch.isalnum() else "_" for ch in key)
        if cell == "joystick":
            caption = f"{name}: tracking trace, joystick (last {trace['time'][-1] - trace['time'][0]:.0f} s)"
            out.append((f"tracking_{stem}", caption, tracking_plot(trace, caption)))
        else:
            caption = f"{name}: gait diagram, {cell} (contacts from MuJoCo)"
            out.append((f"gait_{stem}", caption, gait_plot(trace, caption)))
    return out


def seed_ranges(seeds: list[int]) -> str:
    """``[8000, 8001, 8002, 8100]`` as ``"8000-8002, 8100"``."""
    out: list[str] = []
    start = prev = seeds[0]
    for seed in [*seeds[1:], None]:
        if seed is not None and seed == prev + 1:
            prev = seed
            continue
        out.append(f"{start}-{prev}" if prev > start else f"{start}")
        if seed is not None:
            start = prev = seed
    return ", ".join(out)


def _intro(scores: dict[str, Any]) -> list[str]:
    s = scores["suite"]
    lines = [
        f"Suite `{s['name']}` {s['version']} (fingerprint `{s['fingerprint'][:12]}`), held-out seeds "
        f"{seed_ranges(scores['seeds'])} (never used for tuning or training); {len(s['cells'])} cells.",
        "Pass = the cell's floor met (trot: the trot floors; command: every velocity component within "
        "max(10 %, 0.05) of the command after 2 s of trot and RMS roll and pitch ≤ 2°; survive: no fall; "
        "slope: progress along the slope ≥ 80 % of the command). Trots = the trot floors met. Means over seeds. "
        "Definitions: docs/benchmarks.md.",
        f"Run time {scores['wall_s']:.0f} s on {scores['machine']['cpus']} CPUs ({scores['machine']['platform']}).",
    ]
    if s["episode_duration"] is not None:
        lines.append(f"Every episode was cut to {s['episode_duration']:g} s: not comparable with the suite's numbers.")
    references = [n for n, p in scores["policies"].items() if p["source"] == "reference"]
    if references:
        lines.append(f"{', '.join(references)}: the shipped reference scores (computed by the same code).")
    return lines


def write(out: Path, scores: dict[str, Any], traces: dict[str, dict[str, Any]]) -> list[Path]:
    """Write ``report.md`` (PNGs beside it, in ``plots/``) and ``report.html`` (PNGs inline)."""
    plots = _plots(scores, traces)
    tables = _tables(scores)
    (out / "plots").mkdir(exist_ok=True)
    files = []
    for stem, _, png in plots:
        (out / "plots" / f"{stem}.png").write_bytes(png)
        files.append(out / "plots" / f"{stem}.png")
    title = f"quadtrot benchmark: {scores['suite']['name']} {scores['suite']['version']}"
    md = [f"# {title}", "", *(f"{line}  " for line in _intro(scores)), ""]
    md += ["## Scorecard", "", *scorecard(scores["policies"], scores["suite"]), ""]
    for heading, header, rows in tables:
        md += [f"## {heading}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        md += ["| " + " | ".join(r) + " |" for r in rows] + [""]
    for stem, caption, _ in plots:
        md += [f"![{caption}](plots/{stem}.png)", ""]
    (out / "report.md").write_text("\n".join(md))
    body = [f"<h1>{html.escape(title)}</h1>", *(f"<p>{html.escape(line)}</p>" for line in _intro(scores))]
    for heading, header, rows in tables:
        body.append(
            f"<h2>{html.escape(heading)}</h2><table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header)
        )
        body += ["<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows]
        body.append("</table>")
    for _, caption, png in plots:
        data = base64.b64encode(png).decode()
        body.append(f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">')
        body.append(f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    style = "body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 8px}img{max-width:100%}"
    page = f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title><style>{style}</style></head><body>{''.join(body)}</body></html>\n"
    (out / "report.html").write_text(page)
    return [out / "report.md", out / "report.html", *files]


SCORECARD_GROUPS = (
    ("paper", "trots", "paper protocol: trots"),
    ("commands", "passes", "six commands: floor met"),
    ("joystick", "falls", "joystick: falls"),
)
"""The scorecard's columns: (cell group, count, heading), the count summed over the group's cells."""


def scorecard(policies: dict[str, Any], suite: dict[str, Any]) -> list[str]:
    """A compact markdown table of ``policies`` on ``suite`` (a definition): the README's scorecard."""
    groups = {g: [c["name"] for c in suite["cells"] if c["group"] == g] for g, _, _ in SCORECARD_GROUPS}
    header = ["policy", *(h for _, _, h in SCORECARD_GROUPS), "RMS tilt, paper (deg)"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, p in policies.items():
        cells = []
        for group, count, _ in SCORECARD_GROUPS:
            rows = [p["cells"][c] for c in groups[group]]
            cells.append(f"{sum(r[count] for r in rows)}/{sum(r['episodes'] for r in rows)}")
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {p['cells']['paper']['rms_attitude_deg']:.2f} |")
    return lines
