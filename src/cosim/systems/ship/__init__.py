"""Ship pitch-roll near 2:1 internal resonance (Nayfeh, Mook, Marshall): scenario, reference, modulation eqs."""
