"""The lecture's figures drawn from the simulator, each beside the lecture's own values.

One check function per figure (`checks.py`) flies the model and returns a `Figure`:
its curves, the values the lecture states, the simulated values, the tolerance and
whether they agree. The validation tests assert those very functions; `draw.py`
makes each a PNG and `page.py` the index.html that sets the table beneath each.

    reentry figures [--out DIR] [--only 7,9]
"""
