"""The evaluation harness's command line: ``python -m eval COMMAND`` or ``bnsampler-eval COMMAND``.

`COMMANDS` maps each command to the module whose ``main(argv) -> int`` runs it and whose
``build_parser()`` describes its options; `GROUPS` orders the commands for ``--help``, each with
one line of description. An error the harness recognises (bad input: a ValueError such as
`bnsampler.errors.BNSamplerError`; a file that cannot be read; a usage error) is printed as one
line on stderr, with exit status 2.
"""
from __future__ import annotations

import importlib
import sys
import textwrap
from dataclasses import dataclass

__all__ = ["Command", "COMMANDS", "GROUPS", "usage", "main"]


@dataclass(frozen=True)
class Command:
    """One command: the module under ``eval`` that runs it, its help group and description."""

    module: str
    group: str
    summary: str


GROUPS = ("paper reproduction", "your own scenes", "sampler evaluation", "benchmarks",
          "experiments", "maintenance")

_P, _E, _S, _B, _X, _M = GROUPS  # paper, own scenes, samplers, benchmarks, experiments, maintenance

#: command -> `Command`, in the order ``--help`` lists them within each group.
COMMANDS: dict[str, Command] = {
    "demo": Command("paper.demo", _P, "a small Table II and zone-plate montage on the built-in scenes in about a minute"),
    "table1": Command("paper.table1", _P, "Table I: frequency and spatial statistics of every pattern beside the paper's"),
    "table2": Command("paper.table2", _P, "Table II: PSNR against samples per pixel for every pattern"),
    "gallery": Command("paper.gallery", _P,
                       "the pattern gallery: every pattern's points, periodogram, RDF and Table I row"),
    "fig5": Command("paper.fig5", _P, "Fig. 4-5: the single-peak family, target against measured spectrum"),
    "fig10": Command("paper.fig10", _P, "Fig. 10: dart throwing beside its dual"),
    "zoneplate": Command("paper.zoneplate", _P, "Fig. 1 and 8: each pattern sampling the zone plate, with its spectrum"),
    "aliasing": Command("paper.aliasing", _P, "Fig. 7: predicted against measured error spectra of cosines"),
    "step-lloyd": Command("paper.step_lloyd", _P, "App. C: what Lloyd iterations do to step blue noise"),
    "compare": Command("paper.compare", _P, "the spectrum-matching optimizers compared at equal time"),
    "search-single-peak": Command("experiments.search_single_peak", _P,
                                  "fit the single-peak family's parameters to the paper's Fig. 5"),
    "samplers": Command("samplers.running", _S, "bluenoise against Mitsuba's stock samplers, through mi.render"),
    "nrooks": Command("samplers.nrooks", _S, "blue noise that is also N-rooks stratified in every pixel"),
    "tile-size": Command("samplers.tile_size", _S, "the sampler's tile size: build cost against image quality"),
    "pmj02bn": Command("samplers.pmj02bn_study", _S,
                       "the pmj02bn sequences (nets, spectrum, build time) and where they stand on hard edges"),
    "samplers-pathtraced": Command("samplers.pathtraced", _S,
                                   "screen-space error of path-traced scenes: Z-order Sobol dimensions against stock samplers"),
    "bench-synthesis": Command("bench.bench_synthesis", _B, "synthesis time against accuracy, cut-off and scaling"),
    "bench-kernels": Command("bench.bench_kernels", _B, "backends of the all-pairs and cell-list kernels"),
    "bench-sampler": Command("bench.bench_sampler", _B, "the bluenoise Mitsuba sampler's cost and film pattern"),
    "bench-threads": Command("bench.bench_threads", _B, "the threaded kernels under OpenMP's wait policies"),
    "bench-batch": Command("bench.bench_batch", _B, "the batch runner serially and on 1 and 2 Dask workers"),
    "bench-balancing": Command("bench.bench_balancing", _B, "the image-plane balancing's cost against the tile size"),
    "farfield": Command("experiments.farfield", _X, "the pairs beyond the cut-off on a particle mesh (not adopted)"),
    "multilevel": Command("experiments.multilevel", _X, "large step sets by upsample-and-refine levels against the cut-off"),
    "finish": Command("experiments.finish", _X, "the synthesis finished by all pairs or the far field to 12 nu_hex"),
    "make-tiles": Command("samplers.make_tiles", _M, "rebuild the tiles and tables shipped with the package"),
    "margins": Command("maintenance.margins", _M,
                       "margins of the statistical tests over seeds and numba CPU targets"),
    "regression-refs": Command("maintenance.regression", _M,
                               "render the reference mean and variance images of the render-regression test"),
    "results": Command("maintenance.results", _M,
                       "list the result files whose fingerprint of the defaults no longer matches the code"),
}

