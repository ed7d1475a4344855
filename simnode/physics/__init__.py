"""Entry physics: pure functions of numpy arrays (numba-compiled), no I/O.

Both the sim node and the guidance predictor step these very functions; the
only difference is the batch size and the step.
"""
