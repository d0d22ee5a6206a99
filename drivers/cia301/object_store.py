"""The values of a device's objects, typed and bounded by its EDS.

The store holds one Python value per ``(index, subindex)``: its default comes from the EDS
(``ParameterValue``, else ``DefaultValue``), SDO access goes through :meth:`read_raw` and
:meth:`write_raw` (access type, length and ``LowLimit``/``HighLimit`` checked; a refusal is
an :class:`~drivers.cia301.sdo_codec.SdoAborted`), and the device itself uses :meth:`get` and
:meth:`set` without access checks.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

from canopen.objectdictionary import (
    ObjectDictionary,
    ObjectDictionaryError,
    ODArray,
    ODRecord,
    ODVariable,
)
from canopen.objectdictionary.datatypes import DOMAIN, NUMBER_TYPES, OCTET_STRING

from drivers.cia301.sdo_codec import AbortCode, SdoAborted

Value = int | float | str | bytes
#: Called after an SDO write is stored; raising ``SdoAborted`` refuses it (value restored).
WriteHook = Callable[[int, int, Value], None]
Key = tuple[int, int]


def _variables(od: ObjectDictionary) -> Iterator[ODVariable]:
    for index in od:
        obj = od[index]
        if isinstance(obj, ODVariable):
            yield obj
        elif isinstance(obj, (ODRecord, ODArray)):
            yield from obj.values()


def _initial(var: ODVariable) -> Value:
    value = var.value if var.value is not None else var.default
    if value is not None:
        return bytes(value) if isinstance(value, bytearray) else value
    if var.data_type in NUMBER_TYPES:
        return 0
    return b"" if var.data_type in (DOMAIN, OCTET_STRING) else ""


class ObjectStore:
    """Object values of one node, built from its object dictionary."""

    def __init__(self, od: ObjectDictionary, on_write: WriteHook | None = None) -> None:
        self.od = od
        self.on_write = on_write
        self._vars: dict[Key, ODVariable] = {(v.index, v.subindex): v for v in _variables(od)}
        self._values: dict[Key, Value] = {}
        self.reset()

    def reset(self, first: int = 0x0000, last: int = 0xFFFF) -> None:
        """Restore EDS defaults of every object with ``first <= index <= last``."""
        for key, var in self._vars.items():
            if first <= key[0] <= last:
                self._values[key] = _initial(var)

    def __contains__(self, key: object) -> bool:
        return key in self._vars

    def variable(self, index: int, subindex: int = 0) -> ODVariable:
        """The EDS description of an object; raises ``SdoAborted`` if there is none."""
        var = self._vars.get((index, subindex))
        if var is None:
            code = AbortCode.NO_SUBINDEX if index in self.od else AbortCode.NO_OBJECT
            raise SdoAborted(code, index, subindex)
        return var

    def get(self, index: int, subindex: int = 0) -> Value:
        """Current value (no access check); raises ``KeyError`` for an unknown object."""
        return self._values[(index, subindex)]

    def get_int(self, index: int, subindex: int = 0) -> int:
        """Current value of an integer object."""
        value = self._values[(index, subindex)]
        if not isinstance(value, int):
            raise TypeError(f"0x{index:04X}:{subindex:02X} is not an integer object")
        return value

    def set(self, index: int, subindex: int, value: Value) -> None:
        """Set a value from the device side (no access check, no hook)."""
        key = (index, subindex)
        if key not in self._vars:
            raise KeyError(f"0x{index:04X}:{subindex:02X} is not in the object dictionary")
        self._values[key] = value

    def read_raw(self, index: int, subindex: int) -> bytes:
        """SDO read: encoded value; raises ``SdoAborted`` (no object, write-only)."""
        var = self.variable(index, subindex)
        if not var.readable:
            raise SdoAborted(AbortCode.WRITE_ONLY, index, subindex)
        try:
            return bytes(var.encode_raw(self._values[(index, subindex)]))
        except (ValueError, TypeError, ObjectDictionaryError) as exc:
            raise SdoAborted(AbortCode.GENERAL, index, subindex) from exc

    def write_raw(self, index: int, subindex: int, data: bytes) -> None:
        """SDO write: decode, check, store, call the write hook; raises ``SdoAborted``."""
        var = self.variable(index, subindex)
        if not var.writable:
            raise SdoAborted(AbortCode.READ_ONLY, index, subindex)
        if var.data_type in NUMBER_TYPES and 8 * len(data) != len(var):
            too_long = 8 * len(data) > len(var)
            code = AbortCode.LENGTH_TOO_HIGH if too_long else AbortCode.LENGTH_TOO_LOW
            raise SdoAborted(code, index, subindex)
        try:
            decoded = var.decode_raw(data)
        except ObjectDictionaryError as exc:
            raise SdoAborted(AbortCode.LENGTH_MISMATCH, index, subindex) from exc
        value: Value = bytes(decoded) if isinstance(decoded, bytearray) else decoded
        if isinstance(value, int) and not isinstance(value, bool):
            if var.min is not None and value < var.min:
                raise SdoAborted(AbortCode.VALUE_TOO_LOW, index, subindex)
            if var.max is not None and value > var.max:
                raise SdoAborted(AbortCode.VALUE_TOO_HIGH, index, subindex)
        key = (index, subindex)
        previous = self._values[key]
        self._values[key] = value
        if self.on_write is not None:
            try:
                self.on_write(index, subindex, value)
            except SdoAborted:
                self._values[key] = previous
                raise
