"""Command-line interface: ``softprop run | config | lattice | theory | quasistatic | orbit | figure | reproduce |
sort | design | demo``.

Errors in the input are one line on stderr naming the parameter and its valid
range, exit status 2, no traceback; a numerical blow-up exits with status 3
after writing the last good state; a failed write (full disk, I/O error) with
status 4; SIGINT and SIGTERM with 130 and 143, each on one line saying where the
completed periods are (docs/reliability.md lists the exit codes).
"""
from __future__ import annotations

import errno
import functools
import sys
import warnings
from pathlib import Path
from typing import Annotated, Optional

import typer

from typer.core import TyperCommand, TyperGroup

from softprop.errors import Interrupted, OutputError, ParameterError, SimulationError, did_you_mean
from softprop.apps.experiments import FIGURES
from softprop.progress import LazyProgress


class _Command(TyperCommand):
    """A command whose help lists each argument by its metavar alone (typer appends the Python type, ``MODEL
    <str>``, even to an argument that names its values)."""

    def format_options(self, ctx, formatter) -> None:
        args, opts = [], []
        for param in self.get_params(ctx):
            rv = param.get_help_record(ctx)
            if rv is None:
                continue
            if param.param_type_name == "argument":
                args.append((param.metavar or (param.name or "").upper(), rv[1]))
            else:
                opts.append(rv)
        for title, rows in (("Arguments", args), ("Options", opts)):
            if rows:
                with formatter.section(title):
                    formatter.write_dl(rows)


class _Group(TyperGroup):
    """The ``softprop`` group: click's own usage errors (a missing argument, an unknown option, a value of the
    wrong type: ``--A foo``) as one line ``softprop: error: ...`` on stderr with click's exit status (2), instead
    of click's four-line usage block (typer prints a boxed multi-line panel where rich markup is on)."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        _SIGNAL_REPORTED.clear()  # main() called again in one process (tests)
        try:
            rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except typer.Abort:  # end of input at a prompt
            typer.echo("softprop: aborted", err=True)
            sys.exit(1)
        except typer.TyperException as e:  # click's ClickException: UsageError, BadParameter, NoSuchOption, ...
            if type(e).__name__ == "NoArgsIsHelpError":  # `softprop` alone: the help, as click shows it
                e.show()
            else:
                typer.echo(usage_error_line(e), err=True)
            sys.exit(getattr(e, "exit_code", 2))
        except OSError as e:
            if e.errno != errno.EPIPE:  # `softprop config ring | head -3`: the reader left, nothing to say
                raise
            sys.exit(1)
        if rv == 130 and not _SIGNAL_REPORTED:
            # typer turns a KeyboardInterrupt outside a command's handler (while click parses the arguments)
            # into a silent Exit(130): still one line
            typer.echo("softprop: interrupted (SIGINT)", err=True)
        sys.exit(rv if isinstance(rv, int) else 0)


#: set once :func:`handled` has reported a signal on stderr (so that the group does not report it again)
_SIGNAL_REPORTED: list[str] = []


def usage_error_line(e) -> str:
    """One line for one of click's usage errors: its message (whitespace and newlines collapsed) and where the
    help is."""
    try:
        msg = e.format_message()
    except Exception:  # pragma: no cover - a ClickException always formats
        msg = str(e)
    msg = " ".join(str(msg).split()) or type(e).__name__
    ctx = getattr(e, "ctx", None)
    hint = f" (see '{ctx.command_path} -h')" if ctx is not None and getattr(ctx, "command_path", None) else ""
    return f"softprop: error: {msg}{hint}"


# rich_markup_mode=None: help text is printed as written (rich markup would eat "[ms]" and "[design]"), in
# click's plain layout (no Python types beside the flags); -h is --help on every command
app = typer.Typer(cls=_Group, add_completion=False, pretty_exceptions_enable=False, no_args_is_help=True,
                  rich_markup_mode=None, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100},
                  help="Soft particles in zero-mean oscillating channel flows: Stokesian bead and membrane models and "
                       "the walled lattice-Boltzmann channel.")

#: errno values of an OSError that mean the path given was not usable (bad input, exit 2); any other OSError
#: (ENOSPC, EIO, EDQUOT, EACCES, EROFS, ...) is a failed write or read of the machine (exit 4)
PATH_ERRNOS = frozenset(getattr(errno, n) for n in ("ENAMETOOLONG", "ENOENT", "ENOTDIR", "ELOOP", "EISDIR")
                        if hasattr(errno, n))


def os_error_line(e: OSError) -> tuple[str, int]:
    """(message, exit status) of an OSError that reached a command (no check of softprop's caught it first)."""
    where = e.filename if e.filename is not None else "a file"
    reason = e.strerror or str(e) or type(e).__name__
    if e.errno in PATH_ERRNOS:
        return f"{where}: {reason}", 2
    return f"could not write or read {where}: {reason}", 4


def handled(fn=None, *, resumable: bool = False):
    """The one error handler of every command: what softprop raises becomes one line on stderr and the exit
    status of docs/reliability.md — ParameterError 2, SimulationError 3, OutputError (and any other OSError that
    reaches a command) 4, SIGINT 130, SIGTERM 143. ``resumable`` commands (``run``) say where the completed
    periods of their ``out`` folder are when interrupted."""
    if fn is None:
        return lambda f: handled(f, resumable=resumable)

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except ParameterError as e:
            _fail(str(e), 2)
        except SimulationError as e:
            _fail(str(e), 3)
        except OutputError as e:
            _fail(str(e), 4)
        except OSError as e:
            if e.errno == errno.EPIPE:
                raise
            _fail(*os_error_line(e))
        except (KeyboardInterrupt, Interrupted) as e:
            name, code = (e.signame, e.exit_code) if isinstance(e, Interrupted) else ("SIGINT", 130)
            _SIGNAL_REPORTED.append(name)
            if resumable:
                _interrupted(e, kwargs.get("out"))
            typer.echo(f"softprop: interrupted ({name})", err=True)
            raise typer.Exit(code)

    return wrapper


def command(*a, resumable: bool = False, **kw):
    """``@app.command`` with the plain help layout and the one error handler (:func:`handled`)."""
    def register(fn):
        return app.command(*a, cls=_Command, **kw)(handled(fn, resumable=resumable))
    return register


def _version(value: bool) -> None:
    if value:
        from importlib.metadata import PackageNotFoundError, version

        try:
            typer.echo(f"softprop {version('softprop')}")
        except PackageNotFoundError:  # a source tree that was never installed
            typer.echo("softprop (not installed: no version)")
        raise typer.Exit(0)


@app.callback()
def _main(version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                                help="print the version and exit")] = False):
    pass


