"""The robot's CAN hardware backend: protocol codec, bus layer, CanBackend, firmware emulator.

See docs/can_protocol.md. Backends: ``crawler_hw_bridge.backend:CanBackend`` ("can") and
``crawler_can_emulated.backend:EmulatedCanBackend`` ("can-emulated").
"""
