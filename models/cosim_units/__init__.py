"""Support package bundled into every cosim FMU (must not import cosim).

The unique package name avoids pythonfmu's per-process module cache collisions.
"""

__version__ = "0.2.0"
