"""``python -m eval COMMAND [options]``: dispatch to ``eval.<module>.main(argv)``."""
from __future__ import annotations

import importlib
import sys

# command -> module under eval/ whose main(argv) runs it; other engineers add theirs here
COMMANDS = {
    "table1": "table1",
    "table2": "table2",
    "zoneplate": "zoneplate",
    "aliasing": "aliasing",
    "demo": "demo",
    "bench-synthesis": "bench_synthesis",
    "bench-kernels": "bench_kernels",
    "make-tiles": "make_tiles",
    "compare": "compare",
    "fig5": "fig5",
    "bench-sampler": "bench_sampler",
    "search-single-peak": "search_single_peak",
    "nrooks": "nrooks",
    "bench-batch": "bench_batch",
    "step-lloyd": "step_lloyd",
    "fig10": "fig10",
    "samplers": "samplers",
    "tile-size": "tile_size",
    "bench-threads": "bench_threads",
    "farfield": "farfield",
}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: python -m eval {" + ",".join(COMMANDS) + "} [options]\n"
              "       python -m eval COMMAND --help")
        return 0 if argv else 2
    cmd = argv[0]
    if cmd not in COMMANDS:
        print(f"python -m eval: unknown command {cmd!r}; valid: {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    mod = importlib.import_module(f"eval.{COMMANDS[cmd]}")  # every listed module exists (tested)
    rc = mod.main(argv[1:])
    return rc if isinstance(rc, int) else 0  # some mains return their report (a str or dict)


if __name__ == "__main__":
    sys.exit(main())
