"""The constraint-graph panel of the viewer: the current state and its neighbours.

A graph of a few states (at most :data:`WHOLE_GRAPH_STATES` that are not waypoints) is
drawn whole, its states on a circle. A larger one (a graph factory makes hundreds of states)
is drawn around the current state: the state in the middle, the states one grasp or
release away (the ends of its chains and of its direct transitions) around it, each
labelled with what differs from the current state (``+ G grasps H``: a grasp added,
``- G grasps H``: one released). Waypoint states are not drawn (a chain of sub-transitions
through them is one arrow) unless the current state is one. Every node and arrow carries
its full name as a tooltip (SVG ``<title>``), the neighbours are listed below the picture
with their transitions, and a legend explains the graph factory's notation when the
names use it.

Each state has a colour (:func:`state_colors`), the same in the picture and on the
roadmap's nodes.
"""

from __future__ import annotations

import colorsys
import html
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

__all__ = ["WHOLE_GRAPH_STATES", "MAX_NEIGHBOURS", "state_lines", "state_colors", "short_transition",
           "factory_legend", "neighbourhood", "panel_html", "Neighbour"]

WHOLE_GRAPH_STATES = 8
"""Graphs with at most this many states (waypoints not counted) are drawn whole."""
MAX_NEIGHBOURS = 12
"""Neighbours drawn around the current state (the others are listed as a count)."""

_FACTORY = re.compile(r"^(?P<gripper>.+?) (?P<dir>[<>]) (?P<handle>.+?) \| (?P<part>[^_]+?)"
                      r"(?:_(?P<sub>\d+|pregrasp|intersec|preplace))?(?: > (?P<way>.+))?$")
_HIGHLIGHT = "#ffd54f"


def _cname(c) -> str:
    return getattr(c, "name", type(c).__name__)


def state_lines(name: str, constraints: Iterable[str] = ()) -> list[str]:
    """The lines of a state's label: its name, one grasp (or way to rest) a line for the
    graph factory's ``"G1 grasps H1 : G2 grasps H2 | WAY"``, then the constraint names that
    do not repeat a line already there (a state ``grasp`` whose constraint is ``grasp`` is
    one line, not ``grasp / grasp``).

    >>> state_lines("grasp", ["grasp"])
    ['grasp']
    >>> state_lines("r0/g grasps a/h : r1/g grasps b/h", ["r0/g grasps a/h", "place_c"])
    ['r0/g grasps a/h', 'r1/g grasps b/h', 'place_c']
    """
    head, _, way = name.partition(" | ")
    lines = [p.strip() for p in head.split(" : ") if p.strip()] or [name]
    if way:
        lines.append(f"| {way}")
    seen = {x.casefold() for x in lines} | {name.casefold()}
    for c in constraints:
        if c.casefold() not in seen:
            lines.append(c)
            seen.add(c.casefold())
    return lines


def state_colors(names: Sequence[str]) -> dict[str, tuple[int, int, int]]:
    """A colour (RGB, 0..255) per state name, spread around the hue circle in the given
    order (golden-ratio steps, so that neighbours in the list differ)."""
    out = {}
    for i, n in enumerate(names):
        h = (0.08 + 0.618034 * i) % 1.0
        r, g, b = colorsys.hls_to_rgb(h, 0.5, 0.65)
        out[n] = (round(255 * r), round(255 * g), round(255 * b))
    return out


def short_transition(name: str) -> str:
    """A transition's name without the graph factory's source-state part:
    ``"ur5/gripper > cube/top | f_01"`` -> ``"ur5/gripper > cube/top"``; other names as
    they are."""
    m = _FACTORY.match(name)
    if m is None:
        return name.split(" | ", 1)[0] if name.startswith("Loop | ") else name
    return f"{m['gripper']} {m['dir']} {m['handle']}" + (f" > {m['way']}" if m["way"] else "")