def _folder(text) -> Path:
    """The parser of every folder option: a path that names something (typer would turn ``--out ""`` into
    ``Path("")``, which is the current folder, and write there)."""
    if isinstance(text, Path):
        return text
    if not str(text).strip():
        raise typer.BadParameter("must name a folder, got an empty path (use . for the current folder)")
    return Path(text)


SetOpt = Annotated[Optional[list[str]], typer.Option("--set", metavar="KEY=VALUE",
                                                     help="parameter override (repeatable)")]
ConfigOpt = Annotated[Optional[Path], typer.Option("--config", metavar="FILE", help="TOML file of parameters")]
OutOpt = Annotated[Optional[Path], typer.Option("--out", metavar="DIR", parser=_folder,
                                                help="output directory (trajectory, summary, plot)")]
JsonOpt = Annotated[bool, typer.Option("--json", help="print one JSON object on stdout")]
RestartOpt = Annotated[bool, typer.Option("--restart", help="discard the checkpoint in --out (also one of "
                                          "another configuration) and start afresh")]
ExtendOpt = Annotated[bool, typer.Option("--extend", help="continue the checkpoint in --out of the same parameters "
                                         "with fewer periods (or a killed longer run) to --set periods=N: "
                                         "exactly the uninterrupted N-period run")]
#: one default across the commands that have presets (figure, reproduce, sort, design): the quick one
QUICK_DEFAULT = True


#: ``schema_version`` of each command's ``--json`` object, bumped when a key is added, removed or changes meaning
#: (``run --json`` is the run summary: softprop.core.summary.SCHEMA_VERSION)
#: (2: the ``units`` block added; sort 3: per cell ``settled``, ``uncertainty``, ``basis``, ``engine``,
#: ``mesh_nodes``, ``periods``; per pair a signed ``separation_m`` with its ``leader``; ``warnings``)
JSON_SCHEMA_VERSIONS = {"theory": 2, "lattice": 2, "sort": 3, "design": 2, "quasistatic": 2, "orbit": 3}


def _echo_json(obj: dict, command: str) -> None:
    """The ``--json`` object of ``command`` on stdout, ``schema_version`` first and ``units`` last (each key's
    unit: softprop.core.summary.json_units)."""
    from softprop.core.summary import json_units
    from softprop.io.summary import to_json

    if "schema_version" not in obj:
        obj = {"schema_version": JSON_SCHEMA_VERSIONS[command], **obj}
    if "units" not in obj:
        obj = {**obj, "units": json_units(command, obj)}
    typer.echo(to_json(obj))


def _stat(path: Path, name: str, what: str):
    """``os.stat(path)``, None where nothing is there; a path the OS refuses (too long, below a file, a loop of
    links, a NUL character) is a one-line ParameterError naming the option."""
    import os

    try:
        return os.stat(path)
    except FileNotFoundError:
        return None
    except ValueError:
        raise ParameterError(name, f"must be a path without NUL characters, got {str(path)[:80]!r}") from None
    except OSError as e:
        shown = str(path) if len(str(path)) <= 200 else str(path)[:100] + "..." + str(path)[-60:]
        raise ParameterError(name, f"cannot be {what}: {shown} ({e.strerror or e})") from None


def check_out_dir(path: Path, name: str = "--out", create: bool = True) -> Path:
    """Check, before any computing, that ``path`` is (or can become) a folder softprop can write in; with
    ``create``, create it (callers create it last, after every other check: a refused command leaves no empty
    folder behind). Without ``create``, a folder that is not there yet is only checked to be creatable (its
    nearest existing parent is a writable folder)."""
    import os
    import stat

    from softprop.io.atomic import create_exclusive, temp_name

    st = _stat(path, name, "a folder")
    if st is not None and not stat.S_ISDIR(st.st_mode):
        raise ParameterError(name, f"must be a directory, got the file {path}")
    if st is None and not create:
        parent = Path(os.path.abspath(path)).parent
        while _stat(parent, name, "a folder") is None and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir():
            raise ParameterError(name, f"cannot be created: {parent} is a file, not a folder")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise ParameterError(name, f"cannot be created: {parent} is not writable")
        return path
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = temp_name(path / "probe")
        os.close(create_exclusive(probe))  # O_EXCL | O_NOFOLLOW: a name planted there is not followed
        probe.unlink()
    except OSError as e:
        raise ParameterError(name, f"cannot write in {path} ({e.strerror or e})") from None
    return path


def check_in_dir(path: Path, name: str) -> Path:
    """An existing folder to read from (``sort --sweep``), or a one-line ParameterError."""
    import stat

    st = _stat(path, name, "a folder")
    if st is None or not stat.S_ISDIR(st.st_mode):
        raise ParameterError(name.lstrip("-"), f"must be a directory of cached points, got {path}")
    return path


