"""The `triaxlab` command: a thin shell over the library. Heavy imports live inside the commands."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path
from typing import List, Optional

import typer

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="A virtual triaxial laboratory: rate- and pressure-dependent sand, from YAML protocols to HDF5.",
    pretty_exceptions_enable=False,
)
materials_app = typer.Typer(help="List the shipped materials, or show one with its derived values.", invoke_without_command=True)
app.add_typer(materials_app, name="materials")


class Terminated(Exception):
    """SIGTERM, turned into an exception so that temporary files are removed on the way out."""


def _on_sigterm(signum, frame):
    raise Terminated


def _fail(exc: Exception, debug: bool) -> None:
    from .errors import EXIT_INVALID_INPUT

    if debug:
        import traceback

        traceback.print_exc()
    typer.echo(f"error: {exc}", err=True)
    raise typer.Exit(getattr(exc, "exit_code", EXIT_INVALID_INPUT))


class _Progress:
    """Stage progress on stderr, shown only on a terminal and only once a run takes over a second."""

    def __init__(self, enabled: bool):
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.monotonic()
        self.shown = False

    def __call__(self, i: int, n: int, kind: str) -> None:
        if not self.enabled or time.monotonic() - self.start < 1.0:
            return
        width = 30
        done = int(width * i / max(n, 1))
        sys.stderr.write(f"\r[{'#' * done}{'.' * (width - done)}] stage {min(i + 1, n)}/{n} {kind:<12}")
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\r" + " " * 70 + "\r")
            sys.stderr.flush()


@app.command()
def run(
    protocol: Path = typer.Argument(..., help="Protocol file (YAML)."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="Result file; default <protocol stem>.h5 here."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing result file."),
    plot: bool = typer.Option(False, "--plot", help="Write PNG plots next to the result."),
    set_: Optional[List[str]] = typer.Option(None, "--set", help="Override a protocol field: KEY=VALUE, e.g. initial.cell_pressure='20 kPa'."),
    accuracy: Optional[str] = typer.Option(None, "--accuracy", help="Solver preset: fast, default, high or reference."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing but errors."),
    json_out: bool = typer.Option(False, "--json", help="Print a machine-readable summary instead of the table."),
    debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors."),
) -> None:
    """Run a protocol and write its result to HDF5."""
    from .errors import EXIT_SIGINT, EXIT_SIGTERM, InputError

    dest = output if output is not None else Path.cwd() / f"{protocol.stem}.h5"
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    progress = _Progress(not quiet and not json_out)
    try:
        from .api import run as run_protocol
        from .protocol import load_protocol
        from .result import check_destination

        proto = load_protocol(protocol, list(set_ or []), accuracy)
        check_destination(dest, overwrite)
        result = run_protocol(proto, progress=progress)
        progress.close()
        result.write_hdf5(dest, overwrite=overwrite)
        plots = []
        if plot:
            from .plot import plot_result

            plots = plot_result(result, dest.with_suffix(""))
    except InputError as exc:
        progress.close()
        _fail(exc, debug)
    except KeyboardInterrupt:
        progress.close()
        typer.echo(f"interrupted: {dest} was not written", err=True)
        raise typer.Exit(EXIT_SIGINT)
    except Terminated:
        progress.close()
        typer.echo(f"terminated: {dest} was not written", err=True)
        raise typer.Exit(EXIT_SIGTERM)
    finally:
        signal.signal(signal.SIGTERM, previous)

    for w in result.warnings:
        if not json_out and not quiet:
            typer.echo(f"warning: {w}", err=True)
    if json_out:
        import json

        summary = result.summary_dict() | {"output": str(dest), "plots": [str(p) for p in plots]}
        typer.echo(json.dumps(summary, indent=2))
    elif not quiet:
        typer.echo(f"{proto.name}: {proto.material.name}, {proto.path}, {len(proto.stages)} stages -> {dest}")
        for line in result.summary_lines():
            typer.echo(line)
        for p in plots:
            typer.echo(f"plot: {p}")
    if not result.complete:
        typer.echo(f"stopped early: {result.stopped_reason}; the results computed up to there are in {dest}", err=True)
    raise typer.Exit(result.exit_code)


@app.command()
def validate(
    protocol: Path = typer.Argument(..., help="Protocol file (YAML)."),
    set_: Optional[List[str]] = typer.Option(None, "--set", help="Override a protocol field: KEY=VALUE."),
    debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors."),
) -> None:
    """Check a protocol without running it."""
    from .errors import InputError
    from .protocol import load_protocol

    try:
        proto = load_protocol(protocol, list(set_ or []))
    except InputError as exc:
        _fail(exc, debug)
    for w in proto.material.warnings:
        typer.echo(f"warning: {w}", err=True)
    typer.echo(f"ok: {protocol}: {len(proto.stages)} stages, material {proto.material.name}, {proto.path} path")


@materials_app.callback()
def materials(ctx: typer.Context) -> None:
    """List the shipped materials."""
    if ctx.invoked_subcommand is not None:
        return
    from .materials import load_material_file, shipped_names
    from .resources import shipped_dir

    for name in shipped_names():
        m = load_material_file(shipped_dir("materials") / f"{name}.yaml", name)
        typer.echo(f"{name:<12} {m.description}")


@materials_app.command("show")
def materials_show(name: str = typer.Argument(..., help="A shipped material name or a material file."), debug: bool = typer.Option(False, "--debug")) -> None:
    """Print a material's parameters with units, and its derived values."""
    from .errors import InputError
    from .materials import FIELDS, resolve_material
    from .yamlsource import Document

    try:
        m = resolve_material(name, Document({}, "<command line>"), (), Path.cwd())
    except InputError as exc:
        _fail(exc, debug)
    show_units = {"d50": ("mm", 1e3), "particle_density": ("kg/m^3", 1.0), "p_ref": ("kPa", 1e-3)}
    percent = {"relative_density", "gamma_r1", "gamma_r2"}
    typer.echo(f"{m.name}: {m.description}")
    for key, (_, _, desc) in FIELDS.items():
        value = getattr(m, key)
        if key in show_units:
            unit, k = show_units[key]
            text = f"{value * k:.6g} {unit}"
        elif key in percent:
            text = f"{value * 100:.4g} %"
        else:
            text = f"{value}" if isinstance(value, str) else f"{value:.6g}"
        if key == "gamma_r2" and m.gamma_r2_derived:
            text += "  (derived by Eq. 12)"
        typer.echo(f"  {key:<18} {text:<22} {desc}")
    typer.echo("derived:")
    d = m.derived()
    typer.echo(f"  {'void ratio e':<24} {d['void_ratio'][0]:.4f}")
    typer.echo(f"  {'gamma_r2 by Eq. (12)':<24} {d['gamma_r2_eq12'][0] * 100:.4g} %")
    typer.echo(f"  {'implied q^s/p limit':<24} {d['implied_critical_ratio'][0]:.4f}  (M = {m.M:g})")
    typer.echo(f"  {'mu_s = M/sqrt(3)':<24} {d['mu_s'][0]:.4f}  (mu1 = {m.mu1:g})")
    typer.echo(f"  {'I0 in SI':<24} {d['I0_si'][0]:.4g}  (printed {m.I0:g}, fitted with p' in {m.I0_pressure_unit})")
    typer.echo(f"  {'G0 at 100 kPa':<24} {d['G0_at_100kPa'][0] / 1e6:.2f} MPa")
    for w in m.warnings:
        typer.echo(f"warning: {w}", err=True)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
