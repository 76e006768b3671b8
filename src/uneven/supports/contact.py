r"""The force a passive contact exerts on the robot, from the constrained dynamics.

A passive contact (the rotating surface's pivot, the jointed toe's toe, the flat
foot's sole after the heel strike) is an ideal constraint in the model: the
pinned coordinate ``x_f`` and, on the flat foot, the locked foot angle ``phi``,
with the contact point held at ``z = 0`` by the model's structure (there is no
vertical base coordinate). Such a constraint can pull as well as push; a real
ground only pushes, within its friction cone. This module computes the contact
force each sample so that the fall criteria (:mod:`uneven.simulation.falls`)
can stop a run whose ideal contact would have to pull or slip.

At a sample ``(q, v)`` with the joint torques ``tau`` held, the plant's
constrained accelerations ``a`` (locked coordinates at 0, or at their
prescribed accelerations on a moving support) give

.. math::

    \lambda = H a + c + g - \begin{bmatrix} 0 \\ \tau \end{bmatrix} - \sum_p J_p^T f_p

the generalized reaction of the constraints (zero on the free rows up to
rounding; the pushes ``f_p`` act through their point Jacobians ``J_p``). On the
locked rows:

- ``lambda[x_f]`` is the horizontal ground force ``F_x`` [N] (``x_f`` translates
  the whole chain horizontally, so its generalized force is the horizontal
  external force at the contact);
- on the flat foot, ``lambda[phi]`` is the ground's moment about the toe
  ``M_toe`` [N m], counter-clockwise.

The vertical force is the reaction of the implicit vertical lock, from Newton's
law for the whole robot (gravity, the pushes and the ground are its only
external forces):

.. math::

    F_z = M (\ddot z_g + g) - \sum_p f_{p,z}, \qquad
    \ddot z_g = J_{g,z}\, a + \dot J_{g,z}\, v

(``F_x = M \ddot x_g - \sum_p f_{p,x}`` is the same law in ``x``; the tests check
that it equals ``lambda[x_f]``). On a deck tilted by ``alpha`` (a ``tilt``
support motion), the contact's normal is ``n = (-sin alpha, cos alpha)`` and its
tangent ``t = (cos alpha, sin alpha)``: ``F_n = n . F``, ``F_t = t . F``.

The flat foot touches at the toe and at the heel, ``l`` (``heel_length``) behind
it along the ground; a tangential force at either point has no moment about the
toe, so the moment fixes the heel's normal force and the rest is the toe's:

.. math::

    N_{heel} = -M_{toe} / l, \qquad N_{toe} = F_n - N_{heel}

The contact *pulls* when a normal force is below ``failure.min_normal_force``
(default 0 N) and *slips* when ``|F_t| > mu F_n`` (``failure.mu``, default 1.0;
on the flat foot the total tangential force against the total normal force: with
friction at both points and one ``mu``, that is the cone of the pair).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from uneven.model.planar import GRAVITY, PHI, XF, PlanarModel


@dataclass(frozen=True)
class Contact:
    """The geometry of a mode's passive contact.

    Attributes:
        name: the contact's name in messages and outputs: ``pivot``, ``toe`` or ``sole``.
        heel_length: a flat foot's toe-to-heel distance along the ground [m]; None for a point contact.
    """

    name: str
    heel_length: float | None = None


class ContactForce(NamedTuple):
    """The force the ground exerts on the robot at one sample.

    Attributes:
        contact: the contact's name.
        normal: the total normal force ``F_n`` [N] (positive: the ground pushes).
        tangential: the total tangential force ``F_t`` [N], along the ground's forward tangent.
        toe_normal: the toe's share of ``F_n`` on a flat foot [N] (``F_n`` for a point contact).
        heel_normal: the heel's share of ``F_n`` on a flat foot [N] (NaN for a point contact).
    """

    contact: str
    normal: float
    tangential: float
    toe_normal: float
    heel_normal: float


def generalized_reaction(H: np.ndarray, nle: np.ndarray, a: np.ndarray, force: np.ndarray) -> np.ndarray:
    """The constraint reaction ``lambda = H a + nle - force`` [N, N m] (``force``: torques and pushes)."""
    return H @ a + nle - force


def contact_force(
    contact: Contact,
    reaction: np.ndarray,
    total_mass: float,
    com_acceleration_z: float,
    push_force_z: float = 0.0,
    tilt: float = 0.0,
) -> ContactForce:
    """The ground force of ``contact`` from the constraint reaction.

    Args:
        contact: the mode's contact.
        reaction: the generalized reaction ``lambda`` (:func:`generalized_reaction`) [N, N m].
        total_mass: the robot's mass ``M`` [kg].
        com_acceleration_z: the CoM's vertical acceleration ``z_g''`` [m/s^2].
        push_force_z: the sum of the pushes' vertical forces [N].
        tilt: the ground's tilt ``alpha`` [rad], counter-clockwise (0: level).
    """
    fx = float(reaction[XF])
    fz = total_mass * (com_acceleration_z + GRAVITY) - push_force_z
    c, s = math.cos(tilt), math.sin(tilt)
    normal = -s * fx + c * fz
    tangential = c * fx + s * fz
    if contact.heel_length is None:
        return ContactForce(contact.name, normal, tangential, normal, math.nan)
    heel = -float(reaction[PHI]) / contact.heel_length
    return ContactForce(contact.name, normal, tangential, normal - heel, heel)


def planar_contact_force(
    model: PlanarModel,
    contact: Contact,
    q: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    reaction: np.ndarray,
    push_force_z: float = 0.0,
    tilt: float = 0.0,
) -> ContactForce:
    """:func:`contact_force` with the CoM acceleration of the planar model at ``(q, v, a)``.

    Args:
        model: the robot's planar model (its kinematics give ``z_g''``; the plant gives ``a`` and ``lambda``).
        contact: the mode's contact.
        q: configuration [m, rad].
        v: velocity [m/s, rad/s].
        a: the plant's constrained accelerations [m/s^2, rad/s^2].
        reaction: the plant's generalized reaction ``lambda`` [N, N m].
        push_force_z: the sum of the acting pushes' vertical forces [N].
        tilt: the ground's tilt [rad].
    """
    acc = model.com_acceleration(q, v, a)
    return contact_force(contact, reaction, model.total_mass, float(acc[1]), push_force_z, tilt)
