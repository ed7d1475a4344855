"""Guidance node: landing-point predictor, footprint and steering.

The pure logic, no bus: `predictor.Predictor` flies constant trims (α, σ) to
the end of entry with the simulator's own kernel, from a live state and with a
density factor estimated from the sensed drag; `footprint.footprint` grids the
trims into the reachable area of the lecture's Figs. 21-22 (Wingrove & Coate,
NASA TN D-787); `steering.steer` finds the trim whose predicted landing point
is the destination; `cli` is `reentry footprint`.
"""

from guidance_node.footprint import Footprint
from guidance_node.predictor import Prediction, Predictor, initial_state
from guidance_node.results import Steering
from guidance_node.steering import steer

# `footprint.footprint` is not lifted here: it would hide the module of the same name
__all__ = ["Footprint", "Prediction", "Predictor", "initial_state", "Steering", "steer"]
