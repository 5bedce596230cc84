"""A planar two-link arm moving in a vertical plane (the textbook 2R manipulator).

Source: the two-link planar arm of Spong, Hutchinson and Vidyasagar, *Robot Modeling and
Control* (2006), section 7.4.1, whose closed-form ``M``, ``C`` and ``G`` are the tests' oracle.
The plane of motion is the base ``x-y`` plane with gravity along ``-y``; the joint axes are
``z``. Each link is a body with its COM on the link line, ``lc`` from its joint, and moment of
inertia ``I`` about the COM and the joint axis.
"""

from __future__ import annotations

import numpy as np

from ..model.chain import Chain, Link


def planar_2r(l1: float = 1.0, l2: float = 1.0, m1: float = 1.0, m2: float = 1.0, *, lc1: float | None = None,
              lc2: float | None = None, I1: float | None = None, I2: float | None = None, g: float = 9.81) -> Chain:
    """The planar 2R arm as a chain (modified DH), a massless ``"tool"`` frame at the tip.

    Parameters
    ----------
    l1, l2 : float
        Link lengths (m).
    m1, m2 : float
        Link masses (kg).
    lc1, lc2 : float, optional
        Joint-to-COM distances along the links (m); default half the lengths.
    I1, I2 : float, optional
        Moments of inertia about the COMs and the joint axes (kg m^2); default those of
        uniform thin rods, ``m l^2 / 12``.
    g : float
        Gravitational acceleration (m/s^2), along ``-y`` of the base frame.

    Returns
    -------
    Chain
        Coordinates ``q1`` (from the ``x`` axis) and ``q2`` (relative), in rad.

    Examples
    --------
    >>> import robotadapt as ra
    >>> arm = planar_2r()
    >>> [round(float(t), 6) for t in ra.gravity_vector(arm, [0.0, 0.0])]   # (m1 lc1 + m2 l1 + m2 lc2) g, m2 lc2 g
    [19.62, 4.905]
    """
    lc1 = l1 / 2 if lc1 is None else lc1
    lc2 = l2 / 2 if lc2 is None else lc2
    I1 = m1 * l1**2 / 12 if I1 is None else I1
    I2 = m2 * l2**2 / 12 if I2 is None else I2
    links = [
        Link(joint="revolute", mass=m1, com=[lc1, 0.0, 0.0], inertia=np.diag([0.0, I1, I1]), name="link1"),
        Link(a=l1, joint="revolute", mass=m2, com=[lc2, 0.0, 0.0], inertia=np.diag([0.0, I2, I2]), name="link2"),
        Link(a=l2, joint="fixed", name="tool"),
    ]
    return Chain(links, gravity=(0.0, -g, 0.0), name="planar_2r")
