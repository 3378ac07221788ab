"""Flat float/int buffer layouts declared once: each field's name and width, offsets derived.

The compiled kernels keep their state in flat arrays (a sample's record row, the controller's
memory, the parameter vectors). A :class:`Layout` declares such an array as an ordered list of
named fields, each one or more consecutive slots, and derives every field's offset and the total
length from that list, so that adding, removing or widening a field is one edit. Numba reads
module-level ``int`` globals as compile-time constants, so a kernel module binds the offsets it
indexes by as plain globals (``R_US = REC.u_s``) and compiles exactly as with hand-written
numbers.

Example
-------
>>> REC = Layout(("u_s", 2), ("phi", 2), ("min_margin", ()))  # a bare "name" is ("name", 1)
>>> REC.u_s, REC.phi, REC.min_margin, REC.size
(0, 2, 4, 5)
>>> REC.width("phi"), REC.slice("phi"), REC.shape("min_margin")
(2, slice(2, 4, None), ())
>>> REC.extend(("v_ref", 2)).v_ref
5
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator


class Layout:
    """Consecutive named fields of a flat array: ``(name, width)`` or ``(name, shape)`` pairs,
    or a bare ``name`` for one slot.

    ``layout.NAME`` (or :meth:`offset`) is the field's first index, :meth:`width` its number
    of slots (the product of a shape; ``()`` is one scalar slot), :meth:`slice` its index
    range, :meth:`shape` the per-row shape it was declared with, :attr:`size` the total.
    Names must be distinct identifiers and widths >= 1.
    """

    __slots__ = ("_fields", "size")

    def __init__(self, *fields: str | tuple[str, int | tuple[int, ...]]) -> None:
        table: dict[str, tuple[int, int, tuple[int, ...]]] = {}
        offset = 0
        for field in fields:
            name, w = (field, 1) if isinstance(field, str) else field
            shape = (w,) if isinstance(w, int) else tuple(w)
            width = math.prod(shape)
            if not name.isidentifier() or name in table or name.startswith("_"):
                raise ValueError(f"layout field names must be distinct public identifiers, "
                                 f"got name={name!r}")
            if width < 1:
                raise ValueError(f"layout field widths must be >= 1, got {name}={w!r}")
            table[name] = (offset, width, shape)
            offset += width
        self._fields = table
        #: Total number of slots.
        self.size = offset

    def __getattr__(self, name: str) -> int:
        try:
            return self._fields[name][0]
        except KeyError:
            raise AttributeError(f"layout has no field {name!r}; fields: "
                                 f"{', '.join(self._fields)}") from None

    def offset(self, name: str) -> int:
        """First index of field ``name``."""
        return self._fields[name][0]

    def width(self, name: str) -> int:
        """Number of slots of field ``name``."""
        return self._fields[name][1]

    def shape(self, name: str) -> tuple[int, ...]:
        """The per-row shape field ``name`` was declared with (``(w,)`` for a width ``w``)."""
        return self._fields[name][2]

    def slice(self, name: str) -> slice:
        """``slice(offset, offset + width)`` of field ``name``."""
        o, w, _ = self._fields[name]
        return slice(o, o + w)

    @property
    def names(self) -> tuple[str, ...]:
        """Field names in layout order."""
        return tuple(self._fields)

    def fields(self) -> Iterator[tuple[str, int, int]]:
        """``(name, offset, width)`` of every field, in order."""
        for name, (o, w, _) in self._fields.items():
            yield name, o, w

    def extend(self, *fields: str | tuple[str, int | tuple[int, ...]]) -> Layout:
        """This layout followed by ``fields`` (the existing offsets unchanged)."""
        return Layout(*((n, s) for n, (_, _, s) in self._fields.items()), *fields)

    @classmethod
    def of(cls, declared: Iterable[tuple[str, tuple[int, ...]]], *,
           without: Iterable[str] = ()) -> Layout:
        """Every field of a ``(name, shape)`` declaration but ``without``, in its order.

        A signal added to the declaration gets a field here without an edit (what is left
        out is named, not what is kept).
        """
        decl = tuple(declared)
        skip = set(without)
        missing = skip - {n for n, _ in decl}
        if missing:
            raise ValueError(f"without={sorted(missing)} names fields that are not declared")
        return cls(*((n, s) for n, s in decl if n not in skip))

    def __repr__(self) -> str:
        inner = ", ".join(f"{n}@{o}+{w}" for n, o, w in self.fields())
        return f"Layout({inner}; size={self.size})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Layout) and self._fields == other._fields

    def __hash__(self) -> int:
        return hash(tuple(self._fields.items()))
