"""The presenter's pure core: state machine, frame schedule, vsync bookkeeping, trial log, clocks.

No GL, zmq or glfw imports here; this is tested without a screen.
"""
