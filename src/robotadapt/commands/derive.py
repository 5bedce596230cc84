"""``robotadapt derive``: print a robot's symbolic equations of motion.

The equations ``tau = M(q) qdd + V(q, qd) + G(q)`` come from the same Newton-Euler
recursion as the simulations (:func:`robotadapt.dynamics.symbolic.derive`). ``MODEL`` is a
SAM model, written in the thesis's symbols with the Table 4.1 "True" values;
``--builtin NAME`` derives a built-in robot (:func:`robotadapt.robots.list_robots`) and
``--urdf PATH`` an arm read from a URDF file (:func:`robotadapt.load_urdf`; ``--root`` and
``--tip`` choose the chain), with numbers only or, with ``--symbolic``, every nonzero body
constant and gravity component as a symbol (:func:`robotadapt.dynamics.symbolic.derive_robot`).
``M`` is printed as its upper triangle, then ``V`` and ``G``, the last frame's origin and the
symbols' values; ``--latex`` prints an ``aligned`` block instead. The SAM models are
simplified unless ``--no-simplify``; robots are not unless ``--simplify`` (seconds for two
joints, more than 5 minutes for six).
"""

from __future__ import annotations

import argparse

from ..errors import ConfigError
from . import _exit

MODELS = {
    "sam-simple": ("sam_simple_equations", "the SAM's RP controller model, eq 2.8/2.9"),
    "sam-complex": ("sam_complex_equations",
                    'the SAM\'s unconstrained 3R model, Appendix A "Initial Results" (corrected)'),
}
"""Model names accepted by ``robotadapt derive``: the name of their builder in
:mod:`robotadapt.dynamics.symbolic` (imported when the command runs: it imports sympy and
JAX) and their description."""


def register(subparsers) -> None:
    """Add the ``derive`` subcommand to ``subparsers``."""
    listing = "; ".join(f"{name}: {description}" for name, (_, description) in MODELS.items())
    parser = subparsers.add_parser(
        "derive",
        help="print a model's symbolic equations of motion M, V, G",
        description=f"Print tau = M(q) qdd + V(q, qd) + G(q) in closed form for a SAM model ({listing}), "
                    f"a built-in robot (--builtin NAME) or a URDF arm (--urdf PATH).",
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("model", metavar="MODEL", nargs="?", help=f"one of {', '.join(MODELS)}")
    source.add_argument("--builtin", metavar="NAME",
                        help="a built-in robot by name, e.g. planar_2r, puma560, ur5 (an unknown name lists them)")
    source.add_argument("--urdf", metavar="PATH", help="a URDF file (a serial chain, or a tree cut to --root..--tip)")
    parser.add_argument("--root", metavar="LINK", help="with --urdf: the base link (default the URDF's root link)")
    parser.add_argument("--tip", metavar="LINK", help="with --urdf: the last link (default the only leaf)")
    parser.add_argument("--symbolic", action="store_true",
                        help="with --builtin/--urdf: write every nonzero mass, COM, inertia, DH length and gravity "
                             "component as a symbol (default: numbers only)")
    parser.add_argument("--latex", action="store_true", help="print LaTeX instead of plain text")
    parser.add_argument("--base", action="store_true",
                        help="print the model's base parameters (the identifiable combinations of its inertial "
                             "parameters, robotadapt.identify.base_parameters) instead of M, V, G")
    parser.add_argument("--simplify", action=argparse.BooleanOptionalAction, default=None,
                        help="simplify every entry (default for the SAM models; --no-simplify prints the raw "
                             "recursion, fast and unreadable). Off by default for --builtin/--urdf: simplifying "
                             "takes about a second for 2 joints but more than 5 minutes for a 6-joint arm")
    parser.set_defaults(handler=run)


def run(args) -> int:
    """Derive and print the equations of ``args.model``, ``args.builtin`` or ``args.urdf``; returns the exit status."""
    from ..dynamics import symbolic

    if args.model is not None and args.model not in MODELS:
        raise ConfigError(f"unknown model {args.model!r}; known models are {', '.join(MODELS)} "
                          f"(or use --builtin NAME or --urdf PATH)")
    if args.base:
        return _print_base(args)
    if args.model is not None:
        extras = [flag for flag, given in (("--root", args.root), ("--tip", args.tip),
                                           ("--symbolic", args.symbolic)) if given]
        if extras:
            raise ConfigError(f"{', '.join(extras)}: only with --builtin or --urdf, not with the SAM model "
                              f"{args.model!r} (which is always in the thesis's symbols)")
        builder, _ = MODELS[args.model]
        equations = getattr(symbolic, builder)(simplify=args.simplify is not False)
    else:
        equations = symbolic.derive_robot(args.builtin, urdf=args.urdf, root=args.root, tip=args.tip,
                                          parameters="symbolic" if args.symbolic else "numeric",
                                          simplify=args.simplify is True)
    print(equations.to_latex() if args.latex else equations.to_text())
    return _exit.OK


def _print_base(args) -> int:
    """``--base``: the base parameters of the chosen model (the SAM models in the thesis's symbols)."""
    from .identify import print_base

    if args.model is not None:
        # The SAM's RP model as a chain, so the combinations come out in Izz1, m1, Lc1, ...
        print_base({"sam-simple": "sam-simple-chain"}.get(args.model, args.model), args.latex)
    elif args.builtin is not None:
        print_base(args.builtin, args.latex)
    else:
        from ..model.urdf import load_urdf

        print_base(args.urdf, args.latex, model=load_urdf(args.urdf, root=args.root, tip=args.tip))
    return _exit.OK
