"""Independent statements in one canonical order: reordering them is no disguise.

Two statements of a block depend on each other when one writes a name the other
reads or writes (a method call may change its object: ``rng.random()`` writes
``rng``; a call into an imported module does not), or when either leaves the block
(``return``, ``break``, ``yield``...).  Dependent pairs keep their order; among
the rest the one whose own tokens sort first comes first (Kahn's topological sort
with a priority), so every reordering of independent statements gives one order.
"""

from __future__ import annotations

import ast
import heapq

from grader.similarity.dead_code import TERMINAL

MAX_ORDERED = 400


def _effects(st: ast.stmt, modules: frozenset[str]) -> tuple[set[str], set[str], bool]:
    """(names written, names read, is a barrier) of one statement; a method call
    may change its object, but a call into an imported module (``np.zeros``) does not."""
    writes: set[str] = set()
    reads: set[str] = set()
    barrier = False
    for n in ast.walk(st):
        if isinstance(n, ast.Name):
            (reads if isinstance(n.ctx, ast.Load) else writes).add(n.id)
        elif isinstance(n, ast.Attribute | ast.Subscript) and isinstance(n.ctx, ast.Store):
            root = n.value
            while isinstance(root, ast.Attribute | ast.Subscript):
                root = root.value
            if isinstance(root, ast.Name):
                writes.add(root.id)
        elif isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute):
            root = n.func.value
            while isinstance(root, ast.Attribute | ast.Subscript | ast.Call):
                root = root.func if isinstance(root, ast.Call) else root.value
            if isinstance(root, ast.Name) and root.id not in modules:
                writes.add(root.id)  # a method may change its object (rng, a list)
        elif isinstance(n, (*TERMINAL, ast.Yield, ast.YieldFrom, ast.Global, ast.Nonlocal)):
            barrier = True
    if isinstance(st, ast.AugAssign):
        reads |= writes
    return writes, reads, barrier


def canonical_order(
    body: list[ast.stmt], key, modules: frozenset[str] = frozenset()
) -> list[ast.stmt]:
    """``body`` with its independent statements in the order of ``key`` (a statement's
    own tokens), every dependent pair in its original order.  A block of more than
    :data:`MAX_ORDERED` statements keeps its order (the pairs cost its square)."""
    if len(body) < 2 or len(body) > MAX_ORDERED:
        return body
    eff = [_effects(st, modules) for st in body]
    after: list[list[int]] = [[] for _ in body]
    indegree = [0] * len(body)
    for j in range(len(body)):
        wj, rj, bj = eff[j]
        for i in range(j):
            wi, ri, bi = eff[i]
            if bi or bj or wi & (rj | wj) or ri & wj:
                after[i].append(j)
                indegree[j] += 1
    keys = [key(st) for st in body]
    ready = [(keys[i], i) for i in range(len(body)) if indegree[i] == 0]
    heapq.heapify(ready)
    order: list[int] = []
    while ready:
        _, i = heapq.heappop(ready)
        order.append(i)
        for j in after[i]:
            indegree[j] -= 1
            if indegree[j] == 0:
                heapq.heappush(ready, (keys[j], j))
    return [body[i] for i in order]
