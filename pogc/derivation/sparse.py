"""A matrix as its nonzero entries: what derive builds and what the back ends walk.

sympy's `ImmutableSparseMatrix` sorts all its entries by sympy's sort key each
time one is built (it keeps them in a sympy `Dict`), which dominates deriving a
model of thousands of states.  The state space keeps its matrices as `Sparse`
and builds the sympy matrix only when someone asks for it (`matrix`), once.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType

import sympy as sp

Index = tuple[int, int]


@dataclass(frozen=True, eq=False)
class Sparse:
    """A matrix as its nonzero entries, by (row, column)."""

    rows: int
    cols: int
    entries: Mapping[Index, sp.Expr]  # nonzero entries only

    @staticmethod
    def of(rows: int, cols: int, entries: Mapping[Index, sp.Expr]) -> Sparse:
        return Sparse(rows, cols, MappingProxyType({k: v for k, v in entries.items() if v != 0}))

    @staticmethod
    def zeros(rows: int, cols: int) -> Sparse:
        return Sparse(rows, cols, MappingProxyType({}))

    @property
    def shape(self) -> tuple[int, int]:
        return self.rows, self.cols

    def nnz(self) -> int:
        return len(self.entries)

    def get(self, i: int, j: int) -> sp.Expr:
        return self.entries.get((i, j), sp.Integer(0))

    @cached_property
    def nonzeros(self) -> tuple[tuple[int, int, sp.Expr], ...]:
        """(row, column, value), row by row."""
        return tuple((i, j, v) for (i, j), v in sorted(self.entries.items(), key=lambda item: item[0]))

    def __iter__(self) -> Iterator[tuple[int, int, sp.Expr]]:
        return iter(self.nonzeros)

    @cached_property
    def by_row(self) -> tuple[tuple[tuple[int, sp.Expr], ...], ...]:
        """Each row's (column, value) pairs, in column order."""
        rows: list[list[tuple[int, sp.Expr]]] = [[] for _ in range(self.rows)]
        for i, j, value in self.nonzeros:
            rows[i].append((j, value))
        return tuple(tuple(row) for row in rows)

    @cached_property
    def T(self) -> Sparse:
        return Sparse(self.cols, self.rows, MappingProxyType({(j, i): v for (i, j), v in self.entries.items()}))

    def same_as(self, other: Sparse) -> bool:
        return self.shape == other.shape and dict(self.entries) == dict(other.entries)

    @cached_property
    def matrix(self) -> sp.ImmutableSparseMatrix:
        """The sympy matrix, for the Python API and the checks that want one."""
        return sp.ImmutableSparseMatrix(self.rows, self.cols, dict(self.entries))