def factory_legend(names: Iterable[str]) -> str:
    """Markdown explaining the graph factory's names, if any of ``names`` uses them
    (else ``""``)."""
    names = list(names)
    if not any(_FACTORY.match(n) or n.startswith("Loop | ") for n in names):
        return ""
    return (
        "**Notation** (graph factory)  \n"
        "`G grasps H`: gripper G holds handle H; `:` separates the grasps of a state; "
        "`free`: no grasp; `| WAY`: how the objects not held rest.  \n"
        "`G > H | PART`: G grasps H, `G < H | PART`: G releases H; `PART` names the source "
        "state by indices, `f` for free, `gi-hi:gj-hj` gripper and handle indices in declared "
        "order.  \n"
        "`_01`, `_12`, ... (`_21`, `_10` backwards): the legs of a grasp through its waypoint "
        "states `_pregrasp` (gripper at the pregrasp), `_intersec` (grasped, object still at "
        "rest), `_preplace` (object lifted).  \n"
        "`Loop | PART`: the motions inside a state (transit, transfer).  \n"
        "`+ G grasps H`, `- G grasps H` on a neighbour: the grasp it adds or releases.")


@dataclass(frozen=True)
class Neighbour:
    """A state one transition (or chain) from the current one.

    Attributes:
        name: the state's name.
        outgoing: names of the transitions or chains from the current state to it.
        incoming: names of those from it to the current state.
    """

    name: str
    outgoing: tuple[str, ...] = ()
    incoming: tuple[str, ...] = ()


def _edges(graph) -> list[tuple[str, str, str]]:
    """``(source, target, name)`` of the chains and of the transitions that belong to no
    chain, between states that are not waypoints; and every transition of a waypoint."""
    in_chain = {t.name for c in graph.chains for t in c.transitions}
    out = [(c.source.name, c.target.name, c.name) for c in graph.chains]
    for t in graph.transitions:
        if t.name not in in_chain or t.source.waypoint or t.target.waypoint:
            out.append((t.source.name, t.target.name, t.name))
    return out


def neighbourhood(graph, state: str) -> tuple[list[str], list[Neighbour]]:
    """The loops of ``state`` and its neighbours, in graph order: the other ends of its
    chains and of its transitions that are no chain's legs (of its legs too when
    ``state`` is a waypoint)."""
    legs = {t.name for c in graph.chains for t in c.transitions}
    waypoint = graph.state(state).waypoint
    loops: list[str] = []
    outgoing: dict[str, list[str]] = {}
    incoming: dict[str, list[str]] = {}
    for a, b, name in _edges(graph):
        if state not in (a, b) or (name in legs and not waypoint):
            continue
        if a == b:
            loops.append(name)
        elif a == state:
            outgoing.setdefault(b, []).append(name)
        else:
            incoming.setdefault(a, []).append(name)
    order = {s.name: i for i, s in enumerate(graph.states)}
    names = sorted(set(outgoing) | set(incoming), key=order.__getitem__)
    return loops, [Neighbour(n, tuple(outgoing.get(n, ())), tuple(incoming.get(n, ()))) for n in names]


def _is_factory_state(name: str) -> bool:
    return name == "free" or name.startswith("free | ") or " grasps " in name


def _difference(current: str, other: str) -> list[str]:
    """What ``other`` adds (``+``) and drops (``-``) from ``current``'s grasps (states of a
    graph factory); else the lines of ``other``'s name."""
    if not (_is_factory_state(current) and _is_factory_state(other)):
        return state_lines(other)
    a, b = ([x for x in state_lines(n) if x != "free"] for n in (current, other))
    diff = [f"+ {x}" for x in b if x not in a] + [f"- {x}" for x in a if x not in b]
    return diff or b


