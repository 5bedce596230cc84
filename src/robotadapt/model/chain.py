"""Serial manipulators: links placed by modified-DH rows or by general fixed transforms."""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ModelError
from .base import AbstractModel
from .inertia import PARAMETER_NAMES, check_inertia, inertial_vector, transform_body

JOINT_KINDS = ("revolute", "prismatic", "fixed")
CONVENTIONS = ("standard", "modified")
"""DH conventions of :meth:`Chain.from_dh` / :meth:`Chain.to_dh`: Denavit-Hartenberg (Paul,
Corke's RTB ``DHRobot``) and modified (Craig, RTB ``mdh``)."""


def _is_concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


class JointLimits(NamedTuple):
    """Limits of one joint: position range, speed and effort (``inf`` where none is given).

    Attributes
    ----------
    lower, upper : float
        Joint range (rad or m); ``-inf``/``inf`` for an unlimited (continuous) joint.
    velocity : float
        Largest joint speed (rad/s or m/s), ``inf`` if unknown.
    effort : float
        Largest joint torque or force (N m or N), ``inf`` if unknown.
    """

    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf
    effort: float = math.inf


def _limits(value, what) -> JointLimits:
    """``value`` (None, JointLimits, mapping or (lower, upper)) as validated JointLimits."""
    if value is None:
        return JointLimits()
    if isinstance(value, JointLimits):
        fields = value
    elif isinstance(value, Mapping):
        unknown = sorted(set(value) - set(JointLimits._fields))
        if unknown:
            raise ModelError(f"{what}: unknown limit keys {unknown}; use {list(JointLimits._fields)}")
        fields = JointLimits(**{k: (JointLimits._field_defaults[k] if v is None else v) for k, v in value.items()})
    elif isinstance(value, Sequence) and len(value) == 2:
        fields = JointLimits(*value)
    else:
        raise ModelError(f"{what}: limits must be a JointLimits, a mapping or (lower, upper), got {value!r}")
    try:
        limits = JointLimits(*(float(v) for v in fields))
    except (TypeError, ValueError) as error:
        raise ModelError(f"{what}: limits must be numbers, got {value!r}") from error
    if any(math.isnan(v) for v in limits) or not limits.lower <= limits.upper:
        raise ModelError(f"{what}: limits need lower <= upper, got {limits.lower!r} > {limits.upper!r}")
    if limits.velocity <= 0.0 or limits.effort <= 0.0:
        raise ModelError(f"{what}: velocity and effort limits must be positive, got {limits.velocity!r}, "
                         f"{limits.effort!r} (leave them out for no limit)")
    return limits


