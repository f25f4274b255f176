"""Named blocks of decision variables or constraints, packed and unpacked by name.

A block is a ``rows × cols`` matrix (cols: usually mesh intervals).  Blocks are first declared,
then laid out in one vector by :meth:`Blocks.arrange` (default: declaration order, column-major),
e.g. stage by stage for fatrop.  Every block keeps the index array of its entries in the final
vector, so packing, unpacking and naming a row never rely on strides.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Iterable

import casadi as ca
import numpy as np

Describe = Callable[[int, int], str]  # (row, col) -> "object_mc[phase=motion, k=13, j=2, coord=z]"


@dataclass
class Block:
    name: str
    rows: int
    cols: int
    lb: np.ndarray
    ub: np.ndarray
    init: np.ndarray
    describe: Describe | None = None
    index: np.ndarray | None = field(default=None, repr=False)  # (rows, cols) positions in the vector

    @property
    def size(self) -> int:
        return self.rows * self.cols


def _full(value, rows, cols, what, name) -> np.ndarray:
    """Scalar, per-row vector (rows,) or full (rows, cols) matrix -> (rows, cols) array."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return np.full((rows, cols), float(a))
    if a.ndim == 1 and a.size == rows:
        return np.repeat(a[:, None], cols, axis=1)
    if a.shape != (rows, cols):
        raise ValueError(f"block {name!r}: {what}: expected a scalar, ({rows},) or ({rows}, {cols}), got {a.shape}")
    return np.array(a, dtype=float)