def _hex(rgb) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def _box(out: list[str], x: float, y: float, lines: list[str], title: str, fill: str, stroke: str,
         bold_first: bool, width: float = 0.0, dashed: bool = False) -> tuple[float, float]:
    w = max(width, 12 + 6.4 * max(len(s) for s in lines))
    h = 8 + 14 * len(lines)
    dash = ' stroke-dasharray="4,3"' if dashed else ""
    out.append(f'<g><title>{html.escape(title)}</title>'
               f'<rect x="{x - w / 2:.1f}" y="{y - h / 2:.1f}" width="{w:.0f}" height="{h:.0f}" rx="7" '
               f'fill="{fill}" stroke="{stroke}" stroke-width="2"{dash}/>')
    for i, s in enumerate(lines):
        weight = ' font-weight="bold"' if bold_first and i == 0 else ""
        out.append(f'<text x="{x:.1f}" y="{y - h / 2 + 17 + 14 * i:.1f}" text-anchor="middle"{weight}>'
                   f'{html.escape(s)}</text>')
    out.append("</g>")
    return w, h


def _arrow(out: list[str], p, q, title: str, label: str, both: bool, bend: float = 0.0) -> None:
    (x0, y0), (x1, y1) = p, q
    dx, dy = x1 - x0, y1 - y0
    L = math.hypot(dx, dy) or 1.0
    mx, my = (x0 + x1) / 2 - dy / L * bend, (y0 + y1) / 2 + dx / L * bend
    start = ' marker-start="url(#s)"' if both else ""
    out.append(f'<g><title>{html.escape(title)}</title><path d="M{x0:.1f},{y0:.1f} Q{mx:.1f},{my:.1f} '
               f'{x1:.1f},{y1:.1f}" fill="none" stroke="#666" stroke-width="1.6" '
               f'marker-end="url(#e)"{start}/>')
    if label:
        side = mx - (x0 + x1) / 2
        anchor = "start" if side > 1 else "end" if side < -1 else "middle"
        lx = mx / 2 + (x0 + x1) / 4 + (3 if side > 1 else -3 if side < -1 else 0)
        ly = my / 2 + (y0 + y1) / 4
        out.append(f'<text x="{lx:.1f}" y="{ly + 3:.1f}" text-anchor="{anchor}" fill="#444" '
                   f'font-size="10">{html.escape(label)}</text>')
    out.append("</g>")


def _trim(p, q, r: float):
    """The point ``r`` before ``q`` on the segment from ``p``."""
    dx, dy = q[0] - p[0], q[1] - p[1]
    L = math.hypot(dx, dy) or 1.0
    return q[0] - dx / L * r, q[1] - dy / L * r


_DEFS = ('<defs><marker id="e" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="7" '
         'markerHeight="7" orient="auto"><path d="M0,0 L10,5 L0,10 z" fill="#666"/></marker>'
         '<marker id="s" viewBox="0 0 10 10" refX="0" refY="5" markerWidth="7" markerHeight="7" '
         'orient="auto"><path d="M10,0 L0,5 L10,10 z" fill="#666"/></marker></defs>')


def _svg(body: list[str], w: float, h: float, zoom: float, origin=(0.0, 0.0),
         width: float | None = None) -> str:
    """An SVG of the panel's width times ``zoom`` (``width``: that many pixels instead)."""
    size = f"{100 * zoom:.0f}%" if width is None else f"{width * zoom:.0f}"
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{size}" '
            f'viewBox="{origin[0]:.0f} {origin[1]:.0f} {w:.0f} {h:.0f}" '
            'font-family="Helvetica, Arial, sans-serif" '
            f'font-size="12">{_DEFS}{"".join(body)}</svg>')


