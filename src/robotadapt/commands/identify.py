"""``robotadapt identify --model MODEL --data LOG --out DIR``: a model's parameters from a log.

Writes into ``DIR`` (each file atomically):

* ``parameters.json`` -- base parameters (name, expression in the model's parameters, value,
  standard error, relative error, OLS value), condition numbers, residuals, the filter and
  cut-off used and, for a chain, the physically consistent standard parameters;
* ``validation.md`` -- held-out torque residuals (the last ``--holdout`` of the log) against
  the measured torques, and ``validation.png``: measured, predicted and residual torques there;
* ``nominal.toml`` -- for ``sam-simple`` and ``sam-simple-augmented``: the
  ``[controllers.parameters]`` table (and ``gravity_nominal``) that gives a scenario's
  controller model the identified base parameters.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from .._io import write_text_atomic
from ..errors import ConfigError

MODELS = {
    "sam-simple": "the SAM's RP controller model in the lumped parameters P of eq 3.28 (nominal Table 4.2)",
    "sam-simple-augmented": "the same plus the gravity column theta_g f_A(x) of the augmented controller model",
    "sam-complex": "the constrained 3R SAM in (theta1, x), standard parameters of its chain (nominal Table 4.1 true)",
    "sam-simple-chain": "the SAM's RP model as a chain of standard inertial parameters (nominal Table 4.2)",
}
"""Model names accepted by ``robotadapt identify``."""

def _robots():
    """The built-in robot chains by name (:mod:`robotadapt.robots`), nominal values as shipped."""
    from .. import robots

    return robots


NOMINAL_SET = "table-4.2-estimated"
SAM_COORDINATES = ("theta1", "x")
"""Column names of the SAM models' coordinates in ``robotadapt run`` logs (either model)."""


def build_model(name: str):
    """The model (with nominal parameters) of a ``--model`` name."""
    from .. import sam

    if name == "sam-simple":
        return sam.simple_parameter_model(sam.TABLE_4_2_ESTIMATED)
    if name == "sam-simple-augmented":
        from ..study.sam_terms import augmented_simple_model, sam_gravity_parameter

        return augmented_simple_model(sam.TABLE_4_2_ESTIMATED,
                                      gravity_nominal=sam_gravity_parameter(sam.TABLE_4_2_ESTIMATED))
    if name == "sam-complex":
        return sam.complex_model(sam.TABLE_4_1_TRUE)
    if name == "sam-simple-chain":
        return sam.simple_chain(sam.TABLE_4_2_ESTIMATED)
    if name in _robots().list_robots():
        return _robots().robot(name)
    raise ConfigError(f"unknown model {name!r}; known models are {', '.join(model_names())}")


def model_names() -> tuple[str, ...]:
    """Every ``--model`` name: the SAM models, then the built-in robots."""
    return (*MODELS, *_robots().list_robots())


def _description() -> str:
    """The subcommand's description, listing every model (the built-in robots' names import the model layer)."""
    listing = "; ".join(f"{name}: {description}" for name, description in MODELS.items())
    listing += "; and the built-in robots " + ", ".join(_robots().list_robots()) + " (robotadapt.robots, as shipped)"
    return f"Fit a model's base parameters to a log of q and tau by weighted least squares. Models: {listing}."


def register(subparsers) -> None:
    """Add the ``identify`` subcommand to ``subparsers``.

    Its description is :func:`_description`, a function that the command line's parser
    (:class:`robotadapt.cli.CommandParser`) calls only when the help is printed: finding the
    built-in robots' names imports JAX, which ``robotadapt --help`` does not need.
    """
    parser = subparsers.add_parser(
        "identify",
        help="identify a model's base parameters from a log (CSV, Parquet, netCDF)",
        description=_description,
    )
    parser.add_argument("--model", required=True, metavar="MODEL",
                        help=f"one of {', '.join(MODELS)} or a built-in robot (the list above)")
    parser.add_argument("--data", metavar="LOG",
                        help="log with columns t, q_<c>, tau_<c> (optionally qd_<c>, qdd_<c>)")
    parser.add_argument("--out", metavar="DIR", help="output directory (created)")
    parser.add_argument("--base", action="store_true",
                        help="only print the model's base parameters (in the thesis's symbols); no log needed")
    parser.add_argument("--latex", action="store_true", help="with --base: print LaTeX")
    parser.add_argument("--friction", default="", metavar="TERMS",
                        help="comma-separated friction terms per joint: viscous, coulomb, offset")
    parser.add_argument("--holdout", type=float, default=0.25,
                        help="fraction of the log, at its end, kept for validation (default 0.25)")
    parser.add_argument("--cutoff", type=float, default=None, metavar="HZ",
                        help="low-pass cut-off (default: 5 x the motion bandwidth)")
    parser.add_argument("--ols", action="store_true", help="ordinary instead of weighted least squares")
    parser.add_argument("--mismatch", action="store_true",
                        help="with --model sam-simple: the thesis's mismatch study (the simple model and its "
                             "gravity-column form identified from the complex plant's data: --data, default "
                             "open-loop data of the plant) -> mismatch.md, mismatch.png, mismatch.json in --out")
    parser.set_defaults(handler=run)


