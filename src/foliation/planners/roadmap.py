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
from itertools import pairwise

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
        import networkx as nx  # once per solution: not on the import path of a solve

        g = nx.Graph()
        for k, e in enumerate(self.edges):
            if self._cc_of[e.start] == self._cc_of[start]:
                w = e.path.length
                if not g.has_edge(e.start, e.end) or g[e.start][e.end]["weight"] > w:
                    g.add_edge(e.start, e.end, weight=w, edge=k)
        if start == goal:
            return PathVector(self.space)
        nodes = nx.shortest_path(g, start, goal, weight="weight")
        pv = PathVector(self.space)
        self.last_edges: list[Edge] = []
        for a, b in pairwise(nodes):
            e = self.edges[g[a][b]["edge"]]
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

