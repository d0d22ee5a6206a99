"""PDO communication and mapping objects of an emulated node, held to the fixed EDS mapping.

A master may rewrite a PDO with the CiA 301 procedure (COB-ID bit 31 set, mapping count 0,
entries, count n, COB-ID valid) as long as the result is the EDS mapping. Refusals:

- a COB-ID other than the EDS one, or with the 29-bit flag: 0x06090030 invalid value;
- validating (bit 31 cleared) a PDO whose mapping is not the EDS one: 0x06040043;
- changing the count while the PDO is valid, or an entry while the count is not 0:
  0x08000022 (present device state);
- a count above the EDS count: 0x06040042; a count whose entries differ: 0x06040041.
The transmission-type range comes from the EDS ``LowLimit``/``HighLimit``.
"""

from __future__ import annotations

from drivers.cia301.object_store import ObjectStore, Value
from drivers.cia301.pdo_map import COB_ID_INVALID, MAPPING_OFFSET, PdoLayout
from drivers.cia301.sdo_codec import AbortCode, SdoAborted

EXTENDED_FRAME = 0x2000_0000  # COB-ID bit 29: 29-bit identifier


class PdoConfig:
    """Validity of each PDO and the rules for writing its objects."""

    def __init__(self, store: ObjectStore, layouts: tuple[PdoLayout, ...]) -> None:
        self.store = store
        self._by_comm = {layout.comm_index: layout for layout in layouts}
        self._valid: dict[int, bool] = {}
        self.reload()

    def reload(self) -> None:
        """Recompute validity from the stored objects (after a reset)."""
        for layout in self._by_comm.values():
            self._valid[layout.comm_index] = self._compute_valid(layout)

    def valid(self, layout: PdoLayout) -> bool:
        """True if the PDO is enabled: COB-ID valid and mapping count set."""
        return self._valid.get(layout.comm_index, False)

    def layout_of(self, index: int) -> PdoLayout | None:
        """The PDO whose communication or mapping record ``index`` is, if any."""
        return self._by_comm.get(index) or self._by_comm.get(index - MAPPING_OFFSET)

    def on_write(self, index: int, subindex: int, value: Value) -> None:
        """Check a write already stored (the store restores it if this raises ``SdoAborted``)."""
        layout = self.layout_of(index)
        if layout is None or not isinstance(value, int):
            return
        if index == layout.comm_index:
            self._write_comm(layout, subindex, value)
        else:
            self._write_mapping(layout, subindex, value)
        self._valid[layout.comm_index] = self._compute_valid(layout)

    def _compute_valid(self, layout: PdoLayout) -> bool:
        cob = self.store.get_int(layout.comm_index, 1)
        count = self.store.get_int(layout.map_index, 0)
        return not cob & COB_ID_INVALID and count == len(layout.objects)

    def _mapping_matches(self, layout: PdoLayout) -> bool:
        count = self.store.get_int(layout.map_index, 0)
        stored = tuple(self.store.get_int(layout.map_index, s) for s in range(1, count + 1))
        return stored == layout.entries

    def _write_comm(self, layout: PdoLayout, subindex: int, value: int) -> None:
        if subindex != 1:
            return
        if value & 0x7FF != layout.cob_id or value & EXTENDED_FRAME:
            raise SdoAborted(AbortCode.INVALID_VALUE, layout.comm_index, 1)
        if not value & COB_ID_INVALID and not self._mapping_matches(layout):
            raise SdoAborted(AbortCode.PARAMETER_INCOMPATIBLE, layout.comm_index, 1)

    def _write_mapping(self, layout: PdoLayout, subindex: int, value: int) -> None:
        if subindex == 0:
            if self.valid(layout) and value != len(layout.objects):
                raise SdoAborted(AbortCode.DEVICE_STATE, layout.map_index, 0)
            if value > len(layout.objects):
                raise SdoAborted(AbortCode.PDO_LENGTH_EXCEEDED, layout.map_index, 0)
            if value and not self._mapping_matches(layout):
                raise SdoAborted(AbortCode.CANNOT_MAP, layout.map_index, 0)
            return
        # count != 0 means the mapping is the EDS one (checked when the count was set)
        expected = layout.entries[subindex - 1] if subindex <= len(layout.entries) else None
        if self.store.get_int(layout.map_index, 0) != 0 and value != expected:
            raise SdoAborted(AbortCode.DEVICE_STATE, layout.map_index, subindex)
