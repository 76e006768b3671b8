"""Layer 0, core: errors, TOML reading and key checks, key declarations, interrupts, progress, timeline.

Nothing here knows a robot: the pieces every layer above uses.
"""
