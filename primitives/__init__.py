"""Navigation primitives: pure, typed control laws of the thesis (chapters 3-5, annex A1).

No I/O, clocks or logging here: (state, reference, parameters, measured T) in, command out.
"""