def check_scheduler(address: str) -> str:
    """A Dask scheduler address ``tcp://HOST:PORT`` (or tls://, ucx://) with a host and a numeric port."""
    from urllib.parse import urlsplit

    scheme, _, rest = address.partition("://")
    if scheme not in ("tcp", "tls", "ucx") or not rest:
        raise ParameterError("scheduler", f"must be an address like tcp://HOST:PORT, got {address!r}")
    try:
        parts = urlsplit(address)
        port = parts.port
    except ValueError:
        port = None
        parts = None
    if parts is None or not parts.hostname or port is None or not 1 <= port <= 65535:
        raise ParameterError("scheduler", f"must be an address like tcp://HOST:PORT (a host and a port in "
                                          f"[1, 65535]), got {address!r}")
    return address


def check_workers(workers: int | None) -> int | None:
    """``--workers N``: a number of local worker processes in [1, 4096] (None: the usable cores)."""
    if workers is not None and not 1 <= workers <= 4096:
        raise ParameterError("workers", f"must be in [1, 4096] (local worker processes), got {workers}")
    return workers


def check_model(model: str | None, models) -> str:
    """``model`` if it is one of ``models``, else a one-line ParameterError listing them."""
    if model is None:
        raise ParameterError("MODEL", f"missing: give one of {', '.join(models)} (e.g. softprop run minimal)")
    if model not in models:
        raise ParameterError("MODEL", f"must be one of {', '.join(models)}, got {model!r}"
                             + did_you_mean(model, models))
    return model


def _fail(msg: str, code: int) -> None:
    """``softprop: error: MSG`` on one line (a newline in a value or path is shown as a space), exit ``code``."""
    typer.echo("softprop: error: " + " ".join(str(msg).splitlines()), err=True)
    raise typer.Exit(code)


def _interrupted(e: BaseException, out: Optional[Path]) -> None:
    """One line for a run stopped by SIGINT (KeyboardInterrupt) or SIGTERM (:class:`Interrupted`): where the
    completed periods are; exit 130 / 143. The atomic writers removed the temporary file being written."""
    name, code = (e.signame, e.exit_code) if isinstance(e, Interrupted) else ("SIGINT", 130)
    try:
        # the signal may have stopped an import of numpy: importing it again warns that it was reloaded (not the
        # user's business, and a second line), or fails (then the line says less)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            from softprop.core.writers import CHECKPOINT, saved_note

        note = saved_note(out / CHECKPOINT if out is not None else None)
    except Exception:  # the broken import cannot be retried in this process: a line that needs no module
        note = "nothing was saved (no --out)" if out is None else f"completed periods, if any, are in {out}"
    again = "; rerun the same command to resume" if note.startswith("completed") else ""
    typer.echo(f"softprop: interrupted ({name}); {note}{again}", err=True)
    raise typer.Exit(code)


def _gather(config: Optional[Path], sets: Optional[list[str]], model: str | None = None) -> dict:
    from softprop.config import load_toml, parse_set

    values = {}
    if config is not None:
        values.update(load_toml(config, model))
    values.update(parse_set(sets or [], "--set", _note))
    return values


def _note(line: str) -> None:
    """``softprop: LINE`` on stderr: what the command did with its input that the user should know (a key given
    twice, the last taken); stdout stays the result."""
    typer.echo(f"softprop: {line}", err=True)


def _stderr_is_terminal() -> bool:
    """Whether a progress display on stderr reaches a person (also with --json: stdout is the result)."""
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # a replaced or closed stderr
        return False


@command(context_settings={"help_option_names": []}, resumable=True)
def run(ctx: typer.Context,
        model: Annotated[Optional[str], typer.Argument(metavar="MODEL",
            help="particle model: minimal | ring | capsule | rbc (walled channel: engine=lbm, the lattice, or "
                 "engine=slit, steady slit Stokes; engine=stokes runs rbc_stokes) | rbc_stokes (the RBC, "
                 "unbounded Stokesian flow); `softprop run MODEL --help` lists its parameters")] = None,
        set_: SetOpt = None, config: ConfigOpt = None, out: OutOpt = None, json_: JsonOpt = False,
        restart: RestartOpt = False, extend: ExtendOpt = False,
        help_: Annotated[bool, typer.Option("--help", "-h", help="show this message (and MODEL's parameters "
                                            "with units, defaults and ranges) and exit")] = False):
    """Simulate MODEL in the oscillating Poiseuille flow and report the net step per period."""
    from softprop.api import MODELS, resolve, run as run_api
    from softprop.io.summary import to_json

    if help_:
        typer.echo(ctx.get_help())
        if model in MODELS:
            from softprop.config import help_table

            typer.echo("\n" + help_table(model))
        raise typer.Exit(0)
    check_model(model, MODELS)
    values = _gather(config, set_, model)
    if out is not None:
        check_out_dir(out, create=False)
        resolve(model, values)  # a configuration refused before the folder is made
        check_out_dir(out)
    # the bar is on stderr: with --json too (stdout holds only the result)
    from softprop.engines import DEFAULT_WALLED

    prog = LazyProgress(model if model != "rbc" else f"rbc ({values.get('engine', DEFAULT_WALLED)})",
                        enabled=_stderr_is_terminal())
    try:
        summary = run_api(model, values, out_dir=out, progress=prog, restart=restart, extend=extend).summary
    finally:
        prog.close()
    if json_:
        typer.echo(to_json(summary))
    else:
        _print_summary(summary)
    if out is not None:
        typer.echo(_wrote_note(out), err=True)


def _wrote_note(out: Path) -> str:
    """One line naming the folder of a finished run and the outputs in it (stderr: stdout stays the result)."""
    from softprop.core import writers as W

    names = [n for n in (W.SUMMARY, W.TRAJECTORY, W.PLOT, W.MEMBRANE, W.FINAL_SHAPE, W.CHECKPOINT)
             if (out / n).is_file()]
    return f"softprop: wrote {out}" + (f" ({', '.join(names)})" if names else "")


