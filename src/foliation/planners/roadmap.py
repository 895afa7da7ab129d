"""The roadmap: configurations (nodes), paths between them (edges), and connected
components.

Edges are stored once and travelled both ways (a path reversed is a path). Connected
components are merged when an edge joins two of them. Nearest-neighbour queries are
restricted to a component and use the weighted distance of the configuration space,
batched over all the component's nodes.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass
from heapq import heappop, heappush
from itertools import count, pairwise

import numpy as np

from foliation.configuration.space import ConfigurationSpace
from foliation.paths.path import Path, PathVector
from foliation.planners.nearest import BatchDistance

__all__ = ["Roadmap", "Edge"]


@dataclass(frozen=True)
class Edge:
    """An edge of the roadmap: ``path`` goes from node ``start`` to node ``end``.

    Attributes:
        start, end: node indices.
        path: the path, from ``start``'s configuration to ``end``'s.
        label: what the edge is (a transition name in manipulation planning), or None.
    """

    start: int
    end: int
    path: Path
    label: str | None = None


class Roadmap:
    """Nodes, edges and connected components.

    Args:
        space: configuration space (for distances).

    Node indices are consecutive integers from 0. ``tags`` attach a hashable value to a
    node (the constraint graph state, in manipulation planning) that nearest-neighbour
    queries can filter on.
    """

    def __init__(self, space: ConfigurationSpace):
        self.space = space
        self._dist = BatchDistance(space)
        self._Q = np.empty((64, space.nq))
        self._n = 0
        self._tags: list[Hashable] = []
        self._tag_code = np.empty(64, dtype=np.int64)   # node -> small integer of its tag
        self._codes: dict[Hashable, int] = {}
        self._cc_of: list[int] = []          # node -> component id
        self._cc_nodes: dict[int, list[int]] = {}
        self.edges: list[Edge] = []
        self._adj: list[list[int]] = []      # node -> edge indices

    # -- nodes --------------------------------------------------------------------------
    def __len__(self) -> int:
        return self._n

    @property
    def configurations(self) -> np.ndarray:
        """All node configurations, shape ``(n, nq)`` (a copy)."""
        return self._Q[:self._n].copy()

    def configuration(self, node: int) -> np.ndarray:
        """Configuration of a node (a copy)."""
        if not 0 <= node < self._n:
            raise IndexError(f"no node {node} (roadmap has {self._n})")
        return self._Q[node].copy()

    def tag(self, node: int) -> Hashable:
        return self._tags[node]

    def add_node(self, q: np.ndarray, tag: Hashable = None) -> int:
        """Add a configuration as a new node in its own component; return its index."""
        if self._n == len(self._Q):
            self._Q = np.concatenate([self._Q, np.empty_like(self._Q)])
            self._tag_code = np.concatenate([self._tag_code, np.empty_like(self._tag_code)])
        i = self._n
        self._Q[i] = q
        self._tag_code[i] = self._codes.setdefault(tag, len(self._codes))
        self._n += 1
        self._tags.append(tag)
        self._cc_of.append(i)
        self._cc_nodes[i] = [i]
        self._adj.append([])
        return i

    # -- edges --------------------------------------------------------------------------
    def add_edge(self, start: int, end: int, path: Path, label: str | None = None) -> Edge:
        """Add a path from ``start`` to ``end``; merge their components."""
        e = Edge(start, end, path, label)
        self.edges.append(e)
        k = len(self.edges) - 1
        self._adj[start].append(k)
        self._adj[end].append(k)
        a, b = self._cc_of[start], self._cc_of[end]
        if a != b:
            if len(self._cc_nodes[a]) < len(self._cc_nodes[b]):
                a, b = b, a
            moved = self._cc_nodes.pop(b)
            for n in moved:
                self._cc_of[n] = a
            self._cc_nodes[a].extend(moved)
        return e

    # -- components ---------------------------------------------------------------------
    @property
    def n_components(self) -> int:
        """Number of connected components."""
        return len(self._cc_nodes)

    def component(self, node: int) -> int:
        """Identifier of the component of a node (stable until components merge)."""
        return self._cc_of[node]

    def components(self) -> list[list[int]]:
        """Nodes of each component (copies)."""
        return [list(v) for v in self._cc_nodes.values()]

    def tags_in_component(self, node: int) -> set:
        """The tags of the nodes in the component of ``node``."""
        codes = set(self._tag_code[np.asarray(self._cc_nodes[self._cc_of[node]])].tolist())
        names = {c: t for t, c in self._codes.items()}
        return {names[c] for c in codes}

    def nodes_with_tag(self, tag: Hashable, exclude: int | None = None) -> list[int]:
        """The nodes with this tag, in insertion order, leaving out the component of node
        ``exclude`` if given."""
        code = self._codes.get(tag)
        if code is None:
            return []
        idx = np.flatnonzero(self._tag_code[:self._n] == code)
        if exclude is None:
            return [int(i) for i in idx]
        cc = self._cc_of[exclude]
        return [int(i) for i in idx if self._cc_of[i] != cc]

    def connected(self, a: int, b: int) -> bool:
        return self._cc_of[a] == self._cc_of[b]

    # -- queries ------------------------------------------------------------------------
    def nearest(self, q: np.ndarray, component: int | None = None, k: int = 1,
                tag: Hashable = ..., exclude: int | None = None) -> list[int]:
        """The ``k`` nodes nearest to ``q``, nearest first.

        Args:
            q: configuration, shape ``(nq,)``.
            component: restrict to the component of this node (None: all nodes).
            k: how many nodes.
            tag: restrict to nodes with this tag (default: any tag).
            exclude: a component (node whose component) to leave out.
        """
        idx = (np.arange(self._n) if component is None
               else np.asarray(self._cc_nodes[self._cc_of[component]]))
        if exclude is not None:
            idx = idx[np.asarray([self._cc_of[i] != self._cc_of[exclude] for i in idx], dtype=bool)]
        if tag is not ...:
            code = self._codes.get(tag)
            if code is None:
                return []
            idx = idx[self._tag_code[idx] == code]
        if idx.size == 0:
            return []
        d = self._dist.squared(q, self._Q[idx])
        if k == 1:
            return [int(idx[int(np.argmin(d))])]
        order = np.argsort(d, kind="stable")[:k]
        return [int(idx[i]) for i in order]

    def path(self, start: int, goal: int) -> PathVector | None:
        """Shortest path (sum of edge lengths) from node ``start`` to node ``goal``."""
        if not self.connected(start, goal):
            return None
        # node -> neighbour -> (length, edge index) of the shortest edge between them,
        # neighbours in the order their first edge was added
        g: dict[int, dict[int, tuple[float, int]]] = {}
        for k, e in enumerate(self.edges):
            if self._cc_of[e.start] == self._cc_of[start]:
                w = e.path.length
                old = g.get(e.start, {}).get(e.end)
                if old is None or old[0] > w:
                    g.setdefault(e.start, {})[e.end] = (w, k)
                    g.setdefault(e.end, {})[e.start] = (w, k)
        if start == goal:
            return PathVector(self.space)
        nodes = _shortest_path(g, start, goal)
        pv = PathVector(self.space)
        self.last_edges: list[Edge] = []
        for a, b in pairwise(nodes):
            e = self.edges[g[a][b][1]]
            p = e.path if e.start == a else e.path.reversed()
            pv.append(p)
            self.last_edges.append(Edge(a, b, p, e.label))
        return pv

    def path_edges(self, start: int, goal: int) -> list[Edge] | None:
        """Like :meth:`path`, as the list of edges travelled (oriented start to goal)."""
        pv = self.path(start, goal)
        if pv is None:
            return None
        return list(getattr(self, "last_edges", []))


def _shortest_path(g: dict[int, dict[int, tuple[float, int]]], source: int, target: int) -> list[int]:
    """The nodes of a shortest path from ``source`` to ``target`` (``source != target``,
    connected) in the undirected graph ``g`` (node -> neighbour -> (length >= 0, edge)).

    Bidirectional Dijkstra: the two searches expand alternately, forward first; ties
    between equal distances go to the node reached first, neighbours are visited in the
    order of ``g``. This is the algorithm and the order of networkx's
    ``bidirectional_dijkstra`` (what ``networkx.shortest_path`` runs with a weight), so
    the path is the one networkx returns on the same graph.
    """
    dists: list[dict[int, float]] = [{}, {}]
    preds: list[dict[int, int | None]] = [{source: None}, {target: None}]
    seen: list[dict[int, float]] = [{source: 0.0}, {target: 0.0}]
    fringe: list[list[tuple[float, int, int]]] = [[], []]
    c = count()
    heappush(fringe[0], (0, next(c), source))
    heappush(fringe[1], (0, next(c), target))
    meet: int | None = None
    best: float | None = None
    direction = 1
    while fringe[0] and fringe[1]:
        direction = 1 - direction
        dist, _, v = heappop(fringe[direction])
        if v in dists[direction]:
            continue
        dists[direction][v] = dist
        if v in dists[1 - direction]:
            assert meet is not None
            forward: list[int] = []
            node: int | None = meet
            while node is not None:
                forward.append(node)
                node = preds[0][node]
            forward.reverse()
            node = preds[1][meet]
            while node is not None:
                forward.append(node)
                node = preds[1][node]
            return forward
        for w, (length, _) in g[v].items():
            d = dist + length
            if w in dists[direction]:
                continue
            if w not in seen[direction] or d < seen[direction][w]:
                seen[direction][w] = d
                heappush(fringe[direction], (d, next(c), w))
                preds[direction][w] = v
                other = seen[1 - direction].get(w)
                if other is not None and (best is None or best > d + other):
                    best, meet = d + other, w
    raise ValueError(f"no path between nodes {source} and {target}")
