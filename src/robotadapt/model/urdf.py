"""Serial chains from URDF files.

The XML is read by `yourdfpy <https://github.com/clemense/yourdfpy>`_ (origins as 4x4
matrices, axes, limits, inertials, mimic tags); this module only checks what a serial
:class:`~robotadapt.Chain` can hold and turns each joint on the root-to-tip path into a
:meth:`Link.from_placement <robotadapt.Link.from_placement>`:

* ``revolute`` and ``continuous`` (a revolute joint without position limits) become
  ``"revolute"`` links, ``prismatic`` ones ``"prismatic"``, ``fixed`` ones ``"fixed"`` links
  (kept as frames, so a tool frame stays the chain's last frame);
* each link frame is the URDF child link frame: ``<origin xyz rpy>`` then the motion about or
  along ``<axis>`` (normalised);
* the body is the child link's ``<inertial>``: its COM is the inertial origin and its
  inertia is rotated from the inertial frame into the link frame (``R I R^T``);
* ``<limit lower upper velocity effort>`` are kept as :class:`~robotadapt.model.chain.JointLimits`;
* a tree is reduced to the path from ``root`` to ``tip``: every joint off the path is frozen at
  zero and the bodies of its subtree are lumped into the path link it hangs from
  (:func:`~robotadapt.model.inertia.combine_bodies`). The root link is the fixed base, its
  own inertia plays no part.

Anything else (floating or planar joints, mimic joints and closed loops on the path, moving
links without ``<inertial>``, malformed XML) raises :class:`~robotadapt.errors.ModelError`
naming the joint or link.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import ModelError
from .chain import Chain, JointLimits, Link
from .inertia import combine_bodies, transform_body

_KINDS = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic", "fixed": "fixed"}


def _parse(path):
    """The yourdfpy model of the file at ``path`` (XML checked strictly first)."""
    from lxml import etree
    import yourdfpy

    if not os.path.isfile(path):
        raise ModelError(f"URDF file {path!r} does not exist; check the path")
    try:
        root = etree.parse(path).getroot()
    except etree.XMLSyntaxError as error:
        raise ModelError(f"{path}: malformed XML ({error}); fix the file so it is well-formed XML") from error
    if root.tag != "robot":
        raise ModelError(f"{path}: the root element is <{root.tag}>, a URDF has <robot>; is this a URDF file?")
    try:
        return yourdfpy.URDF.load(path, build_scene_graph=False, build_collision_scene_graph=False,
                                  load_meshes=False, load_collision_meshes=False).robot
    except (KeyError, AttributeError, ValueError, TypeError) as error:
        raise ModelError(
            f"{path}: not a valid URDF ({type(error).__name__}: {error}); every <link> and <joint> needs a "
            f"name, every <joint> a <parent link=...> and a <child link=...>, and numbers must be numbers"
        ) from error


def _body(path, link):
    """``(mass, com, inertia)`` of a URDF link in its own frame, or None without <inertial>."""
    inertial = link.inertial
    if inertial is None:
        return None
    if inertial.mass is None:
        raise ModelError(f"{path}: link {link.name!r} has an <inertial> without <mass value=...>; add its mass")
    origin = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, dtype=float)
    inertia = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
    # The inertia is about the COM in the inertial frame's axes: rotate it into the link frame.
    return transform_body(origin[:3, :3], origin[:3, 3], inertial.mass, np.zeros(3), inertia)


def load_urdf(path, *, root: str | None = None, tip: str | None = None, gravity=(0.0, 0.0, -9.81)) -> Chain:
    """A serial :class:`~robotadapt.Chain` from a URDF file.

    Parameters
    ----------
    path : str or os.PathLike
        The URDF file (plain URDF; run xacro first for ``.xacro`` files). Meshes are not read.
    root : str, optional
        Name of the link that is the fixed base (its frame is the base frame {0}); default the
        URDF's root link.
    tip : str, optional
        Name of the last link of the chain; default the only leaf below ``root`` (required when
        the tree has several).
    gravity : array_like, shape (3,)
        Gravitational acceleration in the root link's frame (m/s^2).

    Returns
    -------
    Chain
        One link per joint on the path from ``root`` to ``tip``, named after the joint's child
        link; coordinates in path order, limits on :attr:`Chain.limits`. See the module
        docstring for the conventions.

    Raises
    ------
    ModelError
        For malformed XML, unknown or unsupported joint types (floating, planar), mimic joints
        or closed loops on the path, a moving link without ``<inertial>``, an unknown
        ``root``/``tip``, a ``tip`` not below ``root``, or an unphysical inertia.

    Examples
    --------
    >>> import robotadapt as ra
    >>> from robotadapt.robots import ur5_urdf_path
    >>> arm = load_urdf(ur5_urdf_path())
    >>> arm.n_dof, arm.links[-1].name
    (6, 'ee_link')
    """
    path = os.fspath(path)
    robot = _parse(path)
    links = {link.name: link for link in robot.links}
    parent_joint = {}
    children = {name: [] for name in links}
    for joint in robot.joints:
        for end in (joint.parent, joint.child):
            if end not in links:
                raise ModelError(f"{path}: joint {joint.name!r} refers to link {end!r}, which is not defined; "
                                 f"add <link name={end!r}> or fix the joint")
        if joint.child in parent_joint:
            raise ModelError(
                f"{path}: link {joint.child!r} is the child of joints {parent_joint[joint.child].name!r} and "
                f"{joint.name!r}: a closed loop, which a serial chain cannot hold; remove one of the joints"
            )
        parent_joint[joint.child] = joint
        children[joint.parent].append(joint)

    roots = [name for name in links if name not in parent_joint]
    if root is None:
        if len(roots) != 1:
            raise ModelError(f"{path}: the URDF has {len(roots)} root links {roots} (links that are no joint's child); "
                             f"a robot has one, give root=... or fix the file")
        root = roots[0]
    elif root not in links:
        raise ModelError(f"{path}: root link {root!r} is not in the URDF; its links are {sorted(links)}")

    def below(name):
        found, stack = [], [name]
        while stack:
            current = stack.pop()
            found.append(current)
            stack.extend(joint.child for joint in children[current])
        return found

    if tip is None:
        leaves = [name for name in below(root) if not children[name]]
        if len(leaves) != 1:
            raise ModelError(f"{path}: the tree below {root!r} has {len(leaves)} end links {sorted(leaves)}; "
                             f"choose the chain's end with tip=...")
        tip = leaves[0]
    elif tip not in links:
        raise ModelError(f"{path}: tip link {tip!r} is not in the URDF; its links are {sorted(links)}")

    path_joints = []
    current = tip
    while current != root:
        if current not in parent_joint:
            raise ModelError(f"{path}: tip link {tip!r} is not below root link {root!r}; choose links on one branch")
        joint = parent_joint[current]
        path_joints.append(joint)
        current = joint.parent
        if len(path_joints) > len(robot.joints):
            raise ModelError(f"{path}: the joints above {tip!r} form a cycle; a URDF must be a tree")
    path_joints.reverse()
    if not path_joints:
        raise ModelError(f"{path}: root and tip are the same link {root!r}; the chain needs at least one joint")
    on_path = {joint.name for joint in path_joints}

    def lumped(joint):
        """Bodies of the subtree hanging from ``joint`` (frozen at zero), in the joint's parent frame."""
        origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
        body = _body(path, links[joint.child])
        bodies = [] if body is None else [body]
        for child in children[joint.child]:
            bodies.extend(lumped(child))
        return [transform_body(origin[:3, :3], origin[:3, 3], *b) for b in bodies]

    chain_links = []
    for joint in path_joints:
        where = f"{path}: joint {joint.name!r}"
        if joint.type not in _KINDS:
            known = "floating and planar joints have several coordinates" if joint.type in ("floating", "planar") \
                else "it is not a URDF joint type"
            raise ModelError(f"{where} has type {joint.type!r}, which a serial chain cannot hold ({known}); "
                             f"use revolute, continuous, prismatic or fixed")
        if joint.mimic is not None:
            raise ModelError(f"{where} mimics joint {joint.mimic.joint!r}: coupled joints are not supported; "
                             f"remove the <mimic> tag (the joint becomes independent) or choose a tip before it")
        kind = _KINDS[joint.type]
        child = links[joint.child]
        body = _body(path, child)
        if body is None and kind != "fixed":
            raise ModelError(f"{path}: link {child.name!r} moves with joint {joint.name!r} but has no <inertial>; "
                             f"give it <inertial> with <mass> and <inertia> (zeros for a massless link)")
        branches = [b for j in children[child.name] if j.name not in on_path for b in lumped(j)]
        if branches:
            body = combine_bodies(([] if body is None else [body]) + branches)
        mass, com, inertia = body if body is not None else (0.0, np.zeros(3), np.zeros((3, 3)))
        limits = None
        if kind != "fixed" and joint.limit is not None:
            bounded = joint.type != "continuous"
            limits = JointLimits(
                lower=joint.limit.lower if bounded and joint.limit.lower is not None else -np.inf,
                upper=joint.limit.upper if bounded and joint.limit.upper is not None else np.inf,
                velocity=joint.limit.velocity if joint.limit.velocity else np.inf,
                effort=joint.limit.effort if joint.limit.effort else np.inf,
            )
        origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
        axis = np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.asarray(joint.axis, dtype=float)
        if kind != "fixed" and not np.linalg.norm(axis) > 0.0:
            raise ModelError(f"{where} has the zero axis {axis.tolist()}; give <axis xyz=...> a direction")
        try:
            chain_links.append(Link.from_placement(
                rotation=origin[:3, :3], translation=origin[:3, 3], axis=axis, joint=kind, mass=mass, com=com,
                inertia=inertia, name=child.name, limits=limits))
        except ModelError as error:
            raise ModelError(f"{path}: {error}") from error
    if all(link.joint == "fixed" for link in chain_links):
        raise ModelError(f"{path}: every joint from {root!r} to {tip!r} is fixed; the chain needs a moving joint")
    return Chain(chain_links, gravity=gravity, name=robot.name or "")
