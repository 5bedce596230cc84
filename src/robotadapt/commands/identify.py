"""``robotadapt identify --model MODEL --data LOG --out DIR``: a model's parameters from a log.

Writes into ``DIR`` (each file atomically):

* ``parameters.json`` -- base parameters (name, expression in the model's parameters, value,
  standard error, relative error, OLS value), condition numbers, residuals, the filter and
  cut-off used and, for a chain, the physically consistent standard parameters;
* ``validation.md`` -- held-out torque residuals (the last ``--holdout`` of the log) against
  the measured torques, and ``validation.png``: measured, predicted and residual torques there;
* ``nominal.toml`` -- for a model whose :data:`robotadapt.registry.IDENTIFICATION_MODELS`
  entry has a ``snippet`` (the SAM's simple and augmented models): the scenario lines that give
  a controller model the identified base parameters.

``MODEL`` is a name of :data:`robotadapt.registry.IDENTIFICATION_MODELS` (with its nominal
parameter set) or a built-in robot (:func:`robotadapt.robots.list_robots`, as shipped).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from .._io import write_text_atomic
from ..errors import ConfigError
from ..registry import IDENTIFICATION_MODELS, PARAMETER_SETS, load_hook


def _robots():
    """The built-in robot chains by name (:mod:`robotadapt.robots`), nominal values as shipped."""
    from .. import robots

    return robots


def build_model(name: str):
    """The model (with nominal parameters) of a ``--model`` name."""
    if name in IDENTIFICATION_MODELS:
        entry = IDENTIFICATION_MODELS.entry(name)
        return entry.load()(PARAMETER_SETS.load(entry.meta["parameter_set"]))
    if name in _robots().list_robots():
        return _robots().robot(name)
    raise ConfigError(f"unknown model {name!r}; known models are {', '.join(model_names())}")


def model_names() -> tuple[str, ...]:
    """Every ``--model`` name: the registered models, then the built-in robots."""
    return (*IDENTIFICATION_MODELS, *_robots().list_robots())


def _aliases(name: str):
    """The log column names of a ``--model``'s coordinates besides its own (None: only its own)."""
    return IDENTIFICATION_MODELS.entry(name).meta.get("aliases") if name in IDENTIFICATION_MODELS else None


def _description() -> str:
    """The subcommand's description, listing every model (the built-in robots' names import the model layer)."""
    listing = "; ".join(f"{name}: {IDENTIFICATION_MODELS.entry(name).summary}" for name in IDENTIFICATION_MODELS)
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
                        help=f"one of {', '.join(IDENTIFICATION_MODELS)} or a built-in robot (the list above)")
    parser.add_argument("--data", metavar="LOG",
                        help="log with columns t, q_<c>, tau_<c> (optionally qd_<c>, qdd_<c>)")
    parser.add_argument("--out", metavar="DIR", help="output directory (created)")
    parser.add_argument("--base", action="store_true",
                        help="only print the model's base parameters (a registered chain's in its own symbols); no log needed")
    parser.add_argument("--latex", action="store_true", help="with --base: print LaTeX")
    parser.add_argument("--friction", default="", metavar="TERMS",
                        help="comma-separated friction terms per joint: viscous, coulomb, offset")
    parser.add_argument("--holdout", type=float, default=0.25,
                        help="fraction of the log, at its end, kept for validation (default 0.25)")
    parser.add_argument("--cutoff", type=float, default=None, metavar="HZ",
                        help="low-pass cut-off (default: 5 x the motion bandwidth)")
    parser.add_argument("--ols", action="store_true", help="ordinary instead of weighted least squares")
    parser.add_argument("--mismatch", action="store_true",
                        help="the model's mismatch study, for the models that have one ("
                             + ", ".join(_mismatch_models()) + "): what no parameter of the model can absorb, "
                             "identified from the plant's data (--data, default the study's open-loop data) "
                             "-> mismatch.md, mismatch.png, mismatch.json in --out")
    parser.set_defaults(handler=run)


def _mismatch_models() -> list[str]:
    """The registered models that have a ``--mismatch`` study."""
    return [name for name in IDENTIFICATION_MODELS if "mismatch" in IDENTIFICATION_MODELS.entry(name).meta]


