"""Walks of a sympy expression that visit each distinct subtree once.

sympy's ``atoms``, ``replace`` and ``has`` walk the expression as a tree, so a subtree shared
n times is visited n times; a let chain inlined into a Jacobian shares thousands, and the
tree walk of such a DAG takes exponentially longer than the DAG is large.  These give the
same results as the sympy methods they name, in time linear in the number of distinct
subtrees.
"""
from __future__ import annotations

from typing import Any, Callable, Iterator, Mapping

import sympy as sp


def _distinct(expr: Any) -> Iterator[Any]:
    """Every distinct subtree of ``expr`` (``expr`` included), each once."""
    seen: set = set()
    stack = [expr]
    while stack:
        node = stack.pop()
        if node in seen:
            continue
        seen.add(node)
        yield node
        if isinstance(node, sp.Basic):
            stack.extend(node.args)


def dag_atoms(expr: Any, types: Any) -> set:
    """``expr.atoms(*types)`` visiting each distinct subtree once."""
    return {node for node in _distinct(expr) if isinstance(node, types)}


def dag_xreplace(expr: sp.Basic, mapping: Mapping[sp.Basic, sp.Basic]) -> sp.Basic:
    """``expr.xreplace(mapping)`` visiting each shared node once: the same tree (a node in
    ``mapping`` is replaced, else rebuilt from its replaced args when one of them changed, else
    kept as it is), but a subtree object shared n times (a let chain inlined into a Jacobian)
    costs one visit, not n.  Nodes are remembered by identity (all stay alive inside ``expr``),
    so an unchanged subtree comes back as the very same object, as with ``xreplace``."""
    memo: dict[int, sp.Basic] = {}
    stack: list[tuple[Any, bool]] = [(expr, False)]
    while stack:
        node, ready = stack.pop()
        key = id(node)
        if key in memo:
            continue
        if node in mapping:
            memo[key] = mapping[node]
            continue
        if not isinstance(node, sp.Basic) or not node.args:
            memo[key] = node
            continue
        if not ready:
            stack.append((node, True))
            stack.extend((a, False) for a in node.args if id(a) not in memo)
            continue
        args = [memo[id(a)] for a in node.args]
        memo[key] = node.func(*args) if any(a is not b for a, b in zip(args, node.args)) else node
    return memo[id(expr)]


def dag_has(expr: sp.Basic, *types: type) -> bool:
    """``expr.has(*types)`` for classes ``types``, visiting each distinct subtree at most once
    (it stops at the first match)."""
    return any(isinstance(node, types) for node in _distinct(expr))


def dag_replace(expr: sp.Basic, query: Callable[[sp.Basic], bool],
                value: Callable[[sp.Basic], Any]) -> sp.Basic:
    """``expr.replace(query, value)`` for callable ``query`` and ``value`` (sympy's default,
    simultaneous, bottom-up: each node is rebuilt from its replaced arguments, then replaced
    itself if ``query`` holds), each distinct subtree rebuilt once."""
    done: dict[sp.Basic, sp.Basic] = {}

    def walk(node: Any) -> Any:
        if not isinstance(node, sp.Basic):
            return node
        got = done.get(node)
        if got is not None:
            return got
        rv = node
        if node.args:
            new = tuple(walk(a) for a in node.args)
            if new != node.args:
                rv = node.func(*new)
                # sympy's simultaneous rule: a node rebuilt into one of its own (changed)
                # arguments is not matched again
                if any(rv == a and a != b for a, b in zip(node.args, new)):
                    done[node] = rv
                    return rv
        if query(rv):
            v = value(rv)
            if v is not None and v != rv:
                rv = v
        done[node] = rv
        return rv

    return walk(expr)
