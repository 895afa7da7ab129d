"""Pictures of a constraint graph: Graphviz DOT, and a standalone SVG or HTML page.

States are nodes (their constraints listed), transitions are edges labelled with their
name and weight, chains of sub-transitions are drawn through their waypoint states
(dashed). Given the per-transition statistics of a run (the ``stats.transitions`` of a
path file), edges also show how often each transition was chosen and succeeded, and why
it failed.

:func:`to_svg` uses Graphviz's ``dot`` when it is installed (Debian package
``graphviz``), and otherwise lays the states out on a circle in pure Python.
"""

from __future__ import annotations

import html
import math
import shutil
import subprocess

from foliation.manipulation.graph import ConstraintGraph

__all__ = ["to_dot", "to_svg", "to_html", "top_pairs"]


def _cname(c) -> str:
    return getattr(c, "name", type(c).__name__)


def _stats_text(stats: dict | None, name: str) -> str:
    if not stats or name not in stats:
        return ""
    s = stats[name]
    f = s.get("failures", {})
    text = (f"chosen {s.get('chosen', 0)}, ok {s.get('success', 0)}; fail: target "
            f"{f.get('target_projection', 0)}, path {f.get('path_projection', 0)}, "
            f"collision {f.get('collision', 0)}")
    top = top_pairs(s)
    if top:
        text += " (" + ", ".join(f"{p} {n}" for p, n in top) + ")"
    return text


def top_pairs(entry: dict, n: int = 3) -> list[tuple[str, int]]:
    """The ``n`` colliding pairs that stopped most extensions of one transition's
    statistics (a ``stats.transitions`` entry), most first."""
    pairs = entry.get("colliding_pairs") or {}
    return sorted(pairs.items(), key=lambda x: (-x[1], x[0]))[:n]


def _q(s: str) -> str:
    """A DOT string: quotes escaped; ``\\n`` in labels is DOT's line break."""
    return '"' + s.replace('"', '\\"') + '"'


def _state_constraints(graph: ConstraintGraph, state) -> list[str]:
    """The names of a state's constraints listed under its name, the one named like the
    state left out (a state ``grasp`` made of the constraint ``grasp`` reads once)."""
    names = [_cname(c) for c in list(graph.global_constraints) + list(state.constraints)]
    return [n for n in names if n != state.name]


def to_dot(graph: ConstraintGraph, stats: dict | None = None, highlight: str | None = None) -> str:
    """The graph in Graphviz DOT; ``highlight`` names a state to fill."""
    lines = ["digraph constraint_graph {", '  rankdir=LR; node [shape=box, style="rounded,filled", '
             'fillcolor="#f4f4f4", fontname="Helvetica"]; edge [fontname="Helvetica", fontsize=10];']
    for s in graph.states:
        cons = "\\n".join(_state_constraints(graph, s))
        label = s.name + (f"\\n{cons}" if cons else "")
        attrs = [f"label={_q(label)}"]
        if s.waypoint:
            attrs.append('style="rounded,dashed,filled"')
        if s.name == highlight:
            attrs.append('fillcolor="#ffd54f"')
        lines.append(f"  {_q(s.name)} [{', '.join(attrs)}];")
    for t in graph.transitions:
        own = ", ".join(_cname(c) for c in t.constraints)
        label = f"{t.name} (w {t.weight:g})"
        if t.containing not in (t.source,):
            label += f"\\nin {t.containing.name}"
        if own:
            label += f"\\n{own}"
        st = _stats_text(stats, t.name)
        if st:
            label += f"\\n{st}"
        style = ", style=dashed" if not t.selectable else ""
        lines.append(f"  {_q(t.source.name)} -> {_q(t.target.name)} [label={_q(label)}{style}];")
    for c in graph.chains:
        label = f"{c.name} (w {c.weight:g}, chain of {len(c.transitions)})"
        st = _stats_text(stats, c.name)
        if st:
            label += f"\\n{st}"
        lines.append(f"  {_q(c.source.name)} -> {_q(c.target.name)} [label={_q(label)}, color=\"#1e88e5\"];")
    lines.append("}")
    return "\n".join(lines) + "\n"


