"""The `triaxlab` command: a thin shell over the library. Heavy imports live inside the commands."""

from __future__ import annotations

import os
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
    # Plain help: rendering it with rich would double the start-up time of `triaxlab --help`.
    rich_markup_mode=None,
)
materials_app = typer.Typer(
    help="List the shipped materials, or show one with its derived values.", invoke_without_command=True, rich_markup_mode=None
)
app.add_typer(materials_app, name="materials")
laws_app = typer.Typer(help="List the constitutive laws a protocol can name (model: {law: NAME}), or show one.", invoke_without_command=True, rich_markup_mode=None)
app.add_typer(laws_app, name="laws")


def _version(value: bool) -> None:
    if value:
        from .version import VERSION as __version__

        _echo(f"triaxlab {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
    kernels: Optional[str] = typer.Option(
        None, "--kernels", help="Inner loops on numpy (the default), compiled (needs triaxlab[fast]) or auto; also TRIAXLAB_KERNELS."
    ),
) -> None:
    """A virtual triaxial laboratory: rate- and pressure-dependent sand, from YAML protocols to HDF5."""
    from . import kernels as choice

    try:
        if kernels is not None:
            try:
                choice.use(kernels.strip().lower())
            except (ValueError, choice.KernelsUnavailable) as exc:
                raise ValueError(f"--kernels: {exc}") from None
        compiled = choice.compiled()  # a bad TRIAXLAB_KERNELS, or compiled without numba, is told before any work
    except (ValueError, choice.KernelsUnavailable) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    # Under a tight ulimit -v the libraries fail as they load, from C: say so first, in one line.
    from .errors import EXIT_OUT_OF_MEMORY
    from .memory import NEEDS, NEEDS_COMPILED, shortfall

    short = shortfall(NEEDS_COMPILED if compiled else NEEDS)
    if short and not {"--help", "-h"} & set(sys.argv[1:]):
        typer.echo(f"error: {short}", err=True)
        raise typer.Exit(EXIT_OUT_OF_MEMORY)


class Terminated(BaseException):
    """SIGTERM, raised like KeyboardInterrupt: not an error a case may swallow, and temporary files go on the way out."""


_received: list[int] = []


def _on_signal(signum, frame):
    # Raised at once, and remembered: an exception raised inside a garbage-collector
    # callback is dropped by Python, so the next checkpoint raises it again.
    _received.append(signum)
    _raise_for(signum)


def _raise_for(signum: int) -> None:
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated


def checkpoint() -> None:
    """Raise for a signal received earlier whose exception was lost."""
    if _received:
        _raise_for(_received[0])


