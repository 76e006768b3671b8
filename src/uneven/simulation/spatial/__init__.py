"""The closed loop of a whole robot on a spatial support (the Python reference engine)."""