def _mismatch(args) -> int:
    """``--mismatch``: what no parameter of the simple model can absorb, written into ``args.out``."""
    from ..identify import sam_mismatch

    if args.model != "sam-simple":
        raise ConfigError(f"--mismatch is the SAM's study: use it with --model sam-simple, not {args.model!r}")
    if args.out is None:
        raise ConfigError("--mismatch needs --out DIR for its table and figure")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r} exists and is not a directory")
    study = sam_mismatch(args.data)
    source = "open-loop data of the complex plant" if args.data is None else f"the log {args.data}"
    write_text_atomic(out / "mismatch.md", f"# The SAM's model mismatch, identified from {source}\n\n"
                      + study.to_markdown() + "\n![residual force on x](mismatch.png)\n")
    document = {"source": source, "tables": study.tables, "rms_x_N": study.rms_x,
                "x_bins_m": study.x_bins.tolist(), "residual_x_N": study.residual_x.tolist(),
                "residual_x_augmented_N": study.residual_x_augmented.tolist(),
                "plant_gravity_x_N": study.plant_gravity_x.tolist()}
    write_text_atomic(out / "mismatch.json", json.dumps(document, indent=2) + "\n")
    study.plot(out / "mismatch.png")
    print(study.to_markdown(), end="")
    print(f"wrote mismatch.md, mismatch.json, mismatch.png in {out}")
    return 0


def _nominal_snippet(result, log, model_name) -> str | None:
    """TOML lines giving the SAM simple (or augmented) controller model the identified base parameters."""
    from .. import sam

    if tuple(result.base_parameters.names[:2]) != ("Izz1+Iyy2+m1*Lc1^2", "m2+m3"):
        return None
    inertia, mass = result.base["Izz1+Iyy2+m1*Lc1^2"], result.base["m2+m3"]
    table = sam.TABLE_4_2_ESTIMATED
    izz1 = inertia - table["Iyy2"] - table["m1"] * table["Lc1"] ** 2
    m2 = mass - table["m3"]
    lines = [
        f"# robotadapt identify --model {model_name} --data {log}",
        f"# Identified base parameters: Izz1+Iyy2+m1*Lc1^2 = {inertia:.6g} kg m^2 (+- {result.std_error['Izz1+Iyy2+m1*Lc1^2']:.3g}),",
        f"# m2+m3 = {mass:.6g} kg (+- {result.std_error['m2+m3']:.3g}). Only these sums act on the simple model, so the",
        f"# other {NOMINAL_SET} values are kept and Izz1 and m2 carry the identified sums.",
        f"# Paste into a [[controllers]] table (model = \"{model_name}\").",
        f'parameter_set = "{NOMINAL_SET}"',
        *([f"gravity_nominal = {result.base['theta_g']!r}"] if "theta_g" in result.base else []),
        "[controllers.parameters]",
        f"Izz1 = {izz1!r}",
        f"m2 = {m2!r}",
    ]
    if izz1 < 0.0 or m2 < 0.0:
        lines.insert(4, "# WARNING: a negative value: the identified sum is below the fixed part of Table 4.2; "
                        "lower Iyy2, m1 Lc1^2 or m3 instead")
    return "\n".join(lines) + "\n"


