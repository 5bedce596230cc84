"""Built-in robot descriptions, by name.

======================  ===========================================================  ===========
name                    what                                                         source
======================  ===========================================================  ===========
``"planar_2r"``         two-link arm in a vertical plane (:func:`planar_2r`)         Spong et al. 2006, 7.4.1
``"puma560"``           Unimation Puma 560, standard DH (:func:`puma560`)            Corke & Armstrong-Helouvry 1994 (Corke's toolbox)
``"ur5"``               Universal Robots UR5 from the shipped ``ur5.urdf`` (:func:`ur5`)  ros-industrial ``ur_description``
======================  ===========================================================  ===========

Examples
--------
>>> import robotadapt.robots as robots
>>> robots.list_robots()
('planar_2r', 'puma560', 'ur5')
>>> robots.robot("ur5").n_dof
6
"""

from __future__ import annotations

from importlib import resources

from .. import _jax  # noqa: F401 -- JAX's 64-bit mode on before any array (robotadapt._jax)
from ..errors import ModelError
from ..model.chain import Chain
from ..model.urdf import load_urdf
from .planar_2r import planar_2r
from .puma560 import puma560


def ur5_urdf_path() -> str:
    """Path of the shipped UR5 URDF (package data ``robotadapt/robots/ur5.urdf``)."""
    return str(resources.files(__name__).joinpath("ur5.urdf"))


def ur5(gravity=(0.0, 0.0, -9.81)) -> Chain:
    """The UR5 from its shipped URDF: 6 revolute joints and the fixed ``ee_link`` tool frame.

    Parameters
    ----------
    gravity : array_like, shape (3,)
        m/s^2 in the ``base_link`` frame (z up).

    Returns
    -------
    Chain
    """
    return load_urdf(ur5_urdf_path(), gravity=gravity)


_REGISTRY = {"planar_2r": planar_2r, "puma560": puma560, "ur5": ur5}


def list_robots() -> tuple[str, ...]:
    """Names of the built-in robots, sorted."""
    return tuple(sorted(_REGISTRY))


def robot(name: str, **options) -> Chain:
    """A built-in robot by name.

    Parameters
    ----------
    name : str
        One of :func:`list_robots`.
    **options
        Passed to the robot's function (e.g. ``convention`` for ``"puma560"``, link lengths
        for ``"planar_2r"``, ``gravity``).

    Returns
    -------
    Chain

    Raises
    ------
    ModelError
        For an unknown name (the message lists the known ones) or options the robot does not take.
    """
    if name not in _REGISTRY:
        raise ModelError(f"unknown robot {name!r}; the built-in robots are {list(list_robots())}")
    try:
        return _REGISTRY[name](**options)
    except TypeError as error:
        raise ModelError(f"robot {name!r} does not take options {sorted(options)}: {error}") from error


__all__ = ["list_robots", "planar_2r", "puma560", "robot", "ur5", "ur5_urdf_path"]
