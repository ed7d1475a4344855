"""The simulation node: entry physics, scenarios and the fixed-rate loop."""