def _svg_fallback(graph: ConstraintGraph, stats: dict | None, highlight: str | None) -> str:
    states = graph.states
    n = max(len(states), 1)
    R = 120 + 40 * n
    W = H = 2 * R + 320
    cx = cy = W / 2
    pos = {s.name: (cx + R * math.cos(2 * math.pi * i / n - math.pi / 2),
                    cy + R * math.sin(2 * math.pi * i / n - math.pi / 2)) for i, s in enumerate(states)}
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W:.0f}" height="{H:.0f}" '
           f'viewBox="0 0 {W:.0f} {H:.0f}" '
           'font-family="Helvetica" font-size="11">',
           '<defs><marker id="a" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="7" '
           'markerHeight="7" orient="auto"><path d="M0,0 L10,5 L0,10 z"/></marker></defs>']
    edges = [(t.source.name, t.target.name, f"{t.name} (w {t.weight:g})", _stats_text(stats, t.name),
              not t.selectable) for t in graph.transitions]
    edges += [(c.source.name, c.target.name, f"{c.name} (chain)", _stats_text(stats, c.name), False)
              for c in graph.chains]
    count: dict = {}
    for a, b, label, st, dashed in edges:
        (x0, y0), (x1, y1) = pos[a], pos[b]
        k = count[(a, b)] = count.get((a, b), 0) + 1
        dash = ' stroke-dasharray="5,4"' if dashed else ""
        if a == b:
            r = 28 + 14 * k
            path = (f"M{x0 - 20:.1f},{y0 - 18:.1f} C{x0 - r:.1f},{y0 - 3 * r:.1f} "
                    f"{x0 + r:.1f},{y0 - 3 * r:.1f} {x0 + 20:.1f},{y0 - 18:.1f}")
            lx, ly = x0, y0 - 2.3 * r
        else:
            mx, my = (x0 + x1) / 2, (y0 + y1) / 2
            dx, dy = x1 - x0, y1 - y0
            L = math.hypot(dx, dy) or 1.0
            off = 30 * k
            qx, qy = mx - dy / L * off, my + dx / L * off
            ex, ey = x1 - dx / L * 40, y1 - dy / L * 22
            path = f"M{x0:.1f},{y0:.1f} Q{qx:.1f},{qy:.1f} {ex:.1f},{ey:.1f}"
            lx, ly = qx, qy
        out.append(f'<path d="{path}" fill="none" stroke="#555"{dash} marker-end="url(#a)"/>')
        out.append(f'<text x="{lx:.1f}" y="{ly:.1f}" text-anchor="middle">{html.escape(label)}</text>')
        if st:
            out.append(f'<text x="{lx:.1f}" y="{ly + 13:.1f}" text-anchor="middle" fill="#777">'
                       f'{html.escape(st)}</text>')
    for s in states:
        x, y = pos[s.name]
        fill = "#ffd54f" if s.name == highlight else "#f4f4f4"
        dash = ' stroke-dasharray="4,3"' if s.waypoint else ""
        cons = _state_constraints(graph, s)
        w = max(90, 7 * max([len(s.name)] + [len(c) for c in cons]))
        h = 22 + 13 * len(cons)
        out.append(f'<rect x="{x - w / 2:.1f}" y="{y - 16:.1f}" width="{w:.0f}" height="{h:.0f}" rx="8" '
                   f'fill="{fill}" stroke="#333"{dash}/>')
        out.append(f'<text x="{x:.1f}" y="{y:.1f}" text-anchor="middle" font-weight="bold">'
                   f'{html.escape(s.name)}</text>')
        for i, c in enumerate(cons):
            out.append(f'<text x="{x:.1f}" y="{y + 13 * (i + 1):.1f}" text-anchor="middle" '
                       f'fill="#555">{html.escape(c)}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def to_svg(graph: ConstraintGraph, stats: dict | None = None, highlight: str | None = None,
           use_dot: bool = True) -> str:
    """A standalone SVG picture (Graphviz ``dot`` if available, else a circle layout)."""
    exe = shutil.which("dot") if use_dot else None
    if exe:
        try:
            res = subprocess.run([exe, "-Tsvg"], input=to_dot(graph, stats, highlight), text=True,
                                 capture_output=True, timeout=60, check=True)
            return res.stdout
        except (subprocess.SubprocessError, OSError):
            pass
    return _svg_fallback(graph, stats, highlight)


def to_html(graph: ConstraintGraph, stats: dict | None = None, highlight: str | None = None,
            title: str = "constraint graph", use_dot: bool = True) -> str:
    """A standalone HTML page with the SVG picture and a table of transitions."""
    rows = []
    for t in list(graph.transitions) + list(graph.chains):
        st = (stats or {}).get(t.name, {})
        f = st.get("failures", {})
        own = ", ".join(_cname(c) for c in getattr(t, "constraints", ()))
        cont = getattr(getattr(t, "containing", None), "name", "")
        rows.append("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in (
            t.name, t.source.name, t.target.name, cont, f"{t.weight:g}", own, st.get("chosen", ""),
            st.get("success", ""), f.get("target_projection", ""), f.get("path_projection", ""),
            f.get("collision", ""), ", ".join(f"{p} ({n})" for p, n in top_pairs(st)))) + "</tr>")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            "<style>body{font-family:Helvetica,sans-serif}table{border-collapse:collapse}"
            "td,th{border:1px solid #ccc;padding:2px 6px;font-size:12px}</style></head><body>"
            f"<h1>{html.escape(title)}</h1>{to_svg(graph, stats, highlight, use_dot)}"
            "<table><tr><th>transition</th><th>from</th><th>to</th><th>containing</th><th>weight</th>"
            "<th>constraints</th><th>chosen</th><th>success</th><th>target fail</th>"
            "<th>path fail</th><th>collision</th><th>colliding pairs (top 3)</th></tr>"
            + "".join(rows) + "</table></body></html>\n")
