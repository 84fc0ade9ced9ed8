"""The ``can-emulated`` backend: the unmodified CAN driver talking over a private virtual bus
to emulated boards that drive the pybullet plant. It sits above both backends, the only place
that may use the CAN driver and the simulation together."""
