"""The simulation: its physics, its scenario files, and the sim node.

- physics/     entry physics: pure, batched, compiled kernels (the layer guidance's
               predictor also steps)
- scenario.py  scenario files (TOML) → the model, with every input bounded
- profile.py   time-tagged command profiles (`--profile`, the `profile:` pilot)
- sources.py   which physics this is (a hash of its sources) and its kernel cache
- scenarios/   the shipped presets
- sim/         the sim node: `Simulation` (state, commands, one tick), the control
               gate, the clocks, the open-loop trajectory, and the node on the bus
"""
