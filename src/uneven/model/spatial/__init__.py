"""The whole robot in 3D: URDF robots with a floating base, their scene, MJCF export and coordinate maps."""
