"""``robotadapt derive MODEL``: print a model's symbolic equations of motion.

The equations ``tau = M(q) qdd + V(q, qd) + G(q)`` come from the same Newton-Euler
recursion as the simulations (:func:`robotadapt.dynamics.symbolic.derive`), written in the
thesis's symbols. ``M`` is printed as its upper triangle, then ``V`` and ``G``, the last
frame's origin and the parameter values (Table 4.1 "True"); ``--latex`` prints an
``aligned`` block instead.
"""

from __future__ import annotations

from ..dynamics import symbolic
from ..errors import ConfigError

MODELS = {
    "sam-simple": (symbolic.sam_simple_equations, "the SAM's RP controller model, eq 2.8/2.9"),
    "sam-complex": (symbolic.sam_complex_equations,
                    'the SAM\'s unconstrained 3R model, Appendix A "Initial Results" (corrected)'),
}
"""Model names accepted by ``robotadapt derive``, with their builders and descriptions."""


def register(subparsers) -> None:
    """Add the ``derive`` subcommand to ``subparsers``."""
    listing = "; ".join(f"{name}: {description}" for name, (_, description) in MODELS.items())
    parser = subparsers.add_parser(
        "derive",
        help="print a model's symbolic equations of motion M, V, G",
        description=f"Print tau = M(q) qdd + V(q, qd) + G(q) in closed form. Models: {listing}.",
    )
    parser.add_argument("model", metavar="MODEL", help=f"one of {', '.join(MODELS)}")
    parser.add_argument("--latex", action="store_true", help="print LaTeX instead of plain text")
    parser.add_argument("--no-simplify", dest="simplify", action="store_false",
                        help="skip simplification (fast; the raw recursion is long and unreadable)")
    parser.set_defaults(handler=run)


def run(args) -> int:
    """Derive and print the equations of ``args.model``; returns the exit status."""
    if args.model not in MODELS:
        raise ConfigError(f"unknown model {args.model!r}; known models are {', '.join(MODELS)}")
    build, _ = MODELS[args.model]
    equations = build(simplify=args.simplify)
    print(equations.to_latex() if args.latex else equations.to_text())
    return 0
