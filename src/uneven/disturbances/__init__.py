"""Disturbances: ``[[disturbance]]`` tables of a scenario (sensor noise, delay, model error).

Each type is one module with its keys (:mod:`uneven.disturbances.registry`);
the measurement-side ones act only on what the controller sees, through
:class:`~uneven.disturbances.measured.MeasuredController`.
"""
