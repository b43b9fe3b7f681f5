"""Command line: ``bnsampler patterns | generate | stats``."""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

from . import __version__, lazy, patterns
from .methods.common import AUTO_R_CUT, AUTO_IN_WORDS


def _parse_value(text: str):
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return {"none": None, "true": True, "false": False}.get(text.lower(), text)


def cmd_patterns(args) -> int:
    for name in patterns.available(include_inputs=True):
        pat = patterns.get_pattern(name)
        tag = " [synthesized]" if pat.synthesized else ""
        print(f"{name}{tag}: {pat.description}" + (f" ({pat.citation})" if pat.citation else ""))
        for pname, (default, desc) in pat.params.items():
            if pname == "callback":
                continue
            print(f"    --param {pname}={default!s:<8} {desc}")
    return 0


PROGRESS_FROM_N = 16384  # below this a synthesis takes about a second: no bar


def _progress_bar(pat, t_min: float):
    """A tqdm bar over the temperature schedule (log T from 0 to log t_min), with E shown."""
    from tqdm import tqdm
    bar = tqdm(total=100, unit="%", desc=pat.name, leave=False, file=sys.stderr, mininterval=0.5,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining} {postfix}")

    def cb(p):
        frac = min(1.0, math.log(max(p.temperature, t_min)) / math.log(t_min))
        step = int(100 * frac) - bar.n
        if step > 0 or p.iteration % 25 == 0:
            bar.set_postfix_str(f"it={p.iteration} T={p.temperature:.3g} E={p.best_energy:.4g}", refresh=False)
            bar.update(max(step, 0))
    return bar, cb


def cmd_generate(args) -> int:
    from .pointset import save_points
    from .tiles import build_tile
    pat = patterns.get_pattern(args.pattern)
    params = {k: _parse_value(v) for k, v in (kv.split("=", 1) for kv in args.param)}
    for key in ("profile", "nu0", "p0", "sigma", "preset", "spectrum", "alpha", "stuck_window", "n_bins",
                "smoothing", "max_iterations", "dtype", "r_cut", "start", "finish", "finish_from"):
        val = getattr(args, key, None)
        if val is not None:
            params[key] = val
    if args.all_pairs:
        params["r_cut"] = None
    if args.spectrum is not None and args.pattern != "tabulated":
        raise SystemExit("--spectrum FILE goes with the pattern 'tabulated'")
    if args.allow_unrealizable:
        params["allow_unrealizable"] = True
    bar = cb = None
    if pat.run is not None and not args.quiet and args.n >= PROGRESS_FROM_N:
        from .synthesis import PROFILES
        t_min = float(params.get("t_min", PROFILES[params.get("profile", "fast")]["t_min"]))
        bar, cb = _progress_bar(pat, t_min)
    try:
        pts, meta = build_tile(pat.name, args.n, args.seed, callback=cb, **params)
    finally:
        if bar is not None:
            bar.close()
    save_points(args.output, pts, metadata=meta)
    if not args.quiet:
        extra = f", E={meta['final_energy']:.4g}" if "final_energy" in meta else ""
        print(f"wrote {args.output}: {len(pts)} points of {pat.name} (seed {args.seed}) "
              f"in {meta['seconds']:.2f} s{extra}", file=sys.stderr)
    return 0


