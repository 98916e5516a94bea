"""mirrorstim presenter: preload stereo sequences onto the GPU and present them on network triggers.

`presenter.core` is pure Python (no GL, zmq or glfw); GL, windows and ZeroMQ live at the edges.
"""