def _mismatch(args) -> int:
    """``--mismatch``: the model's mismatch study (its registry entry's ``mismatch``), written into ``args.out``."""
    study = load_hook(IDENTIFICATION_MODELS.entry(args.model), "mismatch") if args.model in IDENTIFICATION_MODELS else None
    if study is None:
        raise ConfigError(f"--mismatch: the model {args.model!r} has no mismatch study; use it with --model "
                          f"{' or '.join(_mismatch_models())}")
    if args.out is None:
        raise ConfigError("--mismatch needs --out DIR for its table and figure")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r} exists and is not a directory")
    print(study(args.data, out), end="")
    print(f"wrote mismatch.md, mismatch.json, mismatch.png in {out}")
    return 0


def _nominal_snippet(result, log, model_name) -> str | None:
    """The scenario lines of the model's registry ``snippet`` (None for a model without one)."""
    entry = IDENTIFICATION_MODELS.entry(model_name) if model_name in IDENTIFICATION_MODELS else None
    snippet = None if entry is None else load_hook(entry, "snippet")
    return None if snippet is None else snippet(result, log, model_name, entry.meta["parameter_set"])


def _labels(result, aliases) -> dict:
    """Coordinate name -> its label in the outputs: the log's name where it differs (``theta1 (q1)``)."""
    names = result.model.coordinate_names
    if aliases is None:
        return {name: name for name in names}
    return {name: name if alias == name else f"{alias} ({name})" for name, alias in zip(names, aliases)}


def _validation_text(result, log, aliases=None) -> str:
    labels = _labels(result, aliases)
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
        lines.append(f"| {labels[name]} | {row['rms']:.4g} | {row['max']:.4g} | {row['measured_rms']:.4g} | "
                     f"{ratio:.3g} |")
    lines += ["", "Fit residual RMS: " + ", ".join(f"{labels[n]} {r['rms']:.4g}" for n, r in result.residual.items()),
              f"Condition number (weighted base regressor): {result.condition_number:.4g}; "
              f"with unit-norm columns {result.condition_number_scaled:.4g}."]
    return "\n".join(lines) + "\n"


def print_base(name: str, latex: bool = False, model=None) -> None:
    """Print the base parameters of a ``--model`` name (or of ``model``, labelled ``name``).

    A registered model with ``symbols`` (the SAM chains, in the thesis's symbols) is written in
    those symbols of its chain (the model, or its ``base``); other models in their standard
    parameters' names.
    """
    from ..identify import base_parameters, chain_parameter_expressions
    from ..model.chain import Chain

    model = build_model(name) if model is None else model
    base = base_parameters(model)
    symbols = load_hook(IDENTIFICATION_MODELS.entry(name), "symbols") if name in IDENTIFICATION_MODELS else None
    chain = None if symbols is None else (model if isinstance(model, Chain) else model.base)
    expressions = base.expressions if chain is None else base.substitute(chain_parameter_expressions(chain, symbols))
    import sympy as sp

    print(f"{base.count} base parameters of {name} (rank tolerance {base.tolerance:g}):")
    for k, (label, expression) in enumerate(zip(base.names, expressions), 1):
        text = sp.latex(expression) if latex else sp.sstr(expression)
        print(f"  {k}. {text}" + ("" if chain is None else f"    [{label}]"))


def _validation_plot(result, path, aliases=None) -> None:
    """Measured and predicted held-out torques per coordinate, with the residual (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .._io import atomic_path

    data = result.held_out
    names = result.model.coordinate_names
    labels = _labels(result, aliases)
    figure, axes = plt.subplots(len(names), 1, figsize=(7.0, 2.4 * len(names)), sharex=True, squeeze=False)
    for j, (axis, name) in enumerate(zip(axes[:, 0], names)):
        axis.plot(data["t"], data["measured"][:, j], label="measured (filtered)")
        axis.plot(data["t"], data["predicted"][:, j], "--", label="predicted")
        axis.plot(data["t"], data["measured"][:, j] - data["predicted"][:, j], label="residual")
        axis.set_ylabel(f"{labels[name]} force")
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
                 cutoff=args.cutoff, aliases=_aliases(args.model))
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r} exists and is not a directory")
    data = {"model": args.model, "log": str(args.data), "units": "SI (kg, m, kg m^2; forces N m or N)",
            **result.to_dict()}
    write_text_atomic(out / "parameters.json", json.dumps(data, indent=2) + "\n")
    aliases = _aliases(args.model)
    write_text_atomic(out / "validation.md", _validation_text(result, args.data, aliases))
    if result.held_out is not None:
        _validation_plot(result, out / "validation.png", aliases)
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
