"""The sim node: `simulation.Simulation` steps the physics one control tick at a time
(no clocks, no I/O); `control` is the gate that accepts, clamps or refuses a pilot's
control and decides who holds authority; `clock` the real-time, scaled and lockstep
clocks; `trajectory` the open-loop flight of `reentry trajectory`; `node` the loop on
the bus (`python -m simnode.sim`).
"""