class Blocks:
    """An ordered set of named blocks (the variables or the constraints of an NLP)."""

    def __init__(self, kind: str = "variables"):
        self.kind = kind
        self.blocks: dict[str, Block] = {}
        self._arranged = False

    # ----------------------------------------------------------------- declaration
    def add(self, name: str, shape: tuple[int, int] | int, lb=-np.inf, ub=np.inf, init=0.0,
            describe: Describe | None = None) -> Block:
        """Declare a block; ``lb``/``ub``/``init`` are scalars, per-row vectors or full matrices."""
        if name in self.blocks:
            raise ValueError(f"{self.kind}: block {name!r} declared twice")
        rows, cols = (shape, 1) if isinstance(shape, (int, np.integer)) else shape
        b = Block(name, int(rows), int(cols), _full(lb, rows, cols, "lb", name), _full(ub, rows, cols, "ub", name),
                  _full(init, rows, cols, "init", name), describe)
        self.blocks[name] = b
        self._arranged = False
        return b

    def arrange(self, pieces: Iterable[tuple[str, int | slice]] | None = None) -> None:
        """Lay the blocks out: ``pieces`` lists (block name, column or column slice) in vector order.

        Every entry of every block must be placed exactly once.  Without ``pieces`` the blocks
        follow one another in declaration order (column-major inside a block).
        """
        if pieces is None:
            pieces = [(name, slice(None)) for name in self.blocks]
        number = {name: k for k, name in enumerate(self.blocks)}
        blocks = list(self.blocks.values())
        owner, column = [], []  # one entry per placed column, in vector order
        for name, cols in pieces:
            k = number[name]
            if isinstance(cols, (int, np.integer)):
                owner.append(k)
                column.append(int(cols))
                continue
            sel = np.arange(blocks[k].cols)[cols] if isinstance(cols, slice) else np.atleast_1d(cols)
            owner.extend([k] * sel.size)
            column.extend(int(c) for c in sel)
        owner, column = np.asarray(owner, dtype=np.int64), np.asarray(column, dtype=np.int64)
        rows = np.array([b.rows for b in blocks], dtype=np.int64)[owner] if owner.size else np.zeros(0, np.int64)
        start = np.r_[0, np.cumsum(rows)[:-1]].astype(np.int64) if owner.size else np.zeros(0, np.int64)
        missing = []
        for k, b in enumerate(blocks):
            mine = owner == k
            c = column[mine]
            if c.size and (c.min() < -b.cols or c.max() >= b.cols):
                raise IndexError(f"{self.kind}: block {b.name!r} has {b.cols} columns, got column {c.max()}")
            c = c % b.cols if b.cols else c
            count = np.bincount(c, minlength=b.cols)
            if np.any(count > 1):
                raise ValueError(f"{self.kind}: block {b.name!r} columns {np.flatnonzero(count > 1).tolist()[:4]} "
                                 "placed twice")
            b.index = np.full((b.rows, b.cols), -1, dtype=np.int64)
            b.index[:, c] = start[mine][None, :] + np.arange(b.rows)[:, None]
            if b.size and np.any(count == 0):
                missing.append(b.name)
        if missing:
            raise ValueError(f"{self.kind}: blocks {missing} are not fully placed")
        self.size = pos = int(rows.sum())
        self._owner = np.empty(pos, dtype=np.int64)
        self._local = np.empty(pos, dtype=np.int64)
        for i, b in enumerate(self.blocks.values()):
            self._owner[b.index.ravel(order="F")] = i
            self._local[b.index.ravel(order="F")] = np.arange(b.size)  # column-major local index
        self._arranged = True

    def _need(self):
        if not self._arranged:
            self.arrange()

    # ----------------------------------------------------------------- numbers
    def _vector(self, attr: str) -> np.ndarray:
        self._need()
        out = np.empty(self.size)
        for b in self.blocks.values():
            out[b.index] = getattr(b, attr)
        return out

    @property
    def lb(self) -> np.ndarray:
        return self._vector("lb")

    @property
    def ub(self) -> np.ndarray:
        return self._vector("ub")

    @property
    def init(self) -> np.ndarray:
        return self._vector("init")

    def unpack(self, vector) -> dict[str, np.ndarray]:
        """``{name: (rows, cols) array}`` from a vector in this layout."""
        self._need()
        v = np.asarray(vector, dtype=float).ravel()
        if v.size != self.size:
            raise ValueError(f"{self.kind}: expected a vector of {self.size}, got {v.size}")
        return {name: v[b.index] for name, b in self.blocks.items()}

    def pack(self, values: dict[str, np.ndarray], base: np.ndarray | None = None) -> np.ndarray:
        """A vector from ``{name: array}``; blocks not given keep ``base`` (default: init)."""
        self._need()
        out = self.init if base is None else np.array(base, dtype=float)
        for name, val in values.items():
            b = self.blocks[name]
            out[b.index] = _full(val, b.rows, b.cols, "value", name)
        return out

    # ----------------------------------------------------------------- symbols
    def symbols(self, name: str = "w") -> tuple[ca.MX, dict[str, ca.MX]]:
        """One MX vector and a ``(rows, cols)`` MX view of it per block."""
        self._need()
        w = ca.MX.sym(name, self.size)
        views = {}
        for bname, b in self.blocks.items():
            flat = w[b.index.ravel(order="F").tolist()] if b.size else ca.MX(0, 1)
            views[bname] = ca.reshape(flat, b.rows, b.cols)
        return w, views

    def assemble(self, exprs: dict[str, ca.MX]) -> ca.MX:
        """The vector of the blocks' expressions (each ``rows × cols``) in this layout."""
        self._need()
        parts, order = [], []
        for name, b in self.blocks.items():
            e = exprs[name]
            if e.shape != (b.rows, b.cols):
                raise ValueError(f"{self.kind}: block {name!r}: expected a {b.rows}×{b.cols} expression, got {e.shape}")
            parts.append(ca.vec(e))
            order.append(b.index.ravel(order="F"))
        natural = ca.vertcat(*parts)
        perm = np.empty(self.size, dtype=np.int64)
        perm[np.concatenate(order)] = np.arange(self.size)
        return natural[perm.tolist()]

    # ----------------------------------------------------------------- names
    def describe(self, i: int) -> str:
        """Name of entry ``i``: ``object_mc[phase=motion, k=13, j=2, coord=z]``."""
        self._need()
        b = list(self.blocks.values())[self._owner[i]]
        local = int(self._local[i])
        r, c = local % b.rows, local // b.rows
        # a block's describe() names the row in full (one block may hold several families)
        return b.describe(r, c) if b.describe else f"{b.name}[row={r}, col={c}]"

    def worst(self, violation: np.ndarray, count: int = 3) -> list[tuple[str, float]]:
        """The ``count`` largest entries of ``violation`` (this layout), named."""
        v = np.asarray(violation, dtype=float)
        key = np.where(np.isnan(v), np.inf, np.abs(v))
        idx = np.argsort(-key, kind="stable")[:count]
        return [(self.describe(int(i)), float(v[i])) for i in idx]
