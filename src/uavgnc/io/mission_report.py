"""``report.html`` of an LDC 2021 round: matplotlib PNGs embedded in one HTML page with the score sheet.

Plots: the arena (known boxes, pads, the robots' true regions as the referee knows them) with the flown path
coloured by mission state, the robot sightings and the intruder track, the touchdown points inside their
pads; P_map at the start and when the intruder was found; the battery's charge and voltage over time.
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

_STATE_COLOURS = {"takeoff": "#999999", "probabilistic_exploration": "#1f77b4", "tracking": "#d62728",
                  "sequence_selection": "#9467bd", "landing": "#2ca02c", "relaunch": "#ff7f0e", "end": "#444444",
                  "failsafe": "#000000"}


def _png(fig: plt.Figure) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _arena(ax: plt.Axes, size_m: Sequence[float], boxes: Sequence[tuple], pads: Sequence[tuple],
           regions: Sequence[tuple]) -> None:
    sx, sy = size_m[0] / 2, size_m[1] / 2
    ax.add_patch(Rectangle((-sx, -sy), 2 * sx, 2 * sy, fill=False, lw=2, ec="k"))
    for (cx, cy), (w, d), h in boxes:
        ax.add_patch(Rectangle((cx - w / 2, cy - d / 2), w, d, fc="#c8a070", ec="#7a5a30", alpha=0.8))
        ax.text(cx, cy, f"{h:g} m", ha="center", va="center", fontsize=7)
    for name, (cx, cy), side in pads:
        ax.add_patch(Rectangle((cx - side / 2, cy - side / 2), side, side, fc="#00d8e6", ec="#008a94", alpha=0.45))
        ax.text(cx, cy + side / 2 + 0.1, name, ha="center", fontsize=7, color="#005a60")
    for (x0, y0), (x1, y1) in regions:
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", ec="#555555"))
    ax.set_xlim(-sx - 0.3, sx + 0.3)
    ax.set_ylim(-sy - 0.3, sy + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("east x [m]")
    ax.set_ylabel("north y [m]")


def write_round_report(path: str | Path, metrics: Mapping[str, object], trace: Mapping[str, np.ndarray],
                       states: Sequence[tuple[float, str]], world: Mapping[str, object],
                       p_maps: Sequence[tuple[str, np.ndarray, tuple[float, float, float, float]]],
                       sightings: Sequence[tuple[float, int, float, float]],
                       intruder_track: Sequence[tuple[float, float, float]]) -> Path:
    """Write the report of one round.

    Args:
        path: the HTML file.
        metrics: the score sheet and figures (``metrics.json``).
        trace: the loop's trace arrays (``Trace.arrays()``: t_s, position, battery_percentage, ...).
        states: (t_s, state) of each mission transition.
        world: ``size_m``, ``boxes`` ((cx, cy), (w, d), h), ``pads`` (name, (cx, cy), side), ``regions``.
        p_maps: (title, P [ix, iy], extent (x0, x1, y0, y1)) of the probability maps to show.
        sightings: (t_s, marker id, x, y) of the robots seen by the ground station.
        intruder_track: (t_s, x, y) of the tracking KF.
    """
    imgs = []
    t, pos = np.asarray(trace["t_s"]), np.asarray(trace["position"])
    fig, ax = plt.subplots(figsize=(11, 6))
    _arena(ax, world["size_m"], world["boxes"], world["pads"], world["regions"])  # type: ignore[arg-type]
    times = [s[0] for s in states] + [math.inf]
    for k, (t0, name) in enumerate(states):
        m = (t >= t0) & (t < times[k + 1])
        if m.any():
            ax.plot(pos[m, 0], pos[m, 1], color=_STATE_COLOURS.get(name, "k"), lw=1.4, label=name)
    if sightings:
        s = np.array(sightings)
        ax.scatter(s[:, 2], s[:, 3], s=6, c="#8c564b", label="ground-station sightings")
    if intruder_track:
        tr = np.array(intruder_track)
        ax.plot(tr[:, 1], tr[:, 2], "m:", lw=1, label="intruder track (KF)")
    for rec in metrics.get("landings", []) or []:  # type: ignore[union-attr]
        pad = rec.get("pad")
        match = [p for p in world["pads"] if p[0] == pad]  # type: ignore[union-attr]
        if match and rec.get("offset_xy_m") is not None:
            cx, cy = match[0][1]
            dx, dy = rec["offset_xy_m"]
            ax.plot(cx + dx, cy + dy, "x" if not rec.get("valid") else "o", ms=7,
                    color="#2ca02c" if rec.get("valid") else "#d62728")
    handles, labels = ax.get_legend_handles_labels()
    seen = dict(zip(labels, handles, strict=True))
    ax.legend(seen.values(), seen.keys(), fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("flown path by mission state; touchdowns (o valid, x invalid)")
    imgs.append(("Arena", _png(fig)))
    if p_maps:
        fig, axes = plt.subplots(1, len(p_maps), figsize=(5.5 * len(p_maps), 3.2))
        for a, (title, P, ext) in zip(np.atleast_1d(axes), p_maps, strict=True):
            im = a.imshow(np.asarray(P).T, origin="lower", extent=ext, cmap="viridis")
            a.set_title(title)
            fig.colorbar(im, ax=a, fraction=0.025)
        imgs.append(("Probability map (Algorithm 2)", _png(fig)))
    if "battery_percentage" in trace and len(trace["battery_percentage"]) == len(t):
        fig, a1 = plt.subplots(figsize=(9, 3))
        a1.plot(t, 100 * np.asarray(trace["battery_percentage"]), "b")
        a1.set_xlabel("t [s]")
        a1.set_ylabel("charge [%]", color="b")
        a2 = a1.twinx()
        a2.plot(t, trace["battery_voltage_v"], "r", lw=0.8)
        a2.set_ylabel("voltage [V]", color="r")
        imgs.append(("Battery", _png(fig)))
    rows = "".join(f"<tr><td>{html.escape(str(k))}</td><td>{html.escape(_fmt(v))}</td></tr>"
                   for k, v in metrics.items() if not isinstance(v, (list, dict)))
    lands = "".join(f"<tr><td>{r.get('t_s', '')}</td><td>{r.get('pad')}</td><td>{r.get('valid')}</td>"
                    f"<td>{r.get('points')}</td><td>{_fmt(r.get('offset_xy_m'))}</td>"
                    f"<td>{r.get('reason') or ''}</td></tr>" for r in (metrics.get("landings") or []))  # type: ignore[union-attr]
    body = "".join(f"<h2>{html.escape(n)}</h2><img src='data:image/png;base64,{b}'/>" for n, b in imgs)
    page = (f"<html><head><meta charset='utf-8'><title>LDC 2021 round</title><style>body{{font-family:sans-serif;"
            f"margin:2em}} td{{padding:2px 8px;border-bottom:1px solid #ddd}}</style></head><body>"
            f"<h1>LDC 2021 round — score {metrics.get('score')} / {metrics.get('max_achievable')}</h1>"
            f"<h2>Score sheet</h2><table>{rows}</table><h2>Landings</h2><table><tr><th>t [s]</th><th>pad</th>"
            f"<th>valid</th><th>points</th><th>offset [m]</th><th>reason</th></tr>{lands}</table>{body}</body></html>")
    out = Path(path)
    out.write_text(page, encoding="utf-8")
    return out


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return "(" + ", ".join(_fmt(x) for x in v) + ")"
    return str(v)