def cmd_stats(args) -> int:
    import numpy as np
    from .analysis import statistics
    from .pointset import load_points
    sets = [load_points(f)[0] for f in args.files]
    stats = statistics(sets if len(sets) > 1 else sets[0])
    stats = {k: (float(v) if isinstance(v, (np.floating, float)) else v) for k, v in stats.items()}
    if args.json:
        print(json.dumps(stats))
    else:
        units = {"nu_eff": "nu_hex", "delta_min": "d_hex", "delta_avg": "d_hex"}
        for k, v in stats.items():
            print(f"{k:>10}: {v:.4g}" if isinstance(v, float) else f"{k:>10}: {v}",
                  units.get(k, ""))
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="bnsampler", description=__doc__)
    ap.add_argument("--version", action="version", version=f"bnsampler {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)

    sp = sub.add_parser("patterns", help="list the patterns and their parameters")
    sp.set_defaults(func=cmd_patterns)

    sg = sub.add_parser("generate", help="generate (or synthesize) a point set and write it",
                        epilog=f"Synthesis route by n (fast profile, the default): {AUTO_IN_WORDS}. "
                               "--all-pairs or --profile paper: all pairs at every n (cost n^2 per iteration).")
    sg.add_argument("pattern", help="pattern name (see `bnsampler patterns`)")
    sg.add_argument("-n", type=int, default=4096, help="number of points (default 4096)")
    sg.add_argument("--seed", type=int, default=0)
    sg.add_argument("-o", "--output", required=True, help="output file (.npz with metadata, or text)")
    sg.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                    help="pattern parameter (repeatable)")
    g = sg.add_argument_group("spectrum (step, single-peak, tabulated)")
    g.add_argument("--nu0", type=float, help="step/peak frequency in units of nu_max (1.0 = largest realizable step)")
    g.add_argument("--p0", type=float, help="peak mass (at 4096 points)")
    g.add_argument("--sigma", type=float, help="peak Gaussian width (at 4096 points)")
    g.add_argument("--preset", choices=[*"abcde", "e-paper"],
                   help="Fig. 5 configuration (single-peak; default e-paper, the paper's 5e)")
    g.add_argument("--spectrum", metavar="FILE", help="tabulated target spectrum (pattern 'tabulated')")
    g.add_argument("--allow-unrealizable", action="store_true", help="synthesize a target failing Eq. (5)")
    s = sg.add_argument_group("synthesis options (defaults: the profile's)")
    s.add_argument("--profile", choices=["fast", "paper"],
                   help="fast (default: float32, stuck window 5, alpha 0.8) or paper (Sec. 4: float64, 20, 0.9)")
    s.add_argument("--alpha", type=float)
    s.add_argument("--stuck-window", type=int, dest="stuck_window")
    s.add_argument("--n-bins", type=int, dest="n_bins")
    s.add_argument("--smoothing", type=float, help="RDF smoothing sigma in bins")
    s.add_argument("--max-iterations", type=int, dest="max_iterations")
    s.add_argument("--dtype", choices=["float32", "float64"])
    s.add_argument("--r-cut", type=float, dest="r_cut",
                   help=f"force/RDF cut-off in units of d_hex (default auto: {AUTO_R_CUT})")
    s.add_argument("--all-pairs", action="store_true", dest="all_pairs",
                   help="no cut-off: every pair on [0, 0.5] (the paper; cost n^2 per iteration)")
    s.add_argument("--start", choices=["random", "jittered"], help="start set (default random)")
    s.add_argument("--finish", choices=["pairs", "far"],
                   help="below --finish-from go on by all pairs (pairs) or by the far field out to 12 nu_hex "
                        "on the cut-off (far): the spectrum's fine structure, at a multiple of the time")
    s.add_argument("--finish-from", type=float, dest="finish_from",
                   help="temperature at which --finish takes over (default 0.01)")
    sg.add_argument("-q", "--quiet", action="store_true")
    sg.set_defaults(func=cmd_generate)

    ss = sub.add_parser("stats", help="Table I statistics of point-set file(s) (several: averaged)")
    ss.add_argument("files", nargs="+")
    ss.add_argument("--json", action="store_true", help="print one JSON object")
    ss.set_defaults(func=cmd_stats)
    return ap


def main(argv=None) -> int:
    if argv is None:  # the program itself (not a caller in its own process): no jitted BLAS runs here
        lazy.skip_blas_probe()
    args = build_parser().parse_args(argv)
    try:
        rc = args.func(args)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler, not at interpreter exit
        return rc
    except ValueError as exc:  # every validation error of the library is a ValueError (BNSamplerError)
        print(f"bnsampler {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader went away (`bnsampler patterns | head`): stop quietly, like any Unix filter.
        # stdout is pointed at /dev/null so that the interpreter's final flush does not raise again.
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):
            pass
        return 1


if __name__ == "__main__":
    sys.exit(main())