@command("config")
def config_(model: Annotated[str, typer.Argument(metavar="MODEL", help="minimal | ring | capsule | rbc_stokes | rbc")]):
    """Print a complete, commented TOML of MODEL's parameters with their defaults (a file to start from)."""
    from softprop.api import MODELS
    from softprop.config import template_toml

    check_model(model, MODELS)
    typer.echo(template_toml(model), nl=False)


@command()
def example(name: Annotated[Optional[str], typer.Argument(metavar="NAME", help="an example's name (none: list them)")] = None,
            out: Annotated[Optional[Path], typer.Option("--out", metavar="FILE", help="write it to FILE (a new file) "
                                                        "instead of printing it")] = None):
    """The shipped examples (run configs, figures, a sorting study, a design job, the Python tutorial): without
    NAME a list, one line each; with NAME its text (`softprop example fig1 --out fig1.toml`, then `softprop
    reproduce --config fig1.toml`). The same files as a clone's examples/, from an installed wheel too."""
    from importlib.resources import files

    from softprop.io.atomic import write_text

    # package data (softprop/data/examples): a script is stored as NAME.py.txt, so that no scan of the package's
    # modules takes it for one
    shipped = {p.name.split(".")[0]: p for p in files("softprop.data").joinpath("examples").iterdir()
               if p.name.endswith((".toml", ".py.txt"))}
    if name is None:
        for key in sorted(shipped):
            text = shipped[key].read_text(encoding="utf-8")
            first = next((ln.strip().lstrip("#").strip().strip('"').strip() for ln in text.splitlines()
                          if ln.strip()), "")
            kind = "python" if shipped[key].name.endswith(".py.txt") else "toml"
            typer.echo(f"{key:30s} {kind:6s} {first}")
        return
    name = name.removesuffix(".txt").removesuffix(".toml").removesuffix(".py")  # fig1.toml names fig1 too
    if name not in shipped:
        raise ParameterError("NAME", f"must be one of {', '.join(sorted(shipped))}, got {name!r}"
                             + did_you_mean(name, shipped))
    text = shipped[name].read_text(encoding="utf-8")
    if out is None:
        typer.echo(text, nl=False)
        return
    if out.exists() or out.is_symlink():
        raise ParameterError("--out", f"{out} exists: give a new file (the example does not overwrite one)")
    write_text(out, text)
    typer.echo(f"softprop: wrote {out}", err=True)


def _print_summary(s: dict) -> None:
    """The human-readable summary: one format for every model (the keys of softprop.core.summary.KEYS)."""
    typer.echo(f"model {s['model']} ({s['engine']}): d0 = {s['d0']:.4g}, t_R = {s['t_R']:.4g}, C1 = {s['C1']:.4g}, "
               f"C2 = {s['C2']:.4g}, chi = {s['chi']:.3g}, T1/t_R = {s['T1_over_tR']:.3g}")
    typer.echo("  dx/d0 per period (stroboscopic): " + ", ".join(f"{d / s['d0']:.6g}" for d in s["dx"]))
    typer.echo("  dx/d0 per period (minima):       " + ", ".join(f"{d / s['d0']:.6g}" for d in s["dx_minima"]))
    typer.echo("  v/u~ (forward, backward) = " + ", ".join(f"{v:.6g}" for v in s["v_over_u"] if v is not None)
               + ", dy/d0 = " + ", ".join(f"{d:.5g}" for d in s["dy_over_d0"])
               + (f", volume change {s['volume_change']:.2e}" if s["volume_change"] is not None else ""))
    ff = s["fast_forward"]
    typer.echo(f"  steps {s['steps']} (rejected {s['rejected_steps']}), fast-forward skipped "
               f"{100 * ff['skipped_time_fraction']:.1f}% of the time, wall {s['wall_s']:.2f} s"
               + (f", {s['mlups']:.1f} MLUPS" if s["mlups"] is not None else ""))
    info = s.get("engine_info") or {}
    if info:
        iu = ((s.get("units") or {}).get("keys") or {}).get("engine_info") or {}

        def shown(k, v):
            text = f"{v:.4g}" if isinstance(v, float) else ("x".join(map(str, v)) if isinstance(v, list) else str(v))
            unit = iu.get(k)
            return f"{text} {unit}" if isinstance(unit, str) and unit != "1" else text

        typer.echo(f"  {s['engine']}: " + ", ".join(f"{k} {shown(k, v)}" for k, v in info.items() if v is not None))
    units = s.get("units") or {}
    if units.get("si"):
        from softprop.units import ureg

        def si(key):
            v, unit = units["si"][key]
            return f"{ureg().Quantity(v if not isinstance(v, list) else v[-1], unit).to_compact():.4g~P}"

        sc = units["scale"]
        typer.echo(f"  in SI (L = {sc['length']}, T = {sc['time']}, ETA = {sc['viscosity']}, {sc['source']} scale): "
                   f"d0 = {si('d0')}, t_R = {si('t_R')}, period = {si('period')}"
                   + (f", last step {si('dx')}" if s["dx"] else ""))


@command()
def theory(model: Annotated[str, typer.Argument(metavar="MODEL", help="minimal")],
           set_: SetOpt = None, config: ConfigOpt = None, json_: JsonOpt = False):
    """Closed forms of the minimal model: quasi-static (default), expansion, and the paper's printed form."""
    from softprop.config import RunConfig
    from softprop.theory.minimal import all_forms, params_for_flow

    if model != "minimal":
        raise ParameterError("MODEL", f"theory exists for: minimal, got {model!r}" + did_you_mean(model, ["minimal"]))
    values = _gather(config, set_, "minimal")
    # every key is validated as for `softprop run minimal` (dt, mobility, u2 against u1 and A, ...); the
    # closed forms use the physical ones
    cfg = RunConfig.from_flat("minimal", values, check_steps=False)  # nothing is integrated: any dt
    # the closed forms of the waveform given (a piecewise two-level one is its rectangular pulse), or a
    # refusal naming `waveform`: never the value of another waveform; a value that is not finite is refused
    # naming the parameter that produced it (never printed as nan with exit 0)
    res = all_forms(params_for_flow(cfg.flat(), cfg.flow))
    if json_:
        _echo_json(res, "theory")
    else:
        typer.echo(f"minimal model theory: C1 = {res['C1']:.4g}, C2 = {res['C2']:.4g}")
        for key in ("vp_quasistatic", "vp_expansion", "vp_printed", "dx_over_d0_quasistatic",
                    "dx_over_d0_expansion", "dx_over_d0_printed", "dy1", "dy2"):
            typer.echo(f"  {key:24s} {res[key]:.6g}")


