"""Layer 1: the models (link tables, URDF reduction, planar and spatial dynamics)."""
