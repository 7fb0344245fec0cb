"""The FMI layer: thin ctypes bindings (FMI 2.0, 3.0), one unit per FMU instance (Co-Simulation, Model
Exchange, isolated in a worker process), FMU archives and their unpacking."""
