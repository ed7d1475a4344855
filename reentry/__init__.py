"""reentry: the system shared by all nodes (CLI, wire contract, bus, flight log)."""
__version__ = "0.1.0"
