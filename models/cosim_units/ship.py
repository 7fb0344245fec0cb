"""What the two ship roll-pitch units (models/ship: energy formulation and Taylor model) declare alike."""

from __future__ import annotations

from typing import Any

from .form import RK4


def declare_roll_pitch(d: Any) -> None:
    """The wave frequency, initial conditions, the four states (roll phi, pitch theta and their rates,
    rad and rad/s), the acceleration outputs and the RK4 integrator of a ship roll-pitch unit."""
    p = d.parameter
    p("Omega", 2.01, "rad/s", "frequency of the pitch moment", positive=True)
    p("roll0", 0.01, "rad", "initial roll angle")
    p("pitch0", 0.1, "rad", "initial pitch angle")
    p("roll_rate0", 0.0, "rad/s", "initial roll rate")
    p("pitch_rate0", 0.0, "rad/s", "initial pitch rate")
    p("max_substep", 0.01, "s", "largest RK4 sub-step", positive=True)
    d.state("roll", "rad", "roll angle phi", start="roll0")
    d.state("pitch", "rad", "pitch angle theta, bow up positive", start="pitch0")
    d.state("roll_rate", "rad/s", "roll rate phi'", start="roll_rate0")
    d.state("pitch_rate", "rad/s", "pitch rate theta'", start="pitch_rate0")
    d.output("roll_acc", "rad/s2", "roll acceleration phi''")
    d.output("pitch_acc", "rad/s2", "pitch acceleration theta''")
    d.integrator = RK4(max_substep="max_substep")
