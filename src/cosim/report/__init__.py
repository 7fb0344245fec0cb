"""Reports people look at: the HTML report and system diagrams."""
