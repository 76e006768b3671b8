"""Layer 5, simulation: the hybrid integrator, the closed loop, failure criteria, metrics, engines, plants."""