def _validation_text(result, log) -> str:
    lines = [f"# Validation of the identified model ({log})", ""]
    if result.validation is None:
        return "\n".join(lines + ["No samples were held out (--holdout 0)."]) + "\n"
    v = result.validation
    lines += [f"Held-out samples: {v['samples']} from t = {v['t_start']:.4g} s (not used in the fit).", "",
              "| coordinate | residual RMS | residual max | measured RMS | RMS ratio |",
              "|---|---|---|---|---|"]
    for name in result.model.coordinate_names:
        row = v[name]
        ratio = row["rms"] / row["measured_rms"] if row["measured_rms"] > 0 else math.nan
        lines.append(f"| {name} | {row['rms']:.4g} | {row['max']:.4g} | {row['measured_rms']:.4g} | {ratio:.3g} |")
    lines += ["", "Fit residual RMS: " + ", ".join(f"{n} {r['rms']:.4g}" for n, r in result.residual.items()),
              f"Condition number (weighted base regressor): {result.condition_number:.4g}; "
              f"with unit-norm columns {result.condition_number_scaled:.4g}."]
    return "\n".join(lines) + "\n"


def print_base(name: str, latex: bool = False, model=None) -> None:
    """Print the base parameters of a ``--model`` name (or of ``model``, labelled ``name``).

    The SAM chains are written in the thesis's symbols; other models in their standard
    parameters' names.
    """
    from ..dynamics.symbolic import SAM_COMPLEX_SYMBOLS, SAM_SIMPLE_SYMBOLS
    from ..identify import base_parameters, chain_parameter_expressions

    model = build_model(name) if model is None else model
    base = base_parameters(model)
    chain, symbols = {"sam-complex": (getattr(model, "base", None), SAM_COMPLEX_SYMBOLS),
                      "sam-simple-chain": (model, SAM_SIMPLE_SYMBOLS)}.get(name, (None, None))
    expressions = base.expressions if chain is None else base.substitute(chain_parameter_expressions(chain, symbols))
    import sympy as sp

    print(f"{base.count} base parameters of {name} (rank tolerance {base.tolerance:g}):")
    for k, (label, expression) in enumerate(zip(base.names, expressions), 1):
        text = sp.latex(expression) if latex else sp.sstr(expression)
        print(f"  {k}. {text}" + ("" if chain is None else f"    [{label}]"))


def _validation_plot(result, path) -> None:
    """Measured and predicted held-out torques per coordinate, with the residual (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .._io import atomic_path

    data = result.held_out
    names = result.model.coordinate_names
    figure, axes = plt.subplots(len(names), 1, figsize=(7.0, 2.4 * len(names)), sharex=True, squeeze=False)
    for j, (axis, name) in enumerate(zip(axes[:, 0], names)):
        axis.plot(data["t"], data["measured"][:, j], label="measured (filtered)")
        axis.plot(data["t"], data["predicted"][:, j], "--", label="predicted")
        axis.plot(data["t"], data["measured"][:, j] - data["predicted"][:, j], label="residual")
        axis.set_ylabel(f"{name} force")
        axis.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("t (s), held-out samples")
    figure.tight_layout()
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format="png")
    plt.close(figure)


def run(args) -> int:
    """Fit ``args.model`` to ``args.data`` and write the outputs into ``args.out``; returns 0."""
    from ..identify import fit

    if args.base:
        print_base(args.model, args.latex)
        return 0
    if args.mismatch:
        return _mismatch(args)
    missing = [option for option, value in (("--data", args.data), ("--out", args.out)) if value is None]
    if missing:
        raise ConfigError(f"identify needs {' and '.join(missing)} (or --base to print the base parameters only)")
    model = build_model(args.model)
    friction = [term.strip() for term in args.friction.split(",") if term.strip()]
    result = fit(model, args.data, weighted=not args.ols, friction=friction, holdout=args.holdout,
                 cutoff=args.cutoff, aliases=SAM_COORDINATES)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r} exists and is not a directory")
    data = {"model": args.model, "log": str(args.data), "units": "SI (kg, m, kg m^2; forces N m or N)",
            **result.to_dict()}
    write_text_atomic(out / "parameters.json", json.dumps(data, indent=2) + "\n")
    write_text_atomic(out / "validation.md", _validation_text(result, args.data))
    if result.held_out is not None:
        _validation_plot(result, out / "validation.png")
    snippet = _nominal_snippet(result, args.data, args.model)
    if snippet is not None:
        write_text_atomic(out / "nominal.toml", snippet)
    print(f"{result.base_parameters.count} base parameters of {args.model} from {result.n_samples} samples "
          f"(cut-off {result.preparation.cutoff_hz:.3g} Hz, condition number {result.condition_number:.3g}):")
    for name, value in result.base.items():
        print(f"  {name} = {value:.6g} +- {result.std_error[name]:.3g}")
    written = [name for name in ("parameters.json", "validation.md", "validation.png", "nominal.toml")
               if (out / name).exists()]
    print(f"wrote {', '.join(written)} in {out}")
    return 0
