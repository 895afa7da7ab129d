"""The constraint-graph panel of the viewer: the current state and its neighbours.

The current state is drawn on top, the states one grasp or release away (the ends of its
chains and of its direct transitions) below it, one row each, labelled with what differs
from the current state (``+ G grasps H``: a grasp added, ``- G grasps H``: one released)
and with the transitions that lead there (with their statistics of a run when given). A
graph of a few states (at most :data:`WHOLE_GRAPH_STATES` that are not waypoints) is also
drawn whole, above: its states in a column, the transitions as arcs (down on the right,
up on the left); a larger one (a graph factory makes hundreds of states) only around the
current state. Waypoint states are not drawn (a chain of sub-transitions through them is
one arrow) unless the current state is one. Every state and arrow carries its full name as
a tooltip (SVG ``<title>``), labels never repeat a line (:func:`state_lines`), and
:func:`factory_legend` explains the graph factory's notation when the names use it.

Each state has a colour (:func:`state_colors`), the same in the picture and on the
roadmap's nodes.
"""

from __future__ import annotations

import colorsys
import html
import itertools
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
    fit = ' style="max-width:100%;height:auto"' if width is not None and zoom <= 1 else ""
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{size}"{fit} '
            f'viewBox="{origin[0]:.0f} {origin[1]:.0f} {w:.0f} {h:.0f}" '
            'font-family="Helvetica, Arial, sans-serif" '
            f'font-size="12">{_DEFS}{"".join(body)}</svg>')


def _column_order(names: list[str], edges: list[tuple[str, str, str]]) -> list[str]:
    """The states in the order of the column that makes the arcs shortest (every order
    tried up to 6 states; graph order beyond)."""
    if len(names) > 6:
        return names
    pairs = [(a, b) for a, b, _ in edges if a != b and a in names and b in names]
    best, cost = names, math.inf
    for perm in itertools.permutations(names):
        at = {n: i for i, n in enumerate(perm)}
        c = sum(abs(at[a] - at[b]) for a, b in pairs)
        if c < cost:
            best, cost = list(perm), c
    return best


def _whole_svg(graph, current: str | None, colors, zoom: float) -> str:
    """Every state that is not a waypoint (and the current one) in a column, the chains
    and direct transitions between them as arcs, downwards on the right and upwards on the
    left, loops as small arcs on the right; names on hover."""
    edges = _edges(graph)
    names = [s.name for s in graph.states if not s.waypoint or s.name == current]
    names = _column_order(names, edges)
    labels = {n: state_lines(n, [_cname(c) for c in list(graph.global_constraints)
                                 + list(graph.state(n).constraints)]) for n in names}
    wmax = max(12 + 6.4 * max(len(x) for x in ls) for ls in labels.values())
    span = max(len(names) - 1, 1)
    margin = 30 + 14 * span  # room for the arcs on each side
    cx = margin + wmax / 2
    ys, y = {}, 22.0  # room for the loops of the first state
    for n in names:
        h = 8 + 14 * len(labels[n])
        ys[n] = y + h / 2
        y += h + 26
    body: list[str] = []
    count: dict = {}
    index = {n: i for i, n in enumerate(names)}
    for a, b, name in edges:
        if a not in ys or b not in ys:
            continue
        title = html.escape(name)
        if a == b:
            k = count[(a, a)] = count.get((a, a), 0) + 1
            top = ys[a] - (4 + 7 * len(labels[a]))  # on the box's top edge, near its right end
            x0, r = cx + wmax / 2 - 16 - 22 * (k - 1), 7.0
            body.append(f'<g><title>{title}</title><path d="M{x0 - r:.1f},{top:.1f} C{x0 - 2 * r:.1f},'
                        f'{top - 2.2 * r:.1f} {x0 + 2 * r:.1f},{top - 2.2 * r:.1f} {x0 + r:.1f},{top:.1f}" '
                        'fill="none" stroke="#666" stroke-width="1.4" marker-end="url(#e)"/></g>')
            continue
        k = count[(a, b)] = count.get((a, b), 0) + 1
        side = 1 if index[b] > index[a] else -1  # down on the right, up on the left
        edge = cx + side * wmax / 2
        x_out = edge + side * (12 * abs(index[b] - index[a]) + 6 * k + 10)
        ya, yb = ys[a] + side * 3, ys[b] + side * 3
        body.append(f'<g><title>{title}</title><path d="M{edge:.1f},{ya:.1f} C{x_out:.1f},{ya:.1f} '
                    f'{x_out:.1f},{yb:.1f} {edge + side * 2:.1f},{yb:.1f}" fill="none" stroke="#666" '
                    'stroke-width="1.6" marker-end="url(#e)"/></g>')
    for n in names:
        fill = _HIGHLIGHT if n == current else "#f6f6f6"
        _box(body, cx, ys[n], labels[n], n, fill, _hex(colors.get(n, (80, 80, 80))), True,
             width=wmax, dashed=graph.state(n).waypoint)
    W = 2 * margin + wmax
    return _svg(body, W, y - 16, zoom, width=W)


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


def _tree_svg(graph, current: str, colors, zoom: float, stats_text=lambda name: ""
              ) -> tuple[str, list[Neighbour]]:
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
        via = [("\u2192 " + short_transition(x) + stats_text(x)) for x in nb.outgoing] + \
              [("\u2190 " + short_transition(x) + stats_text(x)) for x in nb.incoming]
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
    if n_states <= WHOLE_GRAPH_STATES:
        parts.append(f'<div style="font-size:0.8em">the {n_states} states (arcs: grasps and '
                     'releases, down on the right, up on the left; hover for names)</div>')
        parts.append(_whole_svg(graph, current, colors, zoom))
    if current is None:
        parts.append(f'<div style="font-size:0.8em">the configuration is in none of the '
                     f'{n_states} states</div>')
    else:
        svg, neighbours = _tree_svg(graph, current, colors, zoom, stats_text)
        parts.append(f'<div style="font-size:0.8em;margin-top:0.4em">the current state and its '
                     f'{len(neighbours)} neighbour states, of {n_states} (hover for full '
                     'names)</div>')
        parts.append(svg)
        if stats:
            parts.append('<div style="font-size:0.8em">(ok/chosen): how often a transition '
                         'succeeded / was chosen in the run</div>')
    return ('<div style="overflow:auto;max-height:70vh">' + "".join(parts) + "</div>")
