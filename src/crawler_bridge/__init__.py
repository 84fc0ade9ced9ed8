"""The generic bridge: serves any contract `Backend` on the contract topics (command gate,
watchdog, e-stop, lockstep, diagnostics); the ``backend`` parameter picks the implementation
from the backends registered under the contract's entry-point group."""