@command()
def figure(name: Annotated[str, typer.Argument(metavar="NAME", help=" | ".join(FIGURES))],
           quick: Annotated[bool, typer.Option("--quick/--full", help="quick preset (default) or the paper's mesh")] = QUICK_DEFAULT,
           out: Annotated[Path, typer.Option("--out", metavar="DIR", parser=_folder, help="output directory")] = Path("softprop-figures")):
    """Run a paper figure's sweep, write its PNG/PDF and data (JSON)."""
    from softprop.apps import experiments
    from softprop.io.atomic import write_text
    from softprop.io.summary import to_json

    mod = experiments.get(name)
    check_out_dir(out)  # before the sweep, not after it
    res = mod.run({"quick": quick})
    from softprop.apps.reproduce import check_line

    for c in res.get("checks", []):
        typer.echo(check_line(c))  # the verdict in words (issue 29, item 4: no [x] marks)
    write_text(out / f"{name}.json", to_json(res))
    paths = mod.plot(res, out)
    typer.echo(f"{name}: {res.get('caption', '')}")
    typer.echo("wrote " + ", ".join(str(p) for p in [out / f"{name}.json", *paths]))


@command()
def demo(out: Annotated[Path, typer.Option("--out", metavar="DIR", parser=_folder, help="output directory")] = Path("softprop-demo"),
         quick: Annotated[bool, typer.Option("--quick", help="adaptive integrator, fewer periods")] = False):
    """The main job (for now): the minimal model and the ring at the paper's parameters, with theory."""
    from softprop.apps.experiments import demo as demo_mod

    check_out_dir(out)
    res = demo_mod.run({"quick": quick, "progress": _stderr_is_terminal()}, out_dir=out)
    demo_mod.plot(res, out)
    typer.echo(demo_mod.report(res))
    typer.echo(f"wrote {out}/demo.json, {out}/demo.png and per-model trajectories")


@command()
def reproduce(quick: Annotated[bool, typer.Option("--quick/--full", help="quick presets (2 cores, < 30 min) or the "
                                                  "paper's parameters (GPU for the RBC parts)")] = QUICK_DEFAULT,
              only: Annotated[Optional[str], typer.Option("--only", metavar="NAMES", help="comma-separated subset "
                                                          "of " + ",".join(FIGURES))] = None,
              scheduler: Annotated[Optional[str], typer.Option("--scheduler", metavar="ADDRESS",
                                                               help="Dask scheduler address tcp://HOST:PORT "
                                                                    "(default: a local cluster)")] = None,
              workers: Annotated[Optional[int], typer.Option("--workers", metavar="N", help="local worker processes "
                                                             "(default: the usable cores)")] = None,
              out: Annotated[Path, typer.Option("--out", metavar="DIR", parser=_folder, help="output directory")] = Path("softprop-reproduce"),
              cache: Annotated[Optional[Path], typer.Option("--cache", metavar="DIR", parser=_folder,
                                                            help="point cache (default OUT/cache)")] = None,
              config: ConfigOpt = None):
    """Reproduce the paper: every figure's sweep (cached, on Dask), PNG/PDF figures, data and a report."""
    from softprop.apps.reproduce import parse_only, read_config, reproduce as run_all, summary_lines

    overrides = {}
    names = parse_only(only)
    if config is not None:
        from softprop.config import read_toml

        file_quick, file_only, overrides = read_config(read_toml(config))
        quick = quick if file_quick is None else file_quick
        names = names or file_only
    check_workers(workers)
    if scheduler is not None:
        check_scheduler(scheduler)
    check_out_dir(out, create=False)
    if cache is not None:
        check_out_dir(cache, "--cache", create=False)
    check_out_dir(out)  # created once every input is checked
    if cache is not None:
        check_out_dir(cache, "--cache")
    rep = run_all(quick=quick, only=names, scheduler=scheduler, out=out, workers=workers, cache_dir=cache,
                  progress=_stderr_is_terminal(), overrides=overrides)
    for line in summary_lines(rep):  # claims counted in words (issue 29, item 4: no [x] marks)
        typer.echo(line)
    typer.echo(f"{rep['points']} points ({rep['computed']} computed, {rep['cached']} cached) in {rep['wall_s']:.0f} s; "
               f"report {out / 'report.md'}")


@command()
def lattice(set_: SetOpt = None, config: ConfigOpt = None, json_: JsonOpt = False,
            measure: Annotated[bool, typer.Option("--measure/--no-measure", help="time 40 coupled steps of this "
                                                  "lattice on this machine for the wall-time estimate")] = True):
    """The lattice values of a walled RBC run (`softprop run rbc` keys, or its dimensionless groups C1, chi, Re,
    T1_over_tR, ...), its node updates and the estimated wall time at the measured MLUPS."""
    from softprop.api import resolve
    from softprop.config.lattice import plan
    from softprop.engines.lbm import measure_mlups

    cfg = resolve("rbc", _gather(config, set_, "rbc"))
    plan(cfg)  # an engine without a fluid lattice is refused before anything is measured
    p = plan(cfg, measure_mlups(cfg) if measure else None)
    if json_:
        _echo_json(p, "lattice")
        return
    lat, g = p["lattice"], p["groups"]
    typer.echo(f"lattice {lat['Sx']} x {lat['ny']} x {lat['Sz']}, tau = {lat['tau']:g} ({lat['collision']}), "
               f"r0 = {lat['r0']:g}: u1 = {lat['u1']:.4g}, kS = {lat['kS']:.4g}, kalpha = {lat['kalpha']:.4g}, "
               f"kB = {lat['kB']:.4g}, kV = {lat['kV']:.4g}, T1 = {lat['T1']} steps, A = {lat['A']:g}")
    typer.echo("groups: " + ", ".join(f"{k} = {v:.4g}" for k, v in g.items()) + f"; Mach {p['mach']:.3g}")
    est = (f"; {p['mlups']:.1f} MLUPS measured -> about {p['wall_s_estimate'] / 3600:.2f} h"
           if p["mlups"] else "")
    typer.echo(f"{lat['periods']} periods = {p['steps']:.4g} steps x {p['nodes']} nodes = "
               f"{p['node_updates']:.3g} node updates, fields {p['field_bytes'] / 2**30:.3g} GiB{est}")


