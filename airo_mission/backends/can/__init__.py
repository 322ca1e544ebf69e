"""The ``can`` backend: the AIRo-5.2 CAN protocol (one DBC), python-can bus, robot emulator.

Modules (import what you need; nothing is imported here so ``import can`` stays lazy):
:mod:`.protocol` (DBC, CRC-8 SAE J1850, alive counters), :mod:`.checks` (frame
validation), :mod:`.state` (newest state → SensorFrame), :mod:`.backend`
(:class:`CanBackend`), :mod:`.emulator` (robot side), :mod:`.faults`
(fault-injecting bus), :mod:`.framelog` (BLF log, candump export),
:mod:`.sil` (backend + emulator on an in-process virtual bus).
See ``docs/can-protocol.md``.
"""
