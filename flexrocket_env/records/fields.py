"""Declared layouts: a packed record is a table of :class:`Field` s, everything else is derived.

A :class:`Record` is the one place that knows where an entry of a flat float64 array lives
(MuJoCo's ``mjxmacro.h``, Drake's named vectors).  From the table come

- the integer indices the JIT kernels use (:attr:`Record.at`, a namedtuple of ints that numba
  freezes as compile-time constants; :attr:`Record.blocks` for entries whose position depends
  on the number of modes ``mu``),
- :meth:`Record.pack` / :meth:`Record.unpack` / :meth:`Record.view` by name,
- element names (:meth:`Record.item_names`), observation scales (:meth:`Record.scales`,
  :meth:`Record.unscale`) and the docstring tables (:meth:`Record.table`).

A field's size is an int or a function of ``mu`` (at most quadratic: ``lambda mu: mu * mu``);
a field's start is then a polynomial ``a + b mu + c mu^2`` (:meth:`Record.poly`).  This module
imports only numpy, so the dynamics layer may use it.
"""

from __future__ import annotations

import math
from collections import namedtuple
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Field", "Record", "block_start"]

Size = int | Callable[[int], int]


@dataclass(frozen=True)
class Field:
    """One entry (or block of entries) of a packed record.

    Parameters
    ----------
    name : identifier, unique in its record (SI unit in the suffix where it has one).
    size : number of entries: an int, or a function of the number of modes ``mu``.
    unit : SI unit of the value ("-" if none).
    scale : observations: value = entry x scale; a float, or the name of a task constant
        (a :data:`~flexrocket_env.records.task.TASK` field) whose value is the scale.
    doc : short description (one docstring-table cell).
    item : element names of a block: a template with ``{i}`` (1-based) or a function of
        ``mu`` returning the names; default ``name`` for a scalar, ``name{i}`` for a block.
    weight : reward terms: the name of the task constant holding the term's weight.
    scale_doc : how a docstring shows the scale (default: the scale).
    typical : typical range of the entry (observation tables).
    """

    name: str
    size: Size = 1
    unit: str = "-"
    scale: float | str | None = None
    doc: str = ""
    item: str | Callable[[int], tuple[str, ...]] | None = None
    weight: str | None = None
    scale_doc: str = ""
    typical: str = ""

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"Field.name: must be an identifier, got {self.name!r}")
        if isinstance(self.size, int) and self.size < 0:
            raise ValueError(f"Field.size of {self.name!r}: must be >= 0, got {self.size}")
        if isinstance(self.scale, float | int) and not (
            math.isfinite(self.scale) and self.scale > 0
        ):
            raise ValueError(f"Field.scale of {self.name!r}: must be > 0, got {self.scale}")

    def n(self, mu: int = 0) -> int:
        """Number of entries for ``mu`` modes."""
        return int(self.size(mu)) if callable(self.size) else int(self.size)

    def names(self, mu: int = 0) -> tuple[str, ...]:
        """Element names for ``mu`` modes."""
        n = self.n(mu)
        if callable(self.item):
            out = tuple(self.item(mu))
        elif self.item is not None:
            out = tuple(self.item.format(i=i + 1) for i in range(n))
        elif n == 1 and not callable(self.size):
            out = (self.name,)
        else:
            out = tuple(f"{self.name}{i + 1}" for i in range(n))
        if len(out) != n:
            raise ValueError(f"Field.item of {self.name!r}: {len(out)} names for {n} entries")
        return out


def _poly(f: Callable[[int], int], what: str) -> tuple[int, int, int]:
    """Coefficients (a, b, c) of f(mu) = a + b mu + c mu^2, checked on mu = 0..5."""
    v0, v1, v2 = f(0), f(1), f(2)
    c2 = v2 - 2 * v1 + v0
    if c2 % 2:
        raise ValueError(f"{what}: size must be an integer quadratic in mu")
    c = c2 // 2
    b = v1 - v0 - c
    a = v0
    for mu in range(6):
        if f(mu) != a + b * mu + c * mu * mu:
            raise ValueError(f"{what}: size must be at most quadratic in mu")
    return int(a), int(b), int(c)


def block_start(poly: tuple[int, int, int], mu: int) -> int:
    """Start a + b mu + c mu^2 of a block (``poly`` from :attr:`Record.blocks`); plain
    arithmetic, so numba compiles it inside a kernel."""
    return poly[0] + (poly[1] + poly[2] * mu) * mu


