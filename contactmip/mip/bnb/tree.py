"""Open nodes, incumbent and the global bound, valid at every moment, with the anytime trace.

The global lower bound is the minimum of the open nodes' bounds, of nodes being processed, and
of nodes closed within the gap tolerance (``closed_min``) -- a node pruned because its bound is
within the gap of the incumbent still bounds the optimum from below, so it is kept in the min.
"""
from __future__ import annotations

import heapq
import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np


@dataclass(eq=False)
class Node:
    """Integer-column box [lbI, ubI] of a subproblem; ``bound`` is a certified lower bound."""

    bound: float
    depth: int
    lbI: np.ndarray
    ubI: np.ndarray
    sense: object = None  # parent's working set (nodeqp.ActiveSet, the engine's warm start)
    branch: tuple | None = None  # (int column k, up?, parent bound, fractional distance)
    center: np.ndarray | None = None  # parent's solution (centre of the proximal term)


@dataclass
class Tree:
    """Best-bound priority queue plus incumbent bookkeeping."""

    t0: float = field(default_factory=time.perf_counter)
    now: object = time.perf_counter  # the clock t0 is on (the search's Settings.clock)
    heap: list = field(default_factory=list)
    closed_min: float = np.inf
    incumbent: np.ndarray | None = None
    objective: float = np.inf
    trace: list = field(default_factory=list)
    _count: itertools.count = field(default_factory=itertools.count)
    _threshold: tuple = ((None, None, None), math.inf)  # (objective, gap, abs_gap), threshold

    def push(self, node: Node) -> None:
        heapq.heappush(self.heap, (node.bound, next(self._count), node))

    def pop(self) -> Node:
        return heapq.heappop(self.heap)[2]

    def __len__(self) -> int:
        return len(self.heap)

    def open_min(self) -> float:
        return self.heap[0][0] if self.heap else np.inf

    def close(self, bound: float) -> None:
        """A node left the tree with this lower bound (pruned by gap, or a leaf solved)."""
        self.closed_min = min(self.closed_min, bound)

    def global_bound(self, active: float = np.inf) -> float:
        """min over open, active and gap-closed nodes, capped by the incumbent's cost."""
        return min(self.open_min(), active, self.closed_min, self.objective)

    def threshold(self, gap: float, abs_gap: float) -> float:
        """Nodes with a bound at or above this cannot improve the incumbent by more than the gap."""
        key = (self.objective, gap, abs_gap)
        if key != self._threshold[0]:  # computed once per incumbent (a node asks several times)
            obj = self.objective
            self._threshold = (key, obj - max(abs_gap, gap * abs(obj)) if math.isfinite(obj)
                               else math.inf)
        return self._threshold[1]

    def offer(self, x: np.ndarray, objective: float) -> bool:
        """A verified feasible point; kept if it improves the incumbent."""
        if objective < self.objective:
            self.incumbent, self.objective = x.copy(), float(objective)
            return True
        return False

    def prune(self, threshold: float) -> int:
        """Drop open nodes at or above ``threshold``; their bounds go into ``closed_min``."""
        keep = [e for e in self.heap if e[0] < threshold]
        dropped = len(self.heap) - len(keep)
        if dropped:
            self.close(min(e[0] for e in self.heap if e[0] >= threshold))
            heapq.heapify(keep)
            self.heap = keep
        return dropped

    def record(self, bound: float) -> None:
        """Append (t, bound, objective) to the anytime trace when either has changed."""
        t = self.now() - self.t0
        if not self.trace or self.trace[-1][1] != bound or self.trace[-1][2] != self.objective:
            self.trace.append((t, float(bound), float(self.objective)))