class _Signals:
    """SIGINT and SIGTERM handled as above while a command runs."""

    def __enter__(self):
        _received.clear()
        self.previous = {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
        self.hook = sys.unraisablehook
        sys.unraisablehook = _quiet_signals(self.hook)
        return self

    def __exit__(self, *exc):
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
        sys.unraisablehook = self.hook
        return False


def _quiet_signals(hook):
    """An unraisable-exception hook that drops the signal's own exception (raised where Python cannot pass it
    on, in a finalizer or a collector callback): the signal is remembered and reported once, as every other
    (no 'Exception ignored ... Traceback ... Terminated'). Anything else goes to the usual hook."""

    def quiet(unraisable):
        if isinstance(unraisable.exc_value, (KeyboardInterrupt, Terminated)):
            return
        hook(unraisable)

    return quiet


def _fail(exc: Exception, debug: bool) -> None:
    from .errors import EXIT_INVALID_INPUT

    if debug:
        import traceback

        traceback.print_exc()
    typer.echo(f"error: {exc}", err=True)
    raise typer.Exit(getattr(exc, "exit_code", EXIT_INVALID_INPUT))


def _echo(message: str = "", nl: bool = True) -> None:
    """Print to stdout; a reader that closed the pipe (`triaxlab fit ... | head`) is not a fault: exit 0."""
    try:
        typer.echo(message, nl=nl)
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # the interpreter's own flush at exit must not fail again
        raise typer.Exit(0) from None


class _Messages:
    """One-line progress messages on stderr, on a terminal only, once the work takes over a second."""

    def __init__(self, enabled: bool):
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.monotonic()
        self.shown = False

    def __call__(self, message: str) -> None:
        checkpoint()
        if not self.enabled or time.monotonic() - self.start < 1.0:
            return
        sys.stderr.write("\r" + message[:78].ljust(78))
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\r" + " " * 78 + "\r")
            sys.stderr.flush()


class _Progress(_Messages):
    """Stage progress of a run, as a bar."""

    def __call__(self, i: int, n: int, kind: str) -> None:
        width = 30
        done = int(width * i / max(n, 1))
        super().__call__(f"[{'#' * done}{'.' * (width - done)}] stage {min(i + 1, n)}/{n} {kind:<12}")


@app.command()
def run(
    protocol: Path = typer.Argument(..., help="Protocol file (YAML)."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="Result file; default <protocol stem>.h5 here."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing result file."),
    plot: bool = typer.Option(False, "--plot", help="Write the report pictures next to the result."),
    set_: Optional[List[str]] = typer.Option(None, "--set", help="Override a protocol field: KEY=VALUE, e.g. initial.cell_pressure='20 kPa'."),
    accuracy: Optional[str] = typer.Option(None, "--accuracy", help="Solver preset: fast, default, high or reference."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing but errors."),
    json_out: bool = typer.Option(False, "--json", help="Print a machine-readable summary instead of the table."),
    verify: bool = typer.Option(False, "--verify", help="Rerun at 100x tighter tolerances and report the largest differences."),
    data: Optional[Path] = typer.Option(None, "--data", help="A lab CSV whose measured points are drawn over the --plot pictures."),
    column: Optional[List[str]] = typer.Option(None, "--column", help="Which CSV column is a quantity: QUANTITY=HEADER, e.g. axial_strain='Ax. strain [%]'."),
    fmt: str = typer.Option("png", "--format", help="Picture format: png, pdf or svg."),
    units: str = typer.Option("lab", "--units", help="Picture units: lab (kPa, %) or si."),
    style: Optional[Path] = typer.Option(None, "--style", help="A matplotlib style file for the pictures."),
    size: Optional[str] = typer.Option(None, "--size", help="Picture width, e.g. 85mm (one journal column) or 180mm (two); default: the style's size."),
    no_title: bool = typer.Option(False, "--no-title", help="Leave the title out of the pictures (a paper's caption carries it)."),
    debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors."),
) -> None:
    """Run a protocol and write its result to HDF5."""
    from .errors import InputError, output_error

    dest = output if output is not None else Path.cwd() / f"{protocol.stem}.h5"
    progress = _Progress(not quiet and not json_out)
    written: list[Path] = []
    before: tuple | None = None  # the destination as it was, once the result is about to be written
    with _Signals():
        try:
            from .api import run as run_protocol
            from .protocol import load_protocol
            from .result import check_destination

            if dest.exists() and protocol.exists() and dest.resolve() == protocol.resolve():
                raise InputError("is the protocol itself; choose another -o for the result", file=str(dest))
            proto = load_protocol(protocol, list(set_ or []), accuracy)
            measured = _read_data(data, column, plot) if data is not None else None
            check_destination(dest, overwrite)
            if plot:
                from .plot import plot_destinations

                pictures = _picture_options(fmt, units, style, size, no_title)
                for picture in plot_destinations(dest.with_suffix(""), fmt):
                    check_destination(picture, overwrite)
            result = run_protocol(proto, progress=progress, verify=verify)
            checkpoint()
            progress.close()
            # The result is committed once its file is renamed into place; pictures come after.
            before = _identity(dest)
            try:
                result.write_hdf5(dest, overwrite=overwrite)
            except OSError as exc:
                raise output_error(exc, dest) from None
            written.append(dest)
            plots = []
            if plot:
                from .plot import plot_result

                try:
                    plots = plot_result(result, dest.with_suffix(""), data=measured, overwrite=overwrite, options=pictures)
                except OSError as exc:
                    raise output_error(exc, dest.with_suffix(".png")) from None
                written.extend(plots)
            checkpoint()
            # The summary is printed with the handlers still in place: a signal now still says what was written.
            _report_run(result, proto, dest, plots, json_out, quiet)
            checkpoint()
        except InputError as exc:
            progress.close()
            _fail(exc, debug)
        except (KeyboardInterrupt, Terminated) as exc:
            progress.close()
            now = _identity(dest)
            if before is not None and dest not in written and now and now != before:
                written.append(dest)  # the signal landed after the file was put in place, before it was noted
            _interrupted(exc, dest, written)
    if _received:
        # A signal whose exception was lost (raised inside a callback): never exit 0 after it.
        _interrupted(KeyboardInterrupt() if _received[0] == signal.SIGINT else Terminated(), dest, written)
    raise typer.Exit(result.exit_code)


def _identity(path: Path) -> tuple:
    """What tells one file at a path from another: (), where there is none."""
    try:
        st = path.stat()
    except OSError:
        return ()
    return (st.st_ino, st.st_mtime_ns, st.st_size)


def _report_run(result, proto, dest: Path, plots: list, json_out: bool, quiet: bool) -> None:
    for w in result.warnings:
        if not json_out and not quiet:
            typer.echo(f"warning: {w}", err=True)
    if json_out:
        from .jsonout import dumps

        summary = result.summary_dict() | {"output": str(dest), "plots": [str(p) for p in plots]}
        _echo(dumps(summary, indent=2))
    elif not quiet:
        _echo(f"{proto.name}: {proto.material.name}, {proto.path}, {len(proto.stages)} stages -> {dest}")
        for line in result.summary_lines():
            _echo(line)
        for p in plots:
            _echo(f"plot: {p}")
    if not result.complete:
        typer.echo(f"stopped early: {result.stopped_reason}; the results computed up to there are in {dest}", err=True)


def _picture_options(fmt: str, units: str, style: Optional[Path], size: Optional[str] = None, no_title: bool = False):
    """The pictures' options, checked before any work."""
    from .errors import InputError
    from .plot import PictureOptions, width_from_text

    if fmt not in ("png", "pdf", "svg"):
        raise InputError(f"expected png, pdf or svg, got {fmt!r}", file="--format")
    if units not in ("lab", "si"):
        raise InputError(f"expected lab or si, got {units!r}", file="--units")
    if style is not None and not style.is_file():
        raise InputError("style file not found; give a matplotlib style file (.mplstyle)", file=str(style))
    return PictureOptions(fmt, units, style, width_from_text(size) if size is not None else None, not no_title)


def _signalled(exc: BaseException, tail: str = "") -> None:
    """One line for a signal (SIGINT: 'interrupted', 130; SIGTERM: 'terminated', 143), then the exit."""
    from .errors import EXIT_SIGINT, EXIT_SIGTERM

    word, code = ("interrupted", EXIT_SIGINT) if isinstance(exc, KeyboardInterrupt) else ("terminated", EXIT_SIGTERM)
    typer.echo(f"{word}{tail}", err=True)
    raise typer.Exit(code)


def _interrupted(exc: BaseException, dest: Path, written: list[Path]) -> None:
    """Say what a signal left behind: nothing before the result was committed, else exactly what was written."""
    if not written:
        _signalled(exc, f": {dest} was not written")
    _signalled(exc, f" after writing {', '.join(str(p) for p in written)}; the pictures after those were not written")


def _read_data(path: Path, column: Optional[List[str]], plot: bool):
    from .errors import InputError
    from .labdata import OPTION_COLUMNS, parse_columns, read_lab_data

    if not plot:
        raise InputError("--data draws measured points over the pictures; add --plot", file="--data")
    mapping = {}
    for item in column or []:
        key, sep, header = item.partition("=")
        if not sep or not header:
            raise InputError(f"expected QUANTITY=HEADER, got {item!r}", file="--column")
        mapping[key.strip()] = header
    return read_lab_data(path, parse_columns(mapping, "--column"), required=("axial_strain",), syntax=OPTION_COLUMNS)


@app.command()
def fit(
    fit_file: Path = typer.Argument(..., help="Fit file (YAML, starting with 'triaxlab_fit: 1')."),
    output: Path = typer.Option(..., "-o", "--output", help="Output folder: material.yaml, fit.json and the pictures."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing output folder."),
    plot: bool = typer.Option(False, "--plot", help="One picture per test (measured against fitted, residuals underneath) and the correlations."),
    fmt: str = typer.Option("png", "--format", help="Picture format: png, pdf or svg."),
    starts: Optional[int] = typer.Option(None, "--starts", help="Multistart candidates inside the bounds (default: the fit file's, else 16)."),
    json_out: bool = typer.Option(False, "--json", help="Print fit.json instead of the summary."),
    workers: int = typer.Option(1, "--workers", help="Processes for the refinements of different starts, and for the posterior's walkers (--sample)."),
    sample: bool = typer.Option(False, "--sample", help="Also sample the posterior (Bayesian route; needs the extra triaxlab[bayes]): posterior.h5."),
    steps: Optional[int] = typer.Option(None, "--steps", help="Sampler steps per walker (default: the fit file's options.steps, else 400)."),
    walkers: Optional[int] = typer.Option(None, "--walkers", help="Sampler walkers (default: 8 per parameter, at least 32)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing but errors."),
    debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors."),
) -> None:
    """Fit material parameters to laboratory tests and write a ready-to-use material file."""
    from .errors import InputError

    started = time.perf_counter()

    progress = _Messages(not quiet and not json_out)
    written: list[Path] = []
    before = None
    with _Signals():
        try:
            from .calibration import fit as run_fit
            from .calibration import load_fit
            from .calibration.output import check_output_folder, fit_inputs, report_json, write_fit_folder

            if fmt not in ("png", "pdf", "svg"):
                raise InputError(f"--format is png, pdf or svg, got {fmt!r}", file="--format")
            if workers < 1:
                raise InputError(f"--workers must be at least 1, got {workers}", file="--workers")
            if steps is not None and not 10 <= steps <= 10**7:
                raise InputError(f"--steps must lie from 10 to 10,000,000, got {steps}", file="--steps")
            if sample:
                from .calibration.posterior import require_emcee

                require_emcee()  # before the fit, not after it
            check_output_folder(output, overwrite, (fit_file,))
            spec = load_fit(fit_file, starts=starts)
            check_output_folder(output, overwrite, fit_inputs(spec))
            result = run_fit(spec, progress=progress, workers=workers, sample=sample, steps=steps, walkers=walkers)
            checkpoint()
            progress.close()
            before = _identity(output)
            try:
                files = write_fit_folder(result, output, overwrite=overwrite, plot=plot, fmt=fmt)
            except OSError as exc:
                from .errors import output_error

                raise output_error(exc, output) from None
            written.append(output)
            checkpoint()
            # The summary is printed with the handlers still in place: a signal now still says what was written.
            if json_out:
                _echo(report_json(result), nl=False)
            elif not quiet:
                for line in result.summary_lines():
                    _echo(line)
                for f in files:
                    _echo(f"wrote: {f}")
                _echo(f"the whole command, files and pictures included: {time.perf_counter() - started:.2f} s")
            checkpoint()
        except InputError as exc:
            progress.close()
            _fail(exc, debug)
        except (KeyboardInterrupt, Terminated) as exc:
            progress.close()
            now = _identity(output)
            if before is not None and not written and now and now != before:
                written.append(output)  # the signal landed after the folder was put in place, before it was noted
            if written:
                _signalled(exc, f" after writing {output} (the fit's whole folder)")
            _signalled(exc, f": {output} was not written")
    if _received:
        # A signal whose exception was lost (raised inside a callback): never exit 0 after it.
        _signalled(KeyboardInterrupt() if _received[0] == signal.SIGINT else Terminated(), f" after writing {output}" if written else f": {output} was not written")


@app.command()
def validate(
    protocol: Path = typer.Argument(..., help="Protocol file (YAML)."),
    set_: Optional[List[str]] = typer.Option(None, "--set", help="Override a protocol field: KEY=VALUE."),
    debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors."),
) -> None:
    """Check a protocol without running it."""
    from .errors import InputError
    from .protocol import load_protocol

    with _Signals():
        try:
            proto = load_protocol(protocol, list(set_ or []))
        except InputError as exc:
            _fail(exc, debug)
        except (KeyboardInterrupt, Terminated) as exc:
            _signalled(exc)
    for w in proto.warnings:
        typer.echo(f"warning: {w}", err=True)
    _echo(f"ok: {protocol}: {len(proto.stages)} stages, material {proto.material.name}, {proto.path} path, law {proto.law.name}")


@materials_app.callback()
def materials(ctx: typer.Context) -> None:
    """List the shipped materials."""
    if ctx.invoked_subcommand is not None:
        return
    from .materials import load_material_file, shipped_names
    from .resources import shipped_dir

    for name in shipped_names():
        m = load_material_file(shipped_dir("materials") / f"{name}.yaml", name)
        _echo(f"{name:<12} {m.description}")


@materials_app.command("show")
def materials_show(name: str = typer.Argument(..., help="A shipped material name or a material file."), debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors.")) -> None:
    """Print a material's parameters with units, and its derived values."""
    from .errors import InputError
    from .materials import resolve_material, summary_lines
    from .yamlsource import Document

    try:
        m = resolve_material(name, Document({}, "<command line>"), (), Path.cwd())
    except InputError as exc:
        _fail(exc, debug)
    for line in summary_lines(m):
        _echo(line)
    for w in m.warnings:
        typer.echo(f"warning: {w}", err=True)


@laws_app.callback()
def laws(ctx: typer.Context) -> None:
    """List the registered laws."""
    if ctx.invoked_subcommand is not None:
        return
    from .law_text import list_lines

    for line in list_lines():
        _echo(line)


@laws_app.command("show")
def laws_show(name: str = typer.Argument(..., help="A law's name, as model: {law: NAME} gives it."), debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors.")) -> None:
    """Print a law's parameters with units and meaning, its own parameters' ranges and defaults, and its datasets."""
    from .errors import InputError
    from .law_text import law_lines, law_named

    try:
        law = law_named(name)
    except InputError as exc:
        _fail(exc, debug)
    for line in law_lines(law):
        _echo(line)


@app.command("map")
def rate_map_command(
    material: str = typer.Argument(..., help="A shipped material name or a material file."),
    pressures: Optional[str] = typer.Option(None, "--pressures", help="Comma-separated p' values, e.g. '0.1 kPa, 50 kPa, 1 MPa'."),
    rates: Optional[str] = typer.Option(None, "--rates", help="'LOW, HIGH, N': a log range of shear strain rates, e.g. '1e-8 1/s, 1 1/s, 200'."),
    mobilized: float = typer.Option(0.0, "--mobilized", help="Mobilized friction mu_m (0 as in the paper's Fig. 4)."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="Write the map to HDF5."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace existing output files."),
    plot: bool = typer.Option(False, "--plot", help="Write <output stem>.png (or map.png)."),
    debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors."),
) -> None:
    """q^v / q^s_c over strain rate and p', and against I (the paper's Fig. 4)."""
    from .errors import InputError
    from .materials import resolve_material
    from .rate_map import plot_map, pressures_from_text, rate_map, rates_from_text, summary_lines, write_map
    from .yamlsource import Document

    try:
        mat = resolve_material(material, Document({}, "<command line>"), (), Path.cwd())
        p_list = pressures_from_text(pressures)
        grid = rates_from_text(rates)
        if not 0 <= mobilized < mat.mu1:
            raise InputError(f"expected 0 <= mu_m < mu1 = {mat.mu1:g}, got {mobilized:g}", file="--mobilized")
        result = rate_map(mat.model(), p_list, grid, mobilized)
        if output is not None:
            write_map(result, output, mat.name, overwrite)
    except (InputError, ValueError) as exc:
        _fail(exc, debug)
    for line in summary_lines(result, mat.name):
        _echo(line)
    if plot:
        stem = output.with_suffix("") if output is not None else Path.cwd() / "map"
        for path in plot_map(result, stem, mat.name, overwrite=overwrite):
            _echo(f"plot: {path}")


@app.command()
def reproduce(
    figure: str = typer.Argument(..., help="fig3, fig4, fig6a, fig6b, fig7a, fig7b or all."),
    check: bool = typer.Option(False, "--check", help="Compare with the pinned curves and the paper's claims; exit 1 on any failure."),
    output: Path = typer.Option(Path("figures"), "-o", "--output", help="Folder for the PNGs and HDF5 files."),
    pdf: bool = typer.Option(False, "--pdf", help="Also write PDFs."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace the figure's files if the folder holds them already."),
    update_pinned: Optional[Path] = typer.Option(None, "--update-pinned", help="Rewrite the pinned curves in this folder and say what moved."),
) -> None:
    """Run the paper's figures, draw the panels, and check them."""
    from .figures import FIGURE_KEYS, refresh_pinned, reproduce as reproduce_figure

    keys = FIGURE_KEYS if figure == "all" else (figure,)
    if figure != "all" and figure not in FIGURE_KEYS:
        typer.echo(f"error: unknown figure {figure!r}; expected one of {', '.join(FIGURE_KEYS)} or all", err=True)
        raise typer.Exit(2)
    if update_pinned is not None:
        for key in keys:
            for line in refresh_pinned(key, update_pinned):
                _echo(line)
        return
    from .errors import InputError

    failed = 0
    for key in keys:
        try:
            rep = reproduce_figure(key, output, pdf=pdf, check=check, overwrite=overwrite)
        except InputError as exc:
            _fail(exc, False)
        _echo(f"{key}: {rep.figure.title}")
        for path in rep.files:
            if path.suffix in (".png", ".pdf"):
                _echo(f"  wrote {path}")
        for c in rep.claims + (rep.pinned if check else []):
            mark = "ok  " if c.ok else "FAIL"
            note = "" if c.expected else f"  (the paper says so; here it does not, as expected{': ' + c.why if c.why else ''})"
            _echo(f"  [{mark}] {'holds' if c.holds else 'does not hold'}: {c.statement}: {c.measured}{note}")
        failed += 0 if rep.ok else 1
    if check and failed:
        typer.echo(f"{failed} figure(s) failed their checks", err=True)
        raise typer.Exit(1)


@app.command()
def sweep(
    study: Path = typer.Argument(..., help="Study file (YAML): a base protocol and the parameters to vary."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="Folder for the cases and the index; default <study stem>/."),
    workers: int = typer.Option(1, "--workers", "-j", help="Processes on this machine."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="A dask.distributed scheduler address, or 'local' for a LocalCluster."),
    resume: bool = typer.Option(False, "--resume", help="Continue an interrupted study: skip the cases already done, rerun failed ones."),
    keep_failed: bool = typer.Option(False, "--keep-failed", help="With --resume: do not rerun the cases that failed."),
    dry_run: bool = typer.Option(False, "--dry-run", help="Validate every case without running it; writes nothing."),
    plot: bool = typer.Option(False, "--plot", help="Draw the first output against the varied inputs."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing but errors."),
    debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors."),
) -> None:
    """Run every case of a study, each to its own HDF5 file, with an index of scalar outputs.

    Exit 0 when every case ran, 4 when some failed (the index says why), 2 for invalid input.
    """
    from .errors import EXIT_CASES_FAILED, EXIT_INVALID_INPUT, InputError

    with _Signals():
        try:
            from .study import check_study, load_study
            from .sweep import sweep as run_sweep

            spec = load_study(study)
            check_study(spec)
            if workers < 1:
                raise InputError("must be at least 1", file="--workers")
            outdir = output if output is not None else Path.cwd() / study.stem
            if dry_run:
                from .sweep import plan

                planned = plan(spec, checkpoint)
                _echo(f"{spec.name}: {planned.total} cases; {planned.valid} would run, {len(planned.invalid)} are invalid; nothing was written")
                for number, message in planned.invalid[:5]:
                    typer.echo(f"  case {number}: {message}", err=True)
                if len(planned.invalid) > 5:
                    typer.echo(f"  ... and {len(planned.invalid) - 5} more", err=True)
                raise typer.Exit(EXIT_INVALID_INPUT if planned.invalid else 0)
            summary = run_sweep(
                spec, outdir, workers=workers, scheduler=scheduler, resume=resume, keep_failed=keep_failed, progress=not quiet, checkpoint=checkpoint
            )
        except InputError as exc:
            _fail(exc, debug)
        except (KeyboardInterrupt, Terminated) as exc:
            _signalled(exc, ": the finished cases are kept; --resume continues the study")
    if not quiet:
        _echo(
            f"{spec.name}: {summary.total} cases, {summary.ran} run, {summary.skipped} already done, "
            f"{summary.failed} failed -> {summary.index_csv}"
        )
        if summary.changed:
            _echo(f"  {summary.changed} cases changed since the last run (their values or the base protocol differ) and ran again")
    if plot:
        from .study_plot import plot_index

        # The study's own picture in its own folder, redrawn with the index it is drawn from.
        _echo(f"plot: {plot_index(summary.index_csv, spec.plot_output, overwrite=True)}")
    if summary.sensitivity is not None:
        _echo(f"sensitivity: {summary.sensitivity} (Sobol' S1 and ST of every output, 95 % intervals)")
        for note in summary.notes:
            _echo(f"  note: {note}")
        if plot:
            from .sensitivity import plot_sensitivity

            for picture in plot_sensitivity(summary.sensitivity, spec.plot_output, summary.sensitivity.with_suffix("")):
                _echo(f"plot: {picture}")
    if summary.failed:
        typer.echo(f"{summary.failed} of {summary.total} cases failed; the message column of {summary.index_csv} says why", err=True)
        raise typer.Exit(EXIT_CASES_FAILED)


@app.command("export")
def export_command(
    path: Path = typer.Argument(..., help="A result file (RESULT.h5) or a study's index.csv."),
    csv_out: bool = typer.Option(True, "--csv", help="Write a CSV (the only format for now)."),
    units: str = typer.Option("lab", "--units", help="lab (%, kPa, %/min) or si."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="The CSV file; default beside the result, .csv."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing CSV."),
    sep: str = typer.Option(",", "--sep", help="Column separator: ',', ';' or a tab ('\\t')."),
    decimal: str = typer.Option(".", "--decimal", help="Decimal mark: '.' or ',' (with --sep ';')."),
    time_unit: str = typer.Option("s", "--time-unit", help="Unit of the time column: s, min, h or d."),
    comments: bool = typer.Option(False, "--comments", help="Write the provenance as '#' lines above the header instead of a RESULT.csv.json sidecar."),
    sheet: bool = typer.Option(False, "--sheet", help="Write the test sheet (the figures a report quotes) instead of the samples."),
    ags4: bool = typer.Option(False, "--ags4", help="Write an AGS4 file (the triaxial effective-stress groups TREG and TRET) instead of a CSV."),
    debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors."),
) -> None:
    """Export a result (or a study's index.csv) as one CSV that opens in a spreadsheet, with units in the header.

    The CSV starts with its header row; the provenance goes to a sidecar beside it (RESULT.csv.json)."""
    from .errors import InputError, output_error

    try:
        if not path.is_file():
            raise InputError("file not found; give a result file written by triaxlab run, or a study's index.csv", file=str(path))
        if units not in ("lab", "si"):
            raise InputError(f"expected lab or si, got {units!r}", file="--units")
        try:
            if path.suffix == ".csv":
                from .study_plot import export_index

                dest = output if output is not None else path.with_name(f"{path.stem}_{units}.csv")
                _echo(f"wrote: {export_index(path, dest, units=units, overwrite=overwrite)}")
                return
            from .result import read_result

            result = read_result(path)
            if ags4:
                from .ags4 import write_ags4

                dest = output if output is not None else path.with_suffix(".ags")
                _echo(f"wrote: {write_ags4(result, dest, overwrite=overwrite)}")
                return
            if sheet:
                dest = output if output is not None else path.with_name(f"{path.stem}_sheet.csv")
                _echo(f"wrote: {result.write_sheet_csv(dest, overwrite=overwrite)}")
                return
            dest = output if output is not None else path.with_suffix(".csv")
            written = result.write_csv(dest, units=units, overwrite=overwrite, sep="\t" if sep in ("\\t", "tab") else sep, decimal=decimal, time_unit=time_unit, comments=comments)
            _echo(f"wrote: {written}" + ("" if comments else f" (provenance: {written.name}.json)"))
        except OSError as exc:
            raise output_error(exc, dest) from None
    except InputError as exc:
        _fail(exc, debug)


@app.command("report")
def report_command(
    path: Path = typer.Argument(..., help="A result file (RESULT.h5), a study folder or a fit folder."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="The PDF; default beside the result (_report.pdf) or report.pdf in the folder."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing report."),
    debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors."),
) -> None:
    """Write a report as one PDF: a run's (its provenance, material, stages, test sheet, --verify figures and
    pictures), a study folder's (a page a case and its pictures) or a fit folder's (the fit and its pictures)."""
    from .errors import InputError, output_error

    try:
        from .report import write_folder_report, write_report
        from .result import read_result

        if path.is_dir():
            dest = output if output is not None else path / "report.pdf"
            try:
                _echo(f"wrote: {write_folder_report(path, dest, overwrite=overwrite)}")
            except OSError as exc:
                raise output_error(exc, dest) from None
            return
        if not path.is_file():
            raise InputError("file not found; give a result file written by triaxlab run, a study folder or a fit folder", file=str(path))
        dest = output if output is not None else path.with_name(f"{path.stem}_report.pdf")
        result = read_result(path)
        try:
            _echo(f"wrote: {write_report(result, dest, overwrite=overwrite)}")
        except OSError as exc:
            raise output_error(exc, dest) from None
    except InputError as exc:
        _fail(exc, debug)


@app.command("plot")
def plot_command(
    path: Path = typer.Argument(..., help="A result file (RESULT.h5) or a study's index.csv."),
    y: str = typer.Option("axial_strain_end", "--y", help="Study: the output to plot."),
    x: Optional[str] = typer.Option(None, "--x", help="Study: the varied input on the x axis (default: the first)."),
    x2: Optional[str] = typer.Option(None, "--x2", help="Study: a second varied input: a heat map."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="Picture path without suffix (default: beside the input)."),
    data: Optional[Path] = typer.Option(None, "--data", help="Result: a lab CSV whose measured points are drawn over the pictures."),
    column: Optional[List[str]] = typer.Option(None, "--column", help="Which CSV column is a quantity: QUANTITY=HEADER."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace existing pictures."),
    fmt: str = typer.Option("png", "--format", help="Picture format: png, pdf or svg."),
    units: str = typer.Option("lab", "--units", help="Result: lab (kPa, %) or si."),
    style: Optional[Path] = typer.Option(None, "--style", help="Result: a matplotlib style file."),
    size: Optional[str] = typer.Option(None, "--size", help="Result: picture width, e.g. 85mm (one journal column) or 180mm (two)."),
    no_title: bool = typer.Option(False, "--no-title", help="Result: leave the title out (a paper's caption carries it)."),
    debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors."),
) -> None:
    """Draw the pictures of a result file, or a study's scalar output against its varied inputs."""
    from .errors import InputError

    try:
        if not path.is_file():
            raise InputError("file not found; give a result file (.h5) or a study's index.csv", file=str(path))
        if path.suffix == ".h5":
            from .plot import plot_destinations, plot_result
            from .result import check_destination, read_result

            result = read_result(path)
            measured = _read_data(data, column, True) if data is not None else None
            stem = output if output is not None else path.with_suffix("")
            pictures = _picture_options(fmt, units, style, size, no_title)
            for picture in plot_destinations(stem, fmt):
                check_destination(picture, overwrite)
            for p in plot_result(result, stem, data=measured, overwrite=overwrite, options=pictures):
                _echo(f"plot: {p}")
            return
        from .study_plot import plot_index

        if fmt not in ("png", "pdf", "svg"):
            raise InputError(f"--format is png, pdf or svg, got {fmt!r}", file="--format")
        _echo(f"plot: {plot_index(path, y, x, x2, output, overwrite=overwrite, fmt=fmt)}")
    except InputError as exc:
        _fail(exc, debug)


def _exit_at_once(signum, frame):
    # Between commands (start-up, the way out): nothing is half-done, so exit with the signal's code now.
    import os

    word, code = ("interrupted", 130) if signum == signal.SIGINT else ("terminated", 143)
    os.write(2, f"{word}\n".encode())
    os._exit(code)


def main() -> None:
    # One BLAS thread unless the user asks for more: triaxlab's arrays are worked elementwise, and each OpenBLAS
    # thread reserves its own buffer at start, which under a memory limit ends the process with no message.
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    # Past a file-size limit (ulimit -f) a write must fail with an error we can report, not kill the process.
    if hasattr(signal, "SIGXFSZ"):
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _exit_at_once)
    try:
        app()
    except SystemExit as exc:
        from .errors import EXIT_OUTPUT_ERROR

        if exc.code == EXIT_OUTPUT_ERROR:
            # A full disk can leave HDF5's handles in a state the interpreter's own teardown crashes on (a
            # segfault after the message): what could be written is written and closed, so leave at once.
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(EXIT_OUTPUT_ERROR)
        raise
    except BrokenPipeError:
        # The reader closed the pipe (`triaxlab fit ... | head`): not a fault; what was written stays written.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # Python's own flush at exit must not fail again
        sys.exit(0)
    except (MemoryError, ImportError, OSError) as exc:
        # Not a fault of the program nor of the input: the machine (or the process's limit) has no more memory.
        # (A shared library that cannot be mapped is the same shortage, met while it loads.)
        if not isinstance(exc, MemoryError) and not _out_of_memory(exc):
            _internal_error(exc)
        from .errors import EXIT_OUT_OF_MEMORY

        if "--debug" in sys.argv[1:]:
            raise
        typer.echo(
            "error: out of memory; nothing half-written is left in place. Free memory, raise the process's memory "
            "limit, or make the run smaller (fewer samples: output.max_interval, a shorter protocol)",
            err=True,
        )
        sys.exit(EXIT_OUT_OF_MEMORY)
    except Exception as exc:
        _internal_error(exc)


def _internal_error(exc: BaseException) -> None:
    """A fault of the program, not of the input: one line, and the traceback only when asked for."""
    if "--debug" in sys.argv[1:]:
        raise exc
    from .errors import EXIT_INTERNAL

    detail = f": {exc}" if str(exc) else ""
    typer.echo(f"error: internal error ({type(exc).__name__}{detail}); the input is not at fault. --debug shows where it arose", err=True)
    sys.exit(EXIT_INTERNAL)


def _out_of_memory(exc: BaseException) -> bool:
    """Whether an error met while loading a library is the address-space limit's (ulimit -v), not a fault."""
    import errno

    from .memory import address_space_limit

    if getattr(exc, "errno", None) == errno.ENOMEM:
        return True
    text = str(exc)
    loading = "failed to map segment" in text or "cannot allocate memory" in text.lower() or "could not find/load shared object" in text.lower()
    return loading and address_space_limit() is not None


if __name__ == "__main__":
    main()
