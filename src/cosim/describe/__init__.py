"""What is simulated: systems, scenario files, SSP import and export, parameters and pre-run checks."""
