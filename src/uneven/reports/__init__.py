"""Layer 8, reports: the output rule (manifest), run files, figures, the browser viewer, animations."""