def _whole_svg(graph, current: str | None, colors, stats_text, zoom: float) -> str:
    """Every state that is not a waypoint (and the current one) on a circle, the chains
    and direct transitions between them as arrows, loops drawn outwards."""
    states = [s for s in graph.states if not s.waypoint or s.name == current]
    n = max(len(states), 1)
    labels = {s.name: state_lines(s.name, [_cname(c) for c in list(graph.global_constraints)
                                           + list(s.constraints)]) for s in states}
    wmax = max(12 + 6.4 * max(len(x) for x in ls) for ls in labels.values())
    R = 0.0 if n == 1 else 75.0 if n == 2 else max(30.0 * n, 0.75 * wmax)
    cx = cy = 0.0
    pos = {s.name: (R * math.sin(2 * math.pi * i / n), -R * math.cos(2 * math.pi * i / n))
           for i, s in enumerate(states)}
    pad = 100.0  # room for the loops and their labels
    xs = [x for x, _ in pos.values()]
    ys = [y for _, y in pos.values()]
    box = (min(xs) - wmax / 2 - 10, min(ys) - pad, max(xs) - min(xs) + wmax + 20,
           max(ys) - min(ys) + 2 * pad)
    body: list[str] = []
    count: dict = {}
    for a, b, name in _edges(graph):
        if a not in pos or b not in pos:
            continue
        label = short_transition(name) + stats_text(name)
        if a == b:
            x, y = pos[a]
            k = count[(a, a)] = count.get((a, a), 0) + 1
            ux, uy = (x - cx, y - cy) if n > 1 else (0.0, -1.0)
            L = math.hypot(ux, uy) or 1.0
            ux, uy = ux / L, uy / L
            r = 22 + 14 * k
            ox, oy = x + ux * 16, y + uy * 16
            px, py = -uy, ux  # across the outward direction
            c1 = (ox + ux * 2.2 * r + px * r, oy + uy * 2.2 * r + py * r)
            c2 = (ox + ux * 2.2 * r - px * r, oy + uy * 2.2 * r - py * r)
            body.append(f'<g><title>{html.escape(name)}</title><path d="M{ox + px * 12:.1f},'
                        f'{oy + py * 12:.1f} C{c1[0]:.1f},{c1[1]:.1f} {c2[0]:.1f},{c2[1]:.1f} '
                        f'{ox - px * 12:.1f},{oy - py * 12:.1f}" fill="none" stroke="#666" '
                        f'stroke-width="1.6" marker-end="url(#e)"/><text x="{ox + ux * 1.8 * r:.1f}" '
                        f'y="{oy + uy * 1.8 * r + (10 if uy > 0 else -2):.1f}" text-anchor="middle" '
                        f'fill="#444" font-size="10">{html.escape(label)}</text></g>')
            continue
        k = count[frozenset((a, b))] = count.get(frozenset((a, b)), 0) + 1
        p, q = pos[a], pos[b]
        _arrow(body, _trim(q, p, 22), _trim(p, q, 22), name, label, False, bend=30 * k)
    for s in states:
        fill = _HIGHLIGHT if s.name == current else "#f6f6f6"
        _box(body, *pos[s.name], labels[s.name], s.name, fill,
             _hex(colors.get(s.name, (80, 80, 80))), True, dashed=s.waypoint)
    return _svg(body, box[2], box[3], zoom, origin=box[:2], width=min(box[2], _W))


def _wrap(text: str, width: int = 38) -> list[str]:
    lines, cur = [], ""
    for word in text.split(" "):
        if cur and len(cur) + 1 + len(word) > width:
            lines.append(cur)
            cur = "  " + word
        else:
            cur = f"{cur} {word}" if cur else word
    return [*lines, cur] if cur else lines


_W = 340  # picture width (user units; the panel is about as wide, in pixels)


