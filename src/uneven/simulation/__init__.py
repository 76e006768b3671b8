"""Layer 5: simulation."""
