"""Whole robots in 3D: a URDF with a floating base on a support, as one Pinocchio model.

- :mod:`~uneven.model.spatial.robot`: load the URDF, lock joints, the reference posture.
- :mod:`~uneven.model.spatial.feet`: sole frames and rectangles.
- :mod:`~uneven.model.spatial.scene`: :func:`build_scene`, the support's joints and the robot in one model.
- :mod:`~uneven.model.spatial.constraints`: soles on the support, rolling, prescribed motion.
- :mod:`~uneven.model.spatial.contact`: constrained dynamics, impacts, projection.
- :mod:`~uneven.model.spatial.posture`: the initial posture solve.
- :mod:`~uneven.model.spatial.model`: :class:`SpatialModel`, the model protocol.
- :mod:`~uneven.model.spatial.mjcf`, :mod:`~uneven.model.spatial.coordinates`: MJCF export and coordinate maps.
"""
