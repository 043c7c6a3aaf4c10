"""Scaling curves in BENCHMARKS.md: one table and one figure (time and peak memory vs the swept size,
ours beside the peer) per curve entry ``{"name", "slug", "curve": {...}}`` (benchmarks.bench_scaling)."""

from __future__ import annotations

import os
from pathlib import Path


def curve_entries(results: list[dict]) -> list[dict]:
    return [e for r in results for e in r.get("entries", []) if "curve" in e]


def _num(v, digits: int = 4) -> str:
    if v is None:
        return "-"
    return f"{v:,.0f}" if abs(v) >= 1000 else f"{v:.{digits}g}"


def plot(entry: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = entry["curve"]
    fig, (ax_t, ax_m) = plt.subplots(1, 2, figsize=(9.0, 3.4))
    for ax, key, ylabel in ((ax_t, "", f"time ({c['unit']})"), (ax_m, "_mb", "peak memory above start (MB)")):
        for side, style in (("ours", "o-"), ("peer", "s--")):
            ys = c.get(side + key)
            if not ys:
                continue
            pts = [(x, y) for x, y in zip(c["x"], ys) if y is not None]
            if pts:
                ax.plot(*zip(*pts), style, label=c[f"{side}_name"] if key == "" else side)
        if c.get("log_x", True):
            ax.set_xscale("log")
        if key == "":
            ax.set_yscale("log")
        ax.set_xlabel(c["x_name"])
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
    ax_t.legend(fontsize=6, loc="best")
    ax_m.legend(fontsize=6, loc="best")
    fig.suptitle(entry["name"], fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(results: list[dict], fig_dir: Path) -> dict[str, Path]:
    """One PNG per curve, ``fig_dir/bench_<slug>.png``; returns slug -> path."""
    out = {}
    for e in curve_entries(results):
        p = Path(fig_dir) / f"bench_{e['slug']}.png"
        plot(e, p)
        out[e["slug"]] = p
    return out


def markdown(results: list[dict], figures: dict[str, Path], md_path: Path) -> list[str]:
    """The "Scaling curves" section: per curve its table (ours, peer, ratio, peak memory) and figure."""
    entries = curve_entries(results)
    if not entries:
        return []
    lines = [
        "",
        "## Scaling curves",
        "",
        "Time and peak memory (RSS above the process's RSS when the point started, worker processes "
        "included) against one swept size, ours beside the peer in the same process and run; "
        "ratio = peer / ours (> 1: lfd is faster).",
        "",
    ]
    for e in entries:
        c = e["curve"]
        peer, ours = c.get("peer") or [None] * len(c["x"]), c["ours"]
        omb, pmb = c.get("ours_mb") or [None] * len(c["x"]), c.get("peer_mb") or [None] * len(c["x"])
        lines += [
            f"### {e['name']}",
            "",
            f"ours: {c['ours_name']}; peer: {c['peer_name']}.",
            "",
            f"| {c['x_name']} | ours ({c['unit']}) | peer ({c['unit']}) | ratio | ours peak MB | peer peak MB |",
            "|---|---|---|---|---|---|",
        ]
        for x, o, p, om, pm in zip(c["x"], ours, peer, omb, pmb):
            ratio = f"{p / o:.1f}x" if o and p else "-"
            lines.append(f"| {x:g} | {_num(o)} | {_num(p)} | {ratio} | {_num(om, 3)} | {_num(pm, 3)} |")
        lines.append("")
        if e["slug"] in figures:
            rel = os.path.relpath(figures[e["slug"]], Path(md_path).resolve().parent)
            lines += [f"![{e['name']}]({Path(rel).as_posix()})", ""]
        if c.get("notes"):
            lines += [c["notes"], ""]
    return lines