def rpy_to_rotation(rpy) -> np.ndarray:
    """Rotation matrix of URDF roll-pitch-yaw angles: ``Rz(yaw) Ry(pitch) Rx(roll)``.

    Parameters
    ----------
    rpy : array_like, shape (3,)
        Roll, pitch, yaw (rad): rotations about the fixed ``x``, ``y``, ``z`` axes, in that order.

    Returns
    -------
    numpy.ndarray, shape (3, 3)

    Examples
    --------
    >>> (np.round(rpy_to_rotation([0.0, 0.0, np.pi / 2]), 12) + 0.0).tolist()
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    roll, pitch, yaw = np.asarray(rpy, dtype=float)
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def rotation_to_rpy(rotation) -> np.ndarray:
    """Inverse of :func:`rpy_to_rotation` (pitch in ``[-pi/2, pi/2]``; roll 0 at gimbal lock).

    Examples
    --------
    >>> np.round(rotation_to_rpy(rpy_to_rotation([0.1, -0.2, 0.3])), 12).tolist()
    [0.1, -0.2, 0.3]
    """
    r = np.asarray(rotation, dtype=float)
    pitch = math.atan2(-r[2, 0], math.hypot(r[0, 0], r[1, 0]))
    if math.hypot(r[0, 0], r[1, 0]) < 1e-12:
        return np.array([0.0, pitch, math.atan2(-r[0, 1], r[1, 1])])
    return np.array([math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])])


def _rot_x(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class Link(eqx.Module):
    """One link of a serial chain: how its frame sits on its parent's, and its rigid body.

    Two geometries place frame {i} on frame {i-1}:

    * a modified-DH row (the constructor): ``RotX(alpha) TransX(a) RotZ(theta) TransZ(d)``
      (Craig eq 3.6), so ``a`` and ``alpha`` are Craig's ``a_{i-1}`` and ``alpha_{i-1}``. A
      revolute joint variable adds to ``theta``, a prismatic one to ``d``;
    * a general placement (:meth:`from_placement`): a fixed rotation and translation (URDF's
      ``<origin xyz rpy>``) followed by a rotation about, or a translation along, a unit
      ``axis`` given in the link frame (URDF's ``<axis>``).

    A ``"fixed"`` link is a rigid frame (a tool or payload frame) with no joint variable.
    Both geometries run through the one Newton-Euler recursion,
    :func:`robotadapt.dynamics.rnea.newton_euler`.

    Parameters
    ----------
    a : float
        Link length ``a_{i-1}`` (m).
    alpha : float
        Link twist ``alpha_{i-1}`` (rad).
    d : float
        Link offset ``d_i`` (m); the joint variable is added for a prismatic joint.
    theta : float
        Joint angle offset ``theta_i`` (rad); the joint variable is added for a revolute joint.
    joint : {"revolute", "prismatic", "fixed"}
        Joint kind.
    mass : float
        Mass of the body attached to frame {i} (kg), ``>= 0``.
    com : array_like, shape (3,)
        Its centre of mass in frame {i} (m).
    inertia : array_like, shape (3, 3)
        Its inertia about the COM in frame {i}'s axes (kg m^2): symmetric, positive
        semidefinite, principal moments obeying the triangle inequality.
    name : str
        Label used in messages and symbolic output.
    limits : JointLimits, mapping or (lower, upper), optional
        Joint range, speed and effort limits (default: none). Kept on the model for users
        of the model (controllers, references, reports); the dynamics ignore them.
    physical : bool
        Check the triangle inequality of the principal moments (default). ``False`` accepts
        a published lumped inertia that breaks it (the Puma 560's links 1 and 3); symmetry and
        positive semidefiniteness are always checked.

    Examples
    --------
    >>> import numpy as np
    >>> Link(a=0.5, alpha=0.0, joint="revolute", mass=2.0, com=[0.25, 0, 0],
    ...      inertia=np.diag([0.0, 0.04, 0.04])).joint
    'revolute'
    """

    a: jax.Array | None
    alpha: jax.Array | None
    d: jax.Array | None
    theta: jax.Array | None
    rotation: jax.Array | None
    translation: jax.Array | None
    axis: jax.Array | None
    mass: jax.Array
    com: jax.Array
    inertia: jax.Array
    joint: str = eqx.field(static=True)
    name: str = eqx.field(static=True)
    limits: JointLimits = eqx.field(static=True)

    def __init__(
        self,
        a=0.0,
        alpha=0.0,
        d=0.0,
        theta=0.0,
        joint: str = "revolute",
        mass=0.0,
        com=(0.0, 0.0, 0.0),
        inertia=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
        name: str = "",
        limits=None,
        *,
        physical: bool = True,
        _placement=None,
    ):
        what = f"link {name!r}" if name else "link"
        if joint not in JOINT_KINDS:
            raise ModelError(f"{what}: joint must be one of {JOINT_KINDS}, got {joint!r}")
        self.joint = joint
        self.name = name
        self.limits = _limits(limits, what)
        if joint == "fixed" and self.limits != JointLimits():
            raise ModelError(f"{what}: a fixed link has no joint to limit; drop its limits")
        scalars = [("mass", mass)]
        if _placement is None:
            scalars += [("a", a), ("alpha", alpha), ("d", d), ("theta", theta)]
            self.rotation = self.translation = self.axis = None
        else:
            self.a = self.alpha = self.d = self.theta = None
            self._set_placement(*_placement, what=what)
        for field, value in scalars:
            array = jnp.asarray(value, dtype=float)
            if array.shape != ():
                raise ModelError(f"{what}: {field} must be a scalar, got shape {array.shape}")
            if _is_concrete(array) and not np.isfinite(array):
                raise ModelError(f"{what}: {field} must be finite, got {value!r}")
            setattr(self, field, array)
        if _is_concrete(self.mass) and float(self.mass) < 0.0:
            raise ModelError(f"{what}: mass must be >= 0 kg, got {float(self.mass)!r}")
        self.com = jnp.asarray(com, dtype=float)
        if self.com.shape != (3,):
            raise ModelError(f"{what}: com must have shape (3,), got {self.com.shape}")
        self.inertia = jnp.asarray(inertia, dtype=float)
        if _is_concrete(self.inertia):
            check_inertia(self.inertia, what=what, triangle=physical)
        elif self.inertia.shape != (3, 3):
            raise ModelError(f"{what}: inertia must have shape (3, 3), got {self.inertia.shape}")

    def _set_placement(self, rotation, translation, axis, *, what):
        rotation = jnp.asarray(rotation, dtype=float)
        translation = jnp.asarray(translation, dtype=float)
        if rotation.shape != (3, 3):
            raise ModelError(f"{what}: rotation must have shape (3, 3), got {rotation.shape}")
        if translation.shape != (3,):
            raise ModelError(f"{what}: translation must have shape (3,), got {translation.shape}")
        if _is_concrete(rotation):
            r = np.asarray(rotation)
            if not np.all(np.isfinite(r)) or not np.allclose(r.T @ r, np.eye(3), atol=1e-9) \
                    or np.linalg.det(r) < 0.0:
                raise ModelError(f"{what}: rotation must be a proper rotation matrix (R^T R = E, det R = +1), "
                                 f"got\n{r}")
        if _is_concrete(translation) and not np.all(np.isfinite(np.asarray(translation))):
            raise ModelError(f"{what}: translation must be finite, got {np.asarray(translation)}")
        if self.joint == "fixed":
            axis = None
        else:
            axis = jnp.asarray(axis, dtype=float)
            if axis.shape != (3,):
                raise ModelError(f"{what}: axis must have shape (3,), got {axis.shape}")
            if _is_concrete(axis):
                norm = float(np.linalg.norm(np.asarray(axis)))
                if not np.isfinite(norm) or norm < 1e-12:
                    raise ModelError(f"{what}: the joint axis must be a nonzero vector, got {np.asarray(axis)}")
                axis = axis / norm
        self.rotation, self.translation, self.axis = rotation, translation, axis

    @classmethod
    def from_placement(cls, rotation=None, translation=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0),
                       joint: str = "revolute", mass=0.0, com=(0.0, 0.0, 0.0),
                       inertia=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), name: str = "",
                       limits=None, *, rpy=None, physical: bool = True) -> Link:
        """A link placed by a fixed transform, then moved about or along ``axis``.

        Frame {i} in frame {i-1} is ``[rotation, translation] Motion(q)``, where ``Motion``
        rotates by ``q`` about ``axis`` (revolute), translates by ``q`` along it
        (prismatic) or is the identity (fixed). This is exactly a URDF joint: ``<origin
        xyz=translation rpy=rpy>`` and ``<axis xyz=axis>``, the link frame being the joint's
        child frame.

        Parameters
        ----------
        rotation : array_like, shape (3, 3), optional
            Fixed rotation (columns: the new axes in the parent frame); default identity.
        translation : array_like, shape (3,)
            Fixed translation (m).
        axis : array_like, shape (3,)
            Joint axis in the link frame (normalised here); ignored for a fixed link.
        joint, mass, com, inertia, name, limits, physical
            As for :class:`Link`; the body is given in the link frame.
        rpy : array_like, shape (3,), optional
            URDF roll-pitch-yaw (rad) instead of ``rotation``.

        Returns
        -------
        Link

        Examples
        --------
        >>> import numpy as np
        >>> link = Link.from_placement(translation=[0, 0, 0.1], axis=[0, 1, 0], rpy=[np.pi / 2, 0, 0],
        ...                            mass=1.0, com=[0, 0, 0.2])
        >>> link.is_dh, link.axis.tolist()
        (False, [0.0, 1.0, 0.0])
        """
        if rpy is not None:
            if rotation is not None:
                raise ModelError(f"link {name!r}: give rotation or rpy, not both")
            rotation = rpy_to_rotation(rpy)
        elif rotation is None:
            rotation = np.eye(3)
        return cls(joint=joint, mass=mass, com=com, inertia=inertia, name=name, limits=limits,
                   physical=physical, _placement=(rotation, translation, axis))

    @property
    def is_dh(self) -> bool:
        """Whether the link is placed by a modified-DH row (else by a general placement)."""
        return self.rotation is None

    @property
    def geometry(self):
        """The link's geometry for :func:`~robotadapt.dynamics.rnea.newton_euler`.

        ``(a, alpha, d, theta)`` for a DH link, a :class:`~robotadapt.dynamics.rnea.Placement`
        of scalars otherwise.
        """
        if self.is_dh:
            return (self.a, self.alpha, self.d, self.theta)
        from ..dynamics.rnea import Placement

        r, p = self.rotation, self.translation
        axis = None if self.axis is None else (self.axis[0], self.axis[1], self.axis[2])
        return Placement(tuple(tuple(r[i, j] for j in range(3)) for i in range(3)), (p[0], p[1], p[2]), axis)

    def placement(self):
        """The link's fixed placement as numbers: ``(rotation, translation, axis)`` at ``q = 0``.

        For a DH link this is ``RotX(alpha) TransX(a) RotZ(theta) TransZ(d)`` and the axis
        ``z``, so :meth:`from_placement` of it gives the same link; ``axis`` is ``None`` for
        a fixed link.

        Returns
        -------
        rotation : numpy.ndarray, shape (3, 3)
        translation : numpy.ndarray, shape (3,)
            m.
        axis : numpy.ndarray, shape (3,) or None
        """
        if not self.is_dh:
            axis = None if self.axis is None else np.asarray(self.axis, dtype=float)
            return np.asarray(self.rotation, dtype=float), np.asarray(self.translation, dtype=float), axis
        a, alpha, d, theta = (float(v) for v in (self.a, self.alpha, self.d, self.theta))
        rotation = _rot_x(alpha) @ _rot_z(theta)
        translation = np.array([a, 0.0, 0.0]) + rotation @ np.array([0.0, 0.0, d])
        axis = None if self.joint == "fixed" else np.array([0.0, 0.0, 1.0])
        return rotation, translation, axis

    @property
    def inertial_parameters(self) -> jax.Array:
        """The body's standard 10-vector, see :func:`robotadapt.model.inertia.inertial_vector`."""
        return inertial_vector(self.mass, self.com, self.inertia)


_ROW_KEYS = ("a", "alpha", "d", "theta", "joint", "mass", "com", "inertia", "name", "limits", "physical")


def _dh_row(row, index) -> dict:
    """One DH table row as a dict of :data:`_ROW_KEYS` (missing keys take Link's defaults)."""
    if isinstance(row, Mapping):
        unknown = sorted(set(row) - set(_ROW_KEYS))
        if unknown:
            raise ModelError(f"DH table row {index}: unknown keys {unknown}; use {list(_ROW_KEYS)}")
        return dict(row)
    if isinstance(row, Sequence) and not isinstance(row, str) and len(row) in (4, 5):
        return dict(zip(_ROW_KEYS, row))
    raise ModelError(
        f"DH table row {index} must be a mapping with keys from {list(_ROW_KEYS)} or a sequence "
        f"(a, alpha, d, theta[, joint]), got {row!r}"
    )


def _standard_to_modified(rows):
    """Modified-DH rows and bodies equivalent to standard-DH ones (see :meth:`Chain.from_dh`)."""
    out = []
    previous_a, previous_alpha = 0.0, 0.0
    for index, row in enumerate(rows):
        a, alpha = float(row.get("a", 0.0)), float(row.get("alpha", 0.0))
        converted = {**row, "a": previous_a, "alpha": previous_alpha}
        # The standard frame {i} is the modified one moved by TransX(a_i) RotX(alpha_i).
        mass, com, inertia = transform_body(
            _rot_x(alpha), [a, 0.0, 0.0], row.get("mass", 0.0), row.get("com", (0.0, 0.0, 0.0)),
            row.get("inertia", np.zeros((3, 3))))
        converted.update(mass=mass, com=com, inertia=inertia)
        out.append(converted)
        previous_a, previous_alpha = a, alpha
    if previous_a != 0.0 or previous_alpha != 0.0:
        out.append({"a": previous_a, "alpha": previous_alpha, "joint": "fixed", "name": "tool"})
    return out


def _obeys_triangle(inertia) -> bool:
    try:
        check_inertia(inertia, what="link")
    except ModelError:
        return False
    return True


def _number(x) -> str:
    try:
        value = float(x)
    except (TypeError, jax.errors.ConcretizationTypeError):
        return "traced"
    return f"{value:.6g}" if value != 0.0 else "0"


def _degrees(x) -> str:
    try:
        value = math.degrees(float(x))
    except (TypeError, jax.errors.ConcretizationTypeError):
        return "traced"
    return f"{value:.6g}\N{DEGREE SIGN}" if value != 0.0 else "0\N{DEGREE SIGN}"


def _with_variable(variable, offset) -> str:
    if offset in ("0", "0\N{DEGREE SIGN}"):
        return variable
    return f"{variable} - {offset[1:]}" if offset.startswith("-") else f"{variable} + {offset}"


class Chain(AbstractModel):
    """A serial chain of links with a uniform gravity field.

    Parameters
    ----------
    links : sequence of Link
        From the base outwards; link ``i`` carries frame {i+1} (frame {0} is the base). Links
        may mix DH rows and general placements (:meth:`Link.from_placement`).
    gravity : array_like, shape (3,)
        Gravitational acceleration in the base frame (m/s^2). The default points along
        ``-z0``, the thesis's convention (z0 up).
    name : str
        A label for printing (e.g. the robot's name).

    Notes
    -----
    The coordinates are the joint variables of the non-fixed links, in order. The model's
    :attr:`parameters` are the links' standard inertial parameters, 10 per link (fixed
    links included), see :func:`inertial_parameters`. ``repr(chain)`` prints the chain as a
    DH table (a placement table if any link is not a DH row), like Corke's Robotics Toolbox.

    Examples
    --------
    A planar two-link arm in the horizontal plane (gravity along -z does no work):

    >>> import numpy as np
    >>> rod = dict(joint="revolute", mass=1.0, com=[0.5, 0, 0], inertia=np.diag([0, 1/12, 1/12]))
    >>> arm = Chain([Link(**rod), Link(a=1.0, **rod)])
    >>> arm.n_dof, arm.coordinate_names
    (2, ('q1', 'q2'))
    """

    links: tuple[Link, ...]
    gravity: jax.Array
    name: str = eqx.field(static=True)

    def __init__(self, links: Sequence[Link], gravity=(0.0, 0.0, -9.81), *, name: str = ""):
        links = tuple(links)
        if not links:
            raise ModelError("a Chain needs at least one link, got none")
        for index, link in enumerate(links):
            if not isinstance(link, Link):
                raise ModelError(f"links[{index}] must be a robotadapt.Link, got {type(link).__name__}")
        if all(link.joint == "fixed" for link in links):
            raise ModelError("a Chain needs at least one revolute or prismatic joint; all links are fixed")
        self.links = links
        self.gravity = jnp.asarray(gravity, dtype=float)
        if self.gravity.shape != (3,):
            raise ModelError(f"gravity must have shape (3,), got {self.gravity.shape}")
        self.name = str(name)

    # -- DH tables -------------------------------------------------------------------------

    @classmethod
    def from_dh(cls, table, convention: str = "standard", *, gravity=(0.0, 0.0, -9.81), name: str = "") -> Chain:
        """A chain from a DH table in either convention.

        Parameters
        ----------
        table : sequence of rows
            One row per link, base outwards. A row is a mapping with keys ``a, alpha, d,
            theta`` (m, rad; ``theta``/``d`` are the offsets the joint variable adds to),
            ``joint`` (default ``"revolute"``) and optionally the body ``mass, com, inertia``
            (kg, m, kg m^2 about the COM, in the row's own frame {i}), ``name``, ``limits``
            and ``physical`` (see :class:`Link`); or a sequence ``(a, alpha, d, theta[, joint])`` for a massless row.
        convention : {"standard", "modified"}
            ``"standard"`` (Denavit-Hartenberg as in Paul, Spong and RTB's ``DHRobot``):
            frame {i} on frame {i-1} is ``RotZ(theta_i) TransZ(d_i) TransX(a_i) RotX(alpha_i)``
            and joint ``i`` moves about ``z_{i-1}``. ``"modified"`` (Craig): ``RotX(alpha_{i-1})
            TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)``, joint ``i`` about ``z_i``, the
            :class:`Link` constructor's convention.
        gravity : array_like, shape (3,)
            m/s^2 in the base frame.
        name : str

        Returns
        -------
        Chain
            Always of modified-DH links. A standard table becomes modified rows with the
            ``a, alpha`` of the row before (zero for the first); each body is moved from the
            standard frame {i} into the modified frame by ``TransX(a_i) RotX(alpha_i)``, and a
            nonzero last ``a_n, alpha_n`` becomes a massless fixed ``"tool"`` link, so the
            chain's last frame is the standard frame {n}.

        Examples
        --------
        >>> import numpy as np
        >>> two_link = [dict(a=1.0, mass=1.0, com=[-0.5, 0, 0]), dict(a=1.0, mass=1.0, com=[-0.5, 0, 0])]
        >>> arm = Chain.from_dh(two_link, "standard")
        >>> [round(float(v), 12) for v in arm.links[1].com], arm.links[-1].name
        ([0.5, 0.0, 0.0], 'tool')
        """
        if convention not in CONVENTIONS:
            raise ModelError(f"convention must be one of {CONVENTIONS}, got {convention!r}")
        if isinstance(table, (str, Mapping)) or not isinstance(table, Sequence) or not table:
            raise ModelError(f"a DH table is a non-empty sequence of rows, got {table!r}")
        rows = [_dh_row(row, index) for index, row in enumerate(table)]
        if convention == "standard":
            rows = _standard_to_modified(rows)
        return cls([Link(**row) for row in rows], gravity=gravity, name=name)

    def to_dh(self, convention: str = "modified") -> list[dict]:
        """The chain as a DH table, the inverse of :meth:`from_dh`.

        Parameters
        ----------
        convention : {"modified", "standard"}

        Returns
        -------
        list of dict
            One row per link with keys ``a, alpha, d, theta, joint, mass, com, inertia, name,
            limits, physical`` (floats and NumPy arrays), bodies in the row's frame;
            ``physical`` is False where the inertia breaks the triangle inequality.

        Raises
        ------
        ModelError
            If a link is not a DH row (a general placement has no DH form here), or, for the
            standard convention, if the first link has a nonzero ``a`` or ``alpha`` (a base
            offset a standard table cannot hold).

        Notes
        -----
        For the standard convention a massless last fixed link with ``d = theta = 0`` (the
        ``"tool"`` frame :meth:`from_dh` adds) becomes the last row's ``a_n, alpha_n``.

        Examples
        --------
        >>> arm = Chain.from_dh([(1.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)], "standard")
        >>> [row["a"] for row in arm.to_dh("modified")], [row["a"] for row in arm.to_dh("standard")]
        ([0.0, 1.0, 1.0], [1.0, 1.0])
        """
        if convention not in CONVENTIONS:
            raise ModelError(f"convention must be one of {CONVENTIONS}, got {convention!r}")
        for index, link in enumerate(self.links):
            if not link.is_dh:
                raise ModelError(
                    f"link {link.name or index + 1!r} is placed by a general transform, not a DH row; "
                    f"to_dh needs a chain of DH links (print the chain for its placement table)"
                )
        rows = [
            dict(a=float(link.a), alpha=float(link.alpha), d=float(link.d), theta=float(link.theta),
                 joint=link.joint, mass=float(link.mass), com=np.asarray(link.com, dtype=float),
                 inertia=np.asarray(link.inertia, dtype=float), name=link.name, limits=link.limits,
                 physical=_obeys_triangle(link.inertia))
            for link in self.links
        ]
        if convention == "modified":
            return rows
        if rows[0]["a"] != 0.0 or rows[0]["alpha"] != 0.0:
            raise ModelError(
                f"the first link has a = {rows[0]['a']!r}, alpha = {rows[0]['alpha']!r}: a base offset that a "
                f"standard DH table cannot hold; use convention='modified'"
            )
        tool = rows[-1]
        last_a = last_alpha = 0.0
        if tool["joint"] == "fixed" and tool["d"] == 0.0 and tool["theta"] == 0.0 and tool["mass"] == 0.0 \
                and not np.any(tool["inertia"]):
            last_a, last_alpha = tool["a"], tool["alpha"]
            rows = rows[:-1]
        out = []
        for index, row in enumerate(rows):
            a, alpha = (rows[index + 1]["a"], rows[index + 1]["alpha"]) if index + 1 < len(rows) else (last_a, last_alpha)
            # Inverse of from_dh: the body from the modified frame back into the standard frame {i}.
            back = _rot_x(alpha).T
            mass, com, inertia = transform_body(back, -back @ np.array([a, 0.0, 0.0]), row["mass"], row["com"],
                                                row["inertia"])
            out.append({**row, "a": a, "alpha": alpha, "mass": mass, "com": com, "inertia": inertia})
        return out

    # -- structure -------------------------------------------------------------------------

    @property
    def n_links(self) -> int:
        return len(self.links)

    @property
    def joint_kinds(self) -> tuple[str, ...]:
        """Joint kind of every link, fixed ones included."""
        return tuple(link.joint for link in self.links)

    @property
    def n_dof(self) -> int:
        return sum(kind != "fixed" for kind in self.joint_kinds)

    @property
    def coordinate_kinds(self) -> tuple[str, ...]:
        return tuple(kind for kind in self.joint_kinds if kind != "fixed")

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return tuple(f"q{k + 1}" for k in range(self.n_dof))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The names of the moving links (their joints), one per coordinate."""
        return tuple(link.name for link in self.links if link.joint != "fixed")

    @property
    def limits(self) -> JointLimits:
        """Joint limits per coordinate: a :class:`JointLimits` of arrays of shape ``(n_dof,)``.

        Examples
        --------
        >>> arm = Chain([Link(limits=(-1.0, 1.0)), Link(joint="prismatic", limits={"effort": 50.0})])
        >>> arm.limits.upper.tolist(), arm.limits.effort.tolist()
        ([1.0, inf], [inf, 50.0])
        """
        moving = [link.limits for link in self.links if link.joint != "fixed"]
        return JointLimits(*(np.array(values, dtype=float) for values in zip(*moving)))

    @property
    def parameters(self) -> jax.Array:
        return inertial_parameters(self)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(
            f"{name}_{link.name or index + 1}"
            for index, link in enumerate(self.links)
            for name in PARAMETER_NAMES
        )

    def inverse_dynamics_with(self, params, q, qd, qdd, *, gravity: bool = True):
        from ..dynamics.rnea import rnea_with_parameters

        return rnea_with_parameters(self, params, q, qd, qdd, gravity=gravity)

    # -- printing --------------------------------------------------------------------------

    def _table(self):
        """Header and rows of the printed table (strings)."""
        dh = all(link.is_dh for link in self.links)
        if dh:
            header = ["j", "link", "joint", "a", "alpha", "d", "theta", "m", "q range"]
        else:
            header = ["j", "link", "joint", "xyz", "rpy", "axis", "m", "q range"]
        rows, coordinate = [], 0
        for index, link in enumerate(self.links):
            variable = ""
            if link.joint != "fixed":
                coordinate += 1
                variable = f"q{coordinate}"
            lower, upper = link.limits.lower, link.limits.upper
            span = "" if link.joint == "fixed" or (math.isinf(lower) and math.isinf(upper)) else \
                (f"[{math.degrees(lower):.4g}\N{DEGREE SIGN}, {math.degrees(upper):.4g}\N{DEGREE SIGN}]"
                 if link.joint == "revolute" else f"[{lower:.4g}, {upper:.4g}] m")
            cells = [str(index + 1), link.name, link.joint]
            if dh:
                d, theta = _number(link.d), _degrees(link.theta)
                if link.joint == "revolute":
                    theta = _with_variable(variable, theta)
                elif link.joint == "prismatic":
                    d = _with_variable(variable, d)
                cells += [_number(link.a), _degrees(link.alpha), d, theta]
            else:
                try:
                    rotation, translation, axis = link.placement()
                    cells += [" ".join(_number(v) for v in translation),
                              " ".join(_number(v) for v in rotation_to_rpy(rotation)),
                              "" if axis is None else " ".join(_number(v) for v in axis)]
                except (TypeError, jax.errors.ConcretizationTypeError):
                    cells += ["traced"] * 3
            cells += [_number(link.mass), span]
            rows.append(cells)
        return dh, header, rows

    def _title(self, dh):
        label = f"Chain {self.name!r}" if self.name else "Chain"
        kind = "modified DH" if dh else "placements: origin xyz (m), rpy (rad), joint axis"
        gravity = ", ".join(_number(g) for g in np.asarray(self.gravity)) if _is_concrete(self.gravity) else "traced"
        return f"{label}: {self.n_dof} dof, {self.n_links} links, {kind}; gravity ({gravity}) m/s^2"

    def __repr__(self) -> str:
        dh, header, rows = self._table()
        widths = [max(len(r[k]) for r in [header, *rows]) for k in range(len(header))]

        def line(cells):
            return "  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip()

        rule = "-" * len(line(header))
        return "\n".join([self._title(dh), line(header), rule, *(line(r) for r in rows)])

    def _repr_html_(self) -> str:
        dh, header, rows = self._table()
        head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
        return (f"<table><caption>{html.escape(self._title(dh))}</caption>"
                f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")


def inertial_parameters(chain: Chain) -> jax.Array:
    """Standard inertial parameters of every link, link by link.

    Returns
    -------
    jax.Array, shape (10 * n_links,)
        Per link ``(m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)``, inertia about the
        link frame's origin (kg, kg m, kg m^2). ``regressor(chain, ...) @ inertial_parameters(chain)``
        equals ``rnea(chain, ...)``.
    """
    return jnp.concatenate([link.inertial_parameters for link in chain.links])
