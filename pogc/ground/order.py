"""Dependency order without recursion: the `let`s and `fn`s of a model, the laws of its static blocks."""

from __future__ import annotations

from collections.abc import Callable, Iterable


def dependency_order(roots: Iterable[str], dependencies: Callable[[str], Iterable[str]],
                     on_cycle: Callable[[str, list[str]], None]) -> list[str]:
    """Every name reachable from `roots`, each after the names it depends on (in sorted order).

    A hostile model may chain thousands of definitions, so the walk keeps its
    own stack.  A cycle calls `on_cycle(start, path)`, `path` the names being
    visited (the cycle is `path[path.index(start):]`); the walk goes on past it.
    """
    order: list[str] = []
    state: dict[str, int] = {}  # 1: on the path, 2: done
    for root in roots:
        if root in state:
            continue
        path = [(root, iter(sorted(dependencies(root))))]
        state[root] = 1
        while path:
            name, pending = path[-1]
            following = next(pending, None)
            if following is None:
                path.pop()
                state[name] = 2
                order.append(name)
            elif state.get(following) == 1:
                on_cycle(following, [n for n, _ in path])
            elif following not in state:
                state[following] = 1
                path.append((following, iter(sorted(dependencies(following)))))
    return order
