"""What goes in and out of a run: observers, result files, input tables and checkpoints."""