@command()
def sort(cell: Annotated[Optional[list[str]], typer.Option("--cell", metavar="SPEC", help="NAME:d0=8um,kS=7uN/m[,kB=2e-19J] "
                                                            "(repeat per cell type)")] = None,
         height: Annotated[Optional[str], typer.Option("--height", metavar="LENGTH", help="channel height 2w, e.g. 21um")] = None,
         u1: Annotated[Optional[str], typer.Option("--u1", metavar="VELOCITY", help="forward centre-line velocity, e.g. 4.8mm/s")] = None,
         A: Annotated[Optional[float], typer.Option("--A", metavar="NUMBER", help="asymmetry T2/T1 = -u1/u2 (>= 1)")] = None,
         time_: Annotated[Optional[str], typer.Option("--time", metavar="DURATION", help="duration, e.g. 250s")] = None,
         cycles: Annotated[Optional[float], typer.Option("--cycles", metavar="NUMBER", help="duration in flow periods")] = None,
         T1: Annotated[Optional[str], typer.Option("--T1", metavar="DURATION", help="forward section, e.g. 50ms (default: the paper's "
                                                   "T1/t_R of the first cell)")] = None,
         viscosity: Annotated[Optional[str], typer.Option("--viscosity", metavar="VISCOSITY", help="default 1mPa*s")] = None,
         distance: Annotated[Optional[str], typer.Option("--distance", metavar="LENGTH", help="separation to reach, default "
                                                         "100um")] = None,
         sweep_dir: Annotated[Optional[Path], typer.Option("--sweep", metavar="DIR", parser=_folder, help="interpolate from cached RBC points "
                                                           "in this directory (e.g. a reproduce cache)")] = None,
         method: Annotated[Optional[str], typer.Option("--method", metavar="METHOD", help="stokes (default: RBC membrane, unbounded "
                                                       "flow, at each cell's T1/t_R), lbm (walled lattice "
                                                       "channel, preset T1) or slit (the same walls on the steady "
                                                       "slit Stokes engine)")] = None,
         quick: Annotated[bool, typer.Option("--quick/--full", help="mesh/lattice preset of the simulations")] = QUICK_DEFAULT,
         sim: Annotated[Optional[list[str]], typer.Option("--sim", metavar="KEY=VALUE", help="KEY=VALUE override of the simulation's "
                                                          "parameters (softprop run rbc_stokes / rbc keys)")] = None,
         cache: Annotated[Path, typer.Option("--cache", metavar="DIR", parser=_folder, help="point cache of the simulations "
                                             "(made only when something is simulated)")] = Path("softprop-cache"),
         workers: Annotated[Optional[int], typer.Option("--workers", metavar="N", help="local worker processes")] = None,
         table: Annotated[Optional[str], typer.Option("--table", metavar="FILE", help="a CSV pump trace ('t [ms], u [mm/s]' or "
                                                      "'t/T1, u/u1') instead of the rectangular pulse")] = None,
         config: ConfigOpt = None, json_: JsonOpt = False):
    """Plan a sorting experiment in SI units: each cell type's drift, progress, and pairwise separation."""
    from softprop.config import parse_set, read_toml
    from softprop.apps.sorting import SortJob, format_table, plan, tables_from_records

    cli = {"cells": cell or None, "height": height, "u1": u1, "A": A, "time": time_, "cycles": cycles, "T1": T1,
           "viscosity": viscosity, "distance": distance, "table": table}
    check_workers(workers)
    job = SortJob.from_inputs(read_toml(config) if config is not None else {}, cli,
                              parse_set(sim or [], "--sim", _note),
                              method, sweep_dir, base_dir=config.parent if config is not None else None)
    study, method, sweep_dir, sim_over = job.study, job.method, job.sweep_dir, job.sim_overrides
    tables = None
    if sweep_dir is not None:
        check_in_dir(sweep_dir, "--sweep")
        from softprop.core.sweep import PointCache

        tables = tables_from_records(PointCache(sweep_dir).records(), method)
        if not tables:
            raise ParameterError("sweep", f"no finished RBC points of method {method} in {sweep_dir}")
    else:
        check_out_dir(cache, "--cache", create=False)  # the sweep makes it when the first point runs
    # a line per simulated point on stderr (elapsed, time left): also with --json where stderr is a terminal
    log = (lambda m: typer.echo(m, err=True)) if (not json_ or _stderr_is_terminal()) else None
    p = plan(study, tables=tables, method=method, preset="quick" if quick else "full", overrides=sim_over,
             cache_dir=cache, workers=workers, log=log)
    if json_:
        _echo_json(p.as_dict(), "sort")
    else:
        typer.echo(format_table(p))