def _tree_svg(graph, current: str, colors, zoom: float) -> tuple[str, list[Neighbour]]:
    """The current state on top, its neighbours below it, one row each, joined to it by a
    spine; each row says what the neighbour adds or drops and by which transitions."""
    loops, neighbours = neighbourhood(graph, current)
    body: list[str] = []
    head = [x for line in state_lines(current) for x in _wrap(line, 44)]
    if loops:
        head += _wrap("loops: " + ", ".join(loops), 44)
    _, h = _box(body, _W / 2, 4 + (8 + 14 * len(head)) / 2, head, current, _HIGHLIGHT,
                _hex(colors.get(current, (80, 80, 80))), False, width=_W - 8)
    y = 4 + h + 10
    spine_top, spine_x = 4 + h, 16
    for nb in neighbours[:MAX_NEIGHBOURS]:
        lines = [x for d in _difference(current, nb.name) for x in _wrap(d)]
        via = [("\u2192 " + short_transition(x)) for x in nb.outgoing] + \
              [("\u2190 " + short_transition(x)) for x in nb.incoming]
        via = list(dict.fromkeys(via))
        bh = 8 + 14 * len(lines) + 12 * len(via)
        cy = y + bh / 2
        title = nb.name + "\n" + "\n".join(nb.outgoing + nb.incoming)
        both = bool(nb.outgoing) and bool(nb.incoming)
        p, q = (spine_x, cy), (spine_x + 22, cy)
        if not nb.outgoing:
            p, q = q, p
        _arrow(body, p, q, title, "", both)
        bx, bw = spine_x + 24, _W - spine_x - 28
        dash = ' stroke-dasharray="4,3"' if graph.state(nb.name).waypoint else ""
        body.append(f'<g><title>{html.escape(title)}</title><rect x="{bx:.1f}" y="{y:.1f}" '
                    f'width="{bw:.0f}" height="{bh:.0f}" rx="6" fill="#f6f6f6" stroke='
                    f'"{_hex(colors.get(nb.name, (80, 80, 80)))}" stroke-width="2.5"{dash}/>')
        for i, line in enumerate(lines):
            body.append(f'<text x="{bx + 6:.1f}" y="{y + 17 + 14 * i:.1f}">{html.escape(line)}</text>')
        for i, line in enumerate(via):
            body.append(f'<text x="{bx + 6:.1f}" y="{y + 15 + 14 * len(lines) + 12 * i:.1f}" '
                        f'fill="#555" font-size="10">{html.escape(line)}</text>')
        body.append("</g>")
        y += bh + 6
    if neighbours:
        body.insert(0, f'<path d="M{spine_x},{spine_top} V{y - 6 - (bh / 2):.1f}" stroke="#666" '
                       'stroke-width="1.6" fill="none"/>')
    more = len(neighbours) - MAX_NEIGHBOURS
    if more > 0:
        body.append(f'<text x="{spine_x + 24}" y="{y + 12:.1f}" fill="#555">and {more} more '
                    'neighbour states</text>')
        y += 20
    return _svg(body, _W, y + 4, zoom), neighbours


def panel_html(graph, current: str | None, colors: Mapping[str, tuple[int, int, int]],
               stats: Mapping | None = None, zoom: float = 1.0) -> str:
    """The HTML of the graph panel for the current state ``current`` (``None``: in no
    state): the picture (whole, or around the current state), the neighbours and their
    transitions, the legend of the factory's names.

    Args:
        graph: the constraint graph.
        current: the state highlighted.
        colors: state name -> RGB (see :func:`state_colors`).
        stats: per-transition statistics (a path file's ``stats.transitions``): how often
            each transition was chosen and succeeded, on the arrows of a whole graph.
        zoom: picture width as a multiple of the panel's (scrolls beyond 1).
    """
    def stats_text(name: str) -> str:
        s = (stats or {}).get(name)
        return f" ({s.get('success', 0)}/{s.get('chosen', 0)})" if s else ""

    parts = []
    n_states = sum(not s.waypoint for s in graph.states)
    if current is None:
        parts.append(f'<div style="font-size:0.8em">the configuration is in none of the '
                     f'{n_states} states</div>')
    else:
        svg, neighbours = _tree_svg(graph, current, colors, zoom)
        parts.append(f'<div style="font-size:0.8em">the current state and its {len(neighbours)} '
                     f'neighbour states, of {n_states} (hover for full names)</div>')
        parts.append(svg)
    if n_states <= WHOLE_GRAPH_STATES:
        parts.append('<div style="font-size:0.8em;margin-top:0.5em">the whole graph'
                     + (" (ok/chosen: how often a transition succeeded / was chosen in the run)"
                        if stats else "") + "</div>")
        parts.append(_whole_svg(graph, current, colors, stats_text, zoom))
    return ('<div style="overflow:auto;max-height:70vh">' + "".join(parts) + "</div>")
