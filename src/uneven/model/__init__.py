"""Layer 1, the robot model: link tables and robot files, URDF import, the planar dynamics, MJCF export.

Also the initial-posture solve and the model protocol every model implements.
"""