@command()
def design(config: ConfigOpt = None,
           out: Annotated[Path, typer.Option("--out", metavar="DIR", parser=_folder, help="output folder (design.json, best_waveform.toml, "
                                             "sort.toml, plots, the optuna study design.db)")] = Path("softprop-design"),
           quick: Annotated[bool, typer.Option("--quick/--full", help="coarse settings (default; ~2.5 min on 2 idle "
                                               "cores): fewer g(C) samples, shorter steady runs, 2 periods, no refine "
                                               "trials; --full: the finer settings (~8 min)")] = QUICK_DEFAULT,
           set_: SetOpt = None,
           sim: Annotated[Optional[list[str]], typer.Option("--sim", metavar="KEY=VALUE", help="KEY=VALUE override of the RBC "
                                                            "simulations (softprop run rbc_stokes keys)")] = None,
           cache: Annotated[Optional[Path], typer.Option("--cache", metavar="DIR", parser=_folder, help="point cache (default: OUT/cache)")] = None,
           workers: Annotated[Optional[int], typer.Option("--workers", metavar="N", help="local worker processes")] = None,
           scheduler: Annotated[Optional[str], typer.Option("--scheduler", metavar="ADDRESS", help="Dask scheduler address "
                                                            "tcp://HOST:PORT")] = None,
           storage: Annotated[Optional[str], typer.Option("--storage", metavar="URL", help="optuna storage URL (default "
                                                          "sqlite:///OUT/design.db)")] = None,
           json_: JsonOpt = False):
    """Design the zero-mean waveform that separates two cell types fastest under the given limits (SI inputs:
    a [design] table, or --set KEY=VALUE), verified by simulation and compared with the paper's waveform."""
    from softprop.config import parse_set, read_toml
    from softprop.apps.design import DesignJob, check_storage, design as run_design, format_report

    cli = {}
    for k, v in parse_set(set_ or [], "--set", _note).items():
        cli[k] = design_value(k, v)
    check_workers(workers)
    job = DesignJob.from_inputs(read_toml(config) if config is not None else {}, cli,
                                parse_set(sim or [], "--sim", _note),
                                quick=quick)
    client = check_scheduler(scheduler) if scheduler is not None else None
    check_out_dir(out, create=False)
    if cache is not None:
        check_out_dir(cache, "--cache", create=False)
    if storage is not None:
        storage = check_storage(storage)  # opened now: a bad URL or driver is refused before any computing
    check_out_dir(out)
    # progress lines on stderr: also with --json where stderr is a terminal (stdout holds only the result)
    log = (lambda m: typer.echo(m, err=True)) if (not json_ or _stderr_is_terminal()) else None
    res = run_design(job, out, cache_dir=cache, client=client, workers=workers, log=log, storage=storage)
    if json_:
        _echo_json(res, "design")
    else:
        typer.echo(format_report(res))


def design_value(key: str, text: str):
    """A --set value of the design: lists as separated names (cells by ``;``, pair by ``,``), numbers as numbers,
    quantities as text. An empty entry (``cells=a:...;;b:...``, a trailing separator) is refused, not dropped."""
    if key in ("cells", "pair"):
        sep = ";" if key == "cells" else ","
        items = [x.strip() for x in text.split(sep)]
        if not text.strip() or not all(items):
            raise ParameterError(key, f"has an empty entry in {text!r}; give the entries separated by {sep!r}, "
                                      "each non-empty")
        return items
    try:
        return int(text) if text.lstrip("+-").isdigit() else float(text)
    except ValueError:
        return text


@command()
def quasistatic(model: Annotated[str, typer.Argument(metavar="MODEL", help="minimal | capsule | rbc_stokes")],
                T1_tR: Annotated[Optional[list[float]], typer.Option("--T1-tR", metavar="NUMBER", help="T1/t_R of the direct runs "
                                                                     "(repeatable; default 10 30 100)")] = None,
                set_: SetOpt = None, config: ConfigOpt = None,
                cache: Annotated[Path, typer.Option("--cache", metavar="DIR", parser=_folder, help="point cache")] = Path("softprop-cache"),
                workers: Annotated[Optional[int], typer.Option("--workers", metavar="N", help="local worker processes")] = None,
                json_: JsonOpt = False):
    """The quasi-static waveform theory against direct runs: g(C) from steady runs, the predicted step per
    period, and the direct step at several T1/t_R (the transient error)."""
    from softprop.apps.quasistatic import theory_check

    values = _gather(config, set_, model if model in ("minimal", "capsule", "rbc_stokes") else None)
    check_workers(workers)
    check_out_dir(cache, "--cache", create=False)  # the sweep makes it when the first point runs
    res = theory_check(model, values, tuple(T1_tR or (10.0, 30.0, 100.0)), cache_dir=cache, workers=workers)
    failed = [r["T1_over_tR"] for r in res["rows"] if r["direct_dx_over_d0"] is None]
    if json_:
        _echo_json(res, "quasistatic")
        _quasistatic_failed(failed, len(res["rows"]), cache)
        return
    typer.echo(f"{model}: g(C) = " + ", ".join(f"{k}: {v:.8g}" for k, v in res["g"].items())
               + f"; predicted q = dx/(u1 T1) = {res['q_predicted']:.6g}")
    typer.echo(f"{'T1/t_R':>8} {'predicted dx/d0':>16} {'direct dx/d0':>14} {'rel. error':>11} {'lag [t_R]':>10}")
    for r in res["rows"]:
        if r["direct_dx_over_d0"] is None:
            typer.echo(f"{r['T1_over_tR']:8.4g} {r['predicted_dx_over_d0']:16.6g}   (direct run failed)")
            continue
        typer.echo(f"{r['T1_over_tR']:8.4g} {r['predicted_dx_over_d0']:16.6g} {r['direct_dx_over_d0']:14.6g} "
                   f"{r['rel_error']:11.3g} {r['lag_tR']:10.3g}")
    _quasistatic_failed(failed, len(res["rows"]), cache)


