"""The robot's CAN hardware backend: protocol codec, bus layer, CanBackend, firmware emulator.

See docs/can_protocol.md. Backends: ``crawler_hw_bridge.backend:CanBackend`` ("can") and
``crawler_hw_bridge.emulated:EmulatedCanBackend`` ("can-emulated").
"""