class Record:
    """A packed float64 record declared as a table of fields.

    Parameters
    ----------
    title : the record's name (used in error messages and namedtuple type names).
    fields : the fields, in storage order.
    gaps : ``{field name: n}`` unused entries to leave before that field (kept only where an
        existing layout has them).
    """

    def __init__(
        self, title: str, fields: Iterable[Field], gaps: Mapping[str, int] | None = None
    ) -> None:
        self.title = title
        self.fields: tuple[Field, ...] = tuple(fields)
        self.gaps = dict(gaps or {})
        names = [f.name for f in self.fields]
        self._names = tuple(names)
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"Record {title!r}: duplicate field names {dup}")
        unknown = sorted(set(self.gaps) - set(names))
        if unknown:
            raise ValueError(f"Record {title!r}: gaps before unknown fields {unknown}")
        self._by_name = {f.name: f for f in self.fields}
        polys: dict[str, tuple[int, int, int]] = {}
        a = b = c = 0
        for f in self.fields:
            a += self.gaps.get(f.name, 0)
            polys[f.name] = (a, b, c)
            if callable(f.size):
                da, db, dc = _poly(f.size, f"Record {title!r} field {f.name!r}")
            else:
                da, db, dc = f.n(), 0, 0
            a, b, c = a + da, b + db, c + dc
        self._polys = polys
        self._end = (a, b, c)
        #: (name, mu) -> (slice, scalar field?), filled by :meth:`_slot` (the record is
        #: immutable; the env's reset reads and writes dozens of fields by name)
        self._slots: dict[tuple[str, int], tuple[slice, bool]] = {}
        tname = "".join(w.capitalize() for w in title.replace("-", "_").split("_")) or "Record"
        #: (a, b, c) start polynomial of every field, by name (see :func:`block_start`)
        self.blocks = namedtuple(tname + "Blocks", names)(*(polys[n] for n in names))  # noqa: PYI024
        fixed = [n for n in names if polys[n][1:] == (0, 0)]
        #: integer start of every field whose position does not depend on mu, by name
        self.at = namedtuple(tname + "Index", fixed)(*(polys[n][0] for n in fixed))  # noqa: PYI024
        num = [f for f in self.fields if isinstance(f.scale, float | int)]
        #: numeric scale of every field that has one, by name (float constants for kernels)
        self.scale = namedtuple(tname + "Scales", [f.name for f in num])(  # noqa: PYI024
            *(float(f.scale) for f in num)
        )

    # -- layout ---------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        """Field names in storage order."""
        return self._names

    def field(self, name: str) -> Field:
        """The field called ``name``."""
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"{self.title}: no field {name!r}; fields: {list(self.names)}") from None

    def poly(self, name: str) -> tuple[int, int, int]:
        """Start of field ``name`` as (a, b, c): a + b mu + c mu^2."""
        self.field(name)
        return self._polys[name]

    def index(self, name: str, mu: int = 0) -> int:
        """Start of field ``name`` for ``mu`` modes."""
        return block_start(self.poly(name), mu)

    def slice(self, name: str, mu: int = 0) -> slice:
        """Entries of field ``name`` for ``mu`` modes."""
        return self._slot(name, mu)[0]

    def _slot(self, name: str, mu: int) -> tuple[slice, bool]:
        """(entries, whether the field is a scalar) of field ``name`` for ``mu`` modes."""
        slot = self._slots.get((name, mu))
        if slot is None:
            f = self.field(name)
            i = self.index(name, mu)
            scalar = not callable(f.size) and f.n() == 1
            slot = self._slots[(name, mu)] = (slice(i, i + f.n(mu)), scalar)
        return slot

    @property
    def size_poly(self) -> tuple[int, int, int]:
        """Length of the record as (a, b, c): a + b mu + c mu^2."""
        return self._end

    def size(self, mu: int = 0) -> int:
        """Length of the record for ``mu`` modes (gaps included)."""
        return block_start(self._end, mu)

    def __len__(self) -> int:
        if self._end[1:] != (0, 0):
            raise TypeError(f"{self.title}: length depends on mu; use size(mu)")
        return self._end[0]

    def item_names(self, mu: int = 0) -> tuple[str, ...]:
        """Name of every entry for ``mu`` modes (gaps excluded), in storage order."""
        return tuple(n for f in self.fields for n in f.names(mu))

    def extend(self, title: str, fields: Iterable[Field]) -> Record:
        """A record with this record's fields first (same indices), then ``fields``."""
        return Record(title, self.fields + tuple(fields), self.gaps)

    # -- values by name -------------------------------------------------------------------
    def _check(self, arr: NDArray[np.float64], mu: int) -> NDArray[np.float64]:
        a = np.asarray(arr)
        if a.shape[-1:] != (self.size(mu),):
            raise ValueError(
                f"{self.title}: expected a last axis of length {self.size(mu)} "
                f"(mu = {mu}), got shape {a.shape}"
            )
        return a

    def pack(self, mu: int = 0, **values: Any) -> NDArray[np.float64]:
        """A new record (zeros where no value is given) with ``values`` by field name."""
        out = np.zeros(self.size(mu))
        for k, v in values.items():
            sl = self.slice(k, mu)
            out[sl] = v
        return out

    def unpack(self, arr: NDArray[np.float64], mu: int = 0) -> dict[str, Any]:
        """``{field name: value}``: a float for a scalar field, a copy for a block.

        ``arr`` may carry leading batch axes (values are then arrays over them).
        """
        a = self._check(arr, mu)
        out: dict[str, Any] = {}
        for f in self.fields:
            v = a[..., self.slice(f.name, mu)]
            if not callable(f.size) and f.n() == 1:
                v = v[..., 0]
                out[f.name] = float(v) if v.ndim == 0 else v.copy()
            else:
                out[f.name] = v.copy()
        return out

    def view(self, arr: NDArray[np.float64], mu: int = 0) -> RecordView:
        """Attribute and item access by field name into ``arr`` (no copy; writes go through)."""
        return RecordView(self, self._check(arr, mu), mu)

    def get(self, arr: NDArray[np.float64], name: str, mu: int = 0) -> Any:
        """Value of field ``name`` in ``arr`` (last axis): scalar fields drop that axis."""
        a = self._check(arr, mu)
        sl, scalar = self._slot(name, mu)
        v = a[..., sl]
        return v[..., 0] if scalar else v

    def as_dict(self, arr: NDArray[np.float64], mu: int = 0) -> dict[str, float]:
        """``{entry name: float}`` of one record, with the element names of blocks."""
        a = self._check(arr, mu)
        out: dict[str, float] = {}
        for f in self.fields:
            out.update(zip(f.names(mu), a[self.slice(f.name, mu)].tolist()))
        return out

    # -- scales ---------------------------------------------------------------------------
    def scales(self, mu: int = 0, symbols: Mapping[str, float] | None = None) -> NDArray:
        """Scale of every entry (value = entry x scale); a symbolic scale (the name of a task
        constant) is looked up in ``symbols``."""
        out = np.ones(self.size(mu))
        symbols = symbols or {}
        for f in self.fields:
            s = f.scale
            if s is None:
                continue
            if isinstance(s, str):
                if s not in symbols:
                    raise KeyError(f"{self.title}.{f.name}: scale {s!r} not in symbols")
                s = symbols[s]
            out[self.slice(f.name, mu)] = float(s)
        return out

    def unscale(
        self,
        obs: NDArray[np.floating],
        mu: int = 0,
        symbols: Mapping[str, float] | None = None,
    ) -> dict[str, Any]:
        """``{field name: physical value}`` of a scaled record (e.g. an observation), for one
        record or a batch (N, n)."""
        a = self._check(obs, mu)
        return self.unpack(a.astype(np.float64) * self.scales(mu, symbols), mu)

    # -- documentation --------------------------------------------------------------------
    def table(
        self,
        columns: Iterable[str] = ("num", "name", "doc", "unit"),
        headers: Mapping[str, str] | None = None,
    ) -> str:
        """A markdown table of the fields (one row each) for docstrings.

        Columns: ``num`` (the index, or ``a-b`` for a fixed block), ``name``, ``doc``,
        ``unit``, ``scale``, ``typical``, ``weight``.
        """
        heads = {
            "num": "Num",
            "name": "Name",
            "doc": "Description",
            "unit": "Unit",
            "scale": "Scale",
            "typical": "Typical range",
            "weight": "Weight",
        }
        heads.update(headers or {})
        cols = tuple(columns)
        rows = ["| " + " | ".join(heads[c] for c in cols) + " |"]
        rows.append("| " + " | ".join("---" for _ in cols) + " |")
        for f in self.fields:
            a = self._polys[f.name]
            if a[1:] == (0, 0) and not callable(f.size):
                num = str(a[0]) if f.n() == 1 else f"{a[0]}-{a[0] + f.n() - 1}"
            else:
                num = "..."
            cell = {
                "num": num,
                "name": f"`{f.name}`",
                "doc": f.doc,
                "unit": f.unit,
                "scale": f.scale_doc or ("" if f.scale is None else str(f.scale)),
                "typical": f.typical,
                "weight": "" if f.weight is None else f"`{f.weight}`",
            }
            rows.append("| " + " | ".join(cell[c] for c in cols) + " |")
        return "\n".join(rows)

    def __repr__(self) -> str:
        return f"Record({self.title!r}, {list(self.names)})"


class RecordView:
    """Fields of one packed array by name: ``v.theta1_rad``, ``v["q"]``, assignment too."""

    __slots__ = ("_record", "_arr", "_mu")

    def __init__(self, record: Record, arr: NDArray[np.float64], mu: int) -> None:
        object.__setattr__(self, "_record", record)
        object.__setattr__(self, "_arr", arr)
        object.__setattr__(self, "_mu", mu)

    def __getitem__(self, name: str) -> Any:
        return self._record.get(self._arr, name, self._mu)

    def __setitem__(self, name: str, value: Any) -> None:
        sl, scalar = self._record._slot(name, self._mu)
        if scalar:  # one entry: an integer index takes the value as it is (no copy)
            self._arr[..., sl.start] = value
        else:
            self._arr[..., sl] = value

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError as e:
            raise AttributeError(str(e)) from None

    def __setattr__(self, name: str, value: Any) -> None:
        self[name] = value

    def __dir__(self) -> list[str]:
        return list(self._record.names)