def _quasistatic_failed(failed: list, total: int, cache: Path) -> None:
    """Exit 1 (after the result is printed) when a direct run failed: the check is incomplete, and a script must
    not take it for a comparison at every T1/t_R."""
    if failed:
        _fail(f"quasistatic: {len(failed)} of {total} direct runs failed (T1/t_R = "
              f"{', '.join(f'{t:g}' for t in failed)}); their records are in the cache {cache}", 1)


@command(context_settings={"help_option_names": []})
def orbit(ctx: typer.Context,
          model: Annotated[Optional[str], typer.Argument(metavar="MODEL",
              help="a quasi-steady model: minimal | ring | capsule | rbc_stokes (Stokesian), rbc or capsule with "
                   "engine=slit (the walled slit); not engine=lbm (its fluid state is not carried)")] = None,
          set_: SetOpt = None, config: ConfigOpt = None, out: OutOpt = None, json_: JsonOpt = False,
          help_: Annotated[bool, typer.Option("--help", "-h", help="show this message and the orbit's keys, and "
                                              "exit")] = False):
    """The periodic state directly: Newton-Krylov shooting on the period map (the step per period of the orbit,
    its residual and Floquet multipliers). Orbit keys (--set): start_periods, start_from, orbit_tol, max_maps, jvp_step,
    multipliers, krylov_dim, solver, symmetry, trust_radius, picard_rho, half_period; every other key is MODEL's
    run key (docs/orbit.md)."""
    from softprop.api import MODELS
    from softprop.apps.orbit import find_orbit, split_keys

    if help_:
        typer.echo(ctx.get_help())
        typer.echo("\n" + _orbit_keys_table())
        raise typer.Exit(0)
    check_model(model, MODELS)
    values = _gather(config, set_, model)
    if out is not None:
        check_out_dir(out, create=False)
    from softprop.apps.orbit import build

    build(model, split_keys(values)[1])  # a configuration refused before any computing or folder
    if out is not None:
        check_out_dir(out)
    res = find_orbit(model, values, out=out, log=lambda m: typer.echo(m, err=True))
    if json_:
        _echo_json(res, "orbit")
    else:
        _print_orbit(res)
    if out is not None:
        typer.echo(f"softprop: wrote {out} (orbit.json, maps/"
                   + (", checkpoint.npz: `softprop run` with the same run keys and --out continues from the orbit"
                      if res["continue"] and res["continue"].endswith("checkpoint.npz") else "") + ")", err=True)
    if not res["converged"]:
        # the result (converged false) is printed and written, but a script must not take it for an orbit
        tol = res["tolerances"]
        _fail(f"orbit: not converged: residual {res['residual_over_d0']:.3g} d0 above orbit_tol "
              f"{tol['orbit_tol']:g} after {res['period_maps']} period maps (max_maps = {tol['max_maps']}); raise "
              "max_maps or start_periods, or try solver=hookstep", 1)


def _orbit_keys_table() -> str:
    from softprop.apps.orbit import ORBIT_KEYS

    rows = [f"  {k:14s} default {d!s:8s} {doc}" for k, (d, _, _, doc) in ORBIT_KEYS.items()]
    return "Orbit keys (every other --set key is the model's, `softprop run MODEL --help`):\n" + "\n".join(rows)


def _print_orbit(r: dict) -> None:
    """The orbit in words: its step, residual, cost and multipliers."""
    state = "converged" if r["converged"] else "NOT converged"
    typer.echo(f"orbit {r['model']} ({r['engine']}): {state}, dx/d0 = {r['dx_over_d0']:+.10g} per period, "
               f"residual {r['residual_over_d0']:.3g} d0, {r['newton_steps'] if r['newton_steps'] is not None else '-'}"
               f" Newton steps, {r['period_maps']} period maps after {r['start_periods']} start periods")
    if r["multipliers"]:
        typer.echo("  multipliers |m| (phase): " + ", ".join(f"{m['abs']:.5g} ({m['phase']:+.3g})"
                                                          for m in r["multipliers"])
                   + f"; translations x, z neutral (1); {r['multiplier_maps']} period maps")
        typer.echo(f"  stable: {r['stable']} ({r['marginal']} marginal: within neutral_tol of the unit circle)")
    typer.echo("  v/u~ = " + ", ".join(f"{v:.6g}" for v in r["v_over_u"] if v is not None)
               + ", dy/d0 = " + ", ".join(f"{d:.5g}" for d in r["dy_over_d0"]) + f", tilt {r['tilt_deg']:.3g} deg")


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"softprop: warning: {message}", file=sys.stderr if file is None else file)


def _on_sigterm(signum, frame):
    """SIGTERM (what SLURM, systemd and ``kill`` send) as an exception in the main thread, like SIGINT's
    KeyboardInterrupt: the cleanup on the way out runs (temporary files removed, the lock released) and ``run``
    says where the completed periods are. Further SIGTERMs are ignored while it unwinds (SIGKILL still works)."""
    import signal

    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Interrupted(signum)


def main():  # pragma: no cover - console entry point
    import os
    import signal

    from softprop import passive_threads

    # the command-line program (not the library) prints warnings as one line each; catch_warnings restores the
    # interpreter's warning display when the program returns (main() called from Python leaves no trace). A run
    # starts here: the passive thread defaults are set for it (and the sweep's worker processes it starts),
    # unless the user set them, and taken back when main() returns. The SIGTERM handler comes first and every
    # step after it is inside the try: a signal at any moment of the start-up is one line (softprop.__main__, the
    # console script, installs the same handler before this module is imported)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    applied = {}
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            applied = passive_threads()
            app()
    except Interrupted as e:  # outside `run` (which says where its periods are)
        typer.echo(f"softprop: interrupted ({e.signame})", err=True)
        sys.exit(e.exit_code)
    except KeyboardInterrupt:
        typer.echo("softprop: interrupted (SIGINT)", err=True)
        sys.exit(130)
    finally:
        signal.signal(signal.SIGTERM, previous)
        for k in applied:
            os.environ.pop(k, None)


if __name__ == "__main__":  # pragma: no cover
    main()