#: extra overview lines: (group, command, hint, description) for a command used another way.
_ALSO = ((_E, "table2", "--scene FILE.xml ...", "Table II of your own Mitsuba scene files (-D NAME=VALUE as in mitsuba)"),
         (_E, "table2", "--batch FILE.toml", "several scenes, protocols and patterns from one TOML file"),
         (_E, "table2", "--workers N", "the same on a local Dask cluster (--scheduler ADDRESS for a running one)"))


def usage(prog: str = "python -m eval") -> str:
    """The overview ``--help`` prints: every command, grouped, with its one-line description."""
    lines = [f"usage: {prog} COMMAND [options]", f"       {prog} COMMAND --help", "",
             "The evaluation harness of bnsampler: it reproduces the paper's tables and figures,",
             "measures your own scenes, compares samplers and benchmarks the library.", ""]
    rows = [(c.group, name, c.summary) for name, c in COMMANDS.items()]
    rows += [(g, f"{name} {hint}", text) for g, name, hint, text in _ALSO]
    width = max(len(r[1]) for r in rows) + 2
    for group in GROUPS:
        here = [r for r in rows if r[0] == group]
        if here:
            lines.append(f"{group}:")
            for _, name, text in here:  # descriptions wrapped to 100 columns under their start
                lines += textwrap.wrap(text, 100, initial_indent=f"  {name:<{width}}",
                                       subsequent_indent=" " * (width + 2), break_on_hyphens=False)
            lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def load(command: str):
    """The module of ``command`` (imported on first use)."""
    return importlib.import_module(f"eval.{COMMANDS[command].module}")


def _known_errors() -> tuple[type[BaseException], ...]:
    import tomllib

    from bnsampler.errors import BNSamplerError
    # bad input raises ValueError (BNSamplerError is one) with a message naming the parameter
    return (BNSamplerError, ValueError, OSError, tomllib.TOMLDecodeError)


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Run one command; bare, ``-h`` or ``--help``: print the overview (exit 2 when bare)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if prog is None:
        prog = "python -m eval" if sys.argv and sys.argv[0].endswith("__main__.py") else "bnsampler-eval"
    if not argv or argv[0] in ("-h", "--help"):
        sys.stdout.write(usage(prog))
        return 0 if argv else 2
    cmd = argv[0]
    from .harness import commandline
    commandline.PROG = prog  # the command's own --help and errors name the same program
    if cmd not in COMMANDS:
        print(f"{prog}: error: unknown command {cmd!r}; valid: {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    try:
        with commandline.one_line_errors():
            rc = load(cmd).main(argv[1:])
    except _known_errors() as exc:
        print(f"{prog} {cmd}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # raise SystemExit("message"): the same one line, exit status 2
        if exc.code is None or isinstance(exc.code, int):
            raise
        text = " ".join(str(exc.code).split())
        text = text.split(": ", 1)[1] if text.startswith(f"{prog} {cmd}: ") else text
        print(f"{prog} {cmd}: error: {text}", file=sys.stderr)
        return 2
    return rc if isinstance(rc, int) else 0  # some mains return their report (a str or dict)


def _one_line(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    if isinstance(exc, OSError) and exc.filename is not None and str(exc.filename) not in text:
        text = f"{text}: {exc.filename}"
    return " ".join(text.split())
