"""The Unimation Puma 560: standard-DH kinematics and rigid-body parameters of the textbooks.

Source: P. I. Corke and B. Armstrong-Helouvry, "A search for consensus among model parameters
reported for the PUMA 560 robot", Proc. IEEE ICRA 1994, pp. 1608-1613, as tabulated in
Corke's Robotics Toolbox (``mdl_puma560`` for MATLAB, ``roboticstoolbox.models.DH.Puma560``
for Python; Armstrong, Khatib and Burdick 1986 for the inertial data), joint limits from
Wang and Chen (IEEE Trans. RA 7(4), 1991) via the same toolbox.

Only the rigid bodies are modelled: the toolbox's motor armature ``Jm G^2``, gear ratios and
friction are not (they add ``Jm G^2`` to the diagonal of its ``inertia``, not to ``gravload``).
The published inertias of links 1 and 3 break the triangle inequality of principal moments
(lumped, identified values), so those links are built with ``physical=False``.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.chain import Chain

_DEG = math.pi / 180.0

BASE_HEIGHT = 0.672
"""Mounting surface to shoulder axis, ``d1`` (m), as in the Python toolbox (0 in ``mdl_puma560``)."""

STANDARD_DH = (
    # a (m), alpha (rad), d (m), mass (kg), COM in frame {i} (m), (Ixx, Iyy, Izz) about the COM (kg m^2), q range (deg)
    dict(a=0.0, alpha=math.pi / 2, d=BASE_HEIGHT, mass=0.0, com=(0.0, 0.0, 0.0), moments=(0.0, 0.35, 0.0),
         range=(-160.0, 160.0)),
    dict(a=0.4318, alpha=0.0, d=0.0, mass=17.4, com=(-0.3638, 0.006, 0.2275), moments=(0.13, 0.524, 0.539),
         range=(-45.0, 225.0)),
    dict(a=0.0203, alpha=-math.pi / 2, d=0.15005, mass=4.8, com=(-0.0203, -0.0141, 0.070),
         moments=(0.066, 0.086, 0.0125), range=(-225.0, 45.0)),
    dict(a=0.0, alpha=math.pi / 2, d=0.4318, mass=0.82, com=(0.0, 0.019, 0.0), moments=(1.8e-3, 1.3e-3, 1.8e-3),
         range=(-110.0, 170.0)),
    dict(a=0.0, alpha=-math.pi / 2, d=0.0, mass=0.34, com=(0.0, 0.0, 0.0), moments=(0.3e-3, 0.4e-3, 0.3e-3),
         range=(-100.0, 100.0)),
    dict(a=0.0, alpha=0.0, d=0.0, mass=0.09, com=(0.0, 0.0, 0.032), moments=(0.15e-3, 0.15e-3, 0.04e-3),
         range=(-266.0, 266.0)),
)
"""The standard-DH table (Corke and Armstrong-Helouvry 1994, as in Corke's toolbox); all ``theta`` offsets 0."""

ARMATURE = (200e-6 * 62.6111**2, 200e-6 * 107.815**2, 200e-6 * 53.7063**2,
            33e-6 * 76.0364**2, 33e-6 * 71.923**2, 33e-6 * 76.686**2)
"""The toolbox's reflected motor inertia ``Jm G^2`` per joint (kg m^2), not part of this model."""

QZ = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
"""Zero angles: the 'L' pose (rad)."""
QR = (0.0, math.pi / 2, -math.pi / 2, 0.0, 0.0, 0.0)
"""The vertical 'ready' pose (rad)."""
QS = (0.0, 0.0, -math.pi / 2, 0.0, 0.0, 0.0)
"""Arm stretched horizontally (rad)."""
QN = (0.0, math.pi / 4, math.pi, 0.0, math.pi / 4, 0.0)
"""The nominal table-top picking pose (rad)."""


def dh_table() -> list[dict]:
    """The Puma 560 as a standard-DH table for :meth:`robotadapt.Chain.from_dh`.

    Returns
    -------
    list of dict
        Rows with ``a, alpha, d, theta, joint, mass, com, inertia, name, limits``.
    """
    return [
        dict(a=row["a"], alpha=row["alpha"], d=row["d"], theta=0.0, joint="revolute", mass=row["mass"],
             com=row["com"], inertia=np.diag(row["moments"]), name=f"link{index + 1}",
             limits=(row["range"][0] * _DEG, row["range"][1] * _DEG), physical=False)
        for index, row in enumerate(STANDARD_DH)
    ]


def puma560(convention: str = "standard", gravity=(0.0, 0.0, -9.81)) -> Chain:
    """The Puma 560 as a chain (6 revolute joints, z0 up, base frame at the mounting surface).

    Parameters
    ----------
    convention : {"standard", "modified"}
        Which DH table the chain is built from: the published standard one, or the modified
        one obtained from it by :meth:`Chain.to_dh` (the same arm; both give the same chain).
    gravity : array_like, shape (3,)
        m/s^2 in the base frame.

    Returns
    -------
    Chain

    Examples
    --------
    Gravity torques at the nominal pose (the toolbox's ``p560.gravload(qn)``, N m):

    >>> import robotadapt as ra
    >>> arm = puma560()
    >>> [round(float(t), 4) for t in ra.gravity_vector(arm, QN)]
    [0.0, 31.6399, 6.0351, 0.0, 0.0283, 0.0]
    """
    chain = Chain.from_dh(dh_table(), "standard", gravity=gravity, name="puma560")
    if convention == "standard":
        return chain
    return Chain.from_dh(chain.to_dh("modified"), convention, gravity=gravity, name="puma560")
