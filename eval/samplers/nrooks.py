"""``python -m eval nrooks``: blue noise that is also N-rooks stratified in every pixel.

Sections (``--sections``, default all):

``routes``
    How to reach the constraint (`bnsampler.stratify`), measured on the step block at 16 and
    64 spp: projection alone; projection + constrained RDF repair at several schedules (the
    shipped route); constrained synthesis from a per-pixel Latin-hypercube start with the step
    target (the ``constrain`` hook through the whole schedule).
``blocks``
    nu_eff, Omega, delta_min and the stratification defect of the film block (the balanced
    ``k x k``-pixel block that repeats over the film), unconstrained (``m = 1``) against
    stratified with ``m`` strata per axis (``m = spp``: N-rooks), for step and single-peak.
``render``
    ``python -m eval samplers`` (its ``edges`` case is scenes/edges.xml) into ``OUT/samplers``:
    ``bluenoise`` with step, step-nrooks and step-mj against Mitsuba's ``independent``,
    ``stratified``, ``multijitter`` and ``ldsampler`` on *edges* (rays, box filter, linear PSNR)
    and the *sphere* under the image protocol at 16-128 spp, the *zone plate* at 1-4 spp (with
    its error character), and the knob patterns (step-strata<m>) at 16 and 64 spp.
``pareto``
    The figure edge dB vs smooth dB vs Omega over the knob ``m`` (from the two sections above).
``placement`` (not in the default set)
    Clamping vs reflecting samples into their strata, 16 spp (`section_placement`).

Everything is written to ``--out`` (default eval/results/nrooks/): ``routes.md``, ``blocks.md``
(+ ``.json``), ``samplers/`` (eval samplers' outputs), ``pareto.png`` and ``summary.md`` (the goal
of the N-rooks variants, checked).
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

from bnsampler import atomic
from bnsampler import stratify as S
from ..harness.imageio import save_figure
from ..harness import commandline
from ..harness import fingerprint as fp

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_OUT = ROOT / "eval" / "results" / "nrooks"
SECTIONS = ("routes", "blocks", "render", "pareto", "placement")
STOCK = ("independent", "stratified", "multijitter", "ldsampler")
EDGE_SPP = (16, 32, 64, 128)
ZP_SPP = (1, 2, 4)
KNOB_SPP = (16, 64)
BLOCK_SPP = (4, 16, 32, 64, 128)
BLOCK_BASES = ("step", "single-peak")


# ---------------------------------------------------------------------------------------------
# blocks

def _stats(off, k):
    from bnsampler import analysis
    st = analysis.statistics(S.block_points(off, k))
    return {"nu_eff": st["nu_eff"], "omega": st["omega"], "delta_min": st["delta_min"],
            "defect": S.stratification_defect(off)}


def _knob_ok(pat: str, spp: int) -> bool:
    strata = S.split_pattern(pat)[1]
    return not isinstance(strata, int) or strata == 0 or (strata < spp and spp % strata == 0)


def section_blocks(out: Path, spp_list=BLOCK_SPP, bases=BLOCK_BASES, *, knob: bool = True,
                   command: str = "python -m eval nrooks --sections blocks") -> list[dict]:
    """The film blocks' statistics; ``knob``: step's ``-strata<m>`` patterns at `KNOB_SPP` too."""
    from bnsampler.mitsuba.tables import balanced_table
    rows = []
    for base in bases:
        for spp in spp_list:
            pats = knob_patterns(base) if (knob and base == "step" and spp in KNOB_SPP) else \
                [base, base + S.NROOKS_SUFFIX, base + S.MJ_SUFFIX]
            for pat in (p for p in pats if _knob_ok(p, spp)):
                t0 = time.perf_counter()
                off, k, info = balanced_table(spp=spp, pattern=pat)
                strata = S.split_pattern(pat)[1]
                m = 1 if strata is None else (spp if strata in (0, "mj") else strata)
                rows.append({"pattern": base, "name": pat, "spp": spp, "k": k, "strata": m,
                             "mj": strata == "mj", **_stats(off, k), "seconds": time.perf_counter() - t0})
                print(rows[-1], flush=True)
    lines = ["# Film block: unconstrained vs stratified (m strata per axis; m = spp: N-rooks; MJ: multi-jittered)", "",
             f"`{command}`. The balanced k x k-pixel block that repeats over the "
             "film (`bnsampler.mitsuba.tables.balanced_table`, tile seed 0; the patterns `<p>-strata<m>`, "
             f"`<p>-nrooks`, `<p>-mj`: `bnsampler.stratify.stratify_block`, {S.DEFAULT_ITERATIONS} iterations, "
             f"T = {S.DEFAULT_TEMPERATURE}). nu_eff in nu_hex, delta_min in d_hex; N-rooks defect = fraction of "
             "samples in an over-full stratum of the spp strata per axis (0: exactly N-rooks). seconds: "
             "loading or building the table (built on first use; this project's 2-core machine, shared).", "",
             "| pattern | spp | k | m | nu_eff | Omega | delta_min | N-rooks defect | seconds |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['name']} | {r['spp']} | {r['k']} | {'MJ' if r['mj'] else r['strata']} | {r['nu_eff']:.3f} | "
                     f"{r['omega']:.3f} | {r['delta_min']:.3f} | {r['defect']:.3f} | {r['seconds']:.1f} |")
    atomic.write_text(out / "blocks.md", fp.stamp_markdown("\n".join(lines)))
    atomic.write_text(out / "blocks.json", json.dumps(rows, indent=1))
    return rows


def section_routes(out: Path) -> list[dict]:
    from bnsampler import spectra
    from bnsampler.mitsuba.tables import balanced_table
    from bnsampler.patterns.synthesized import PROFILE
    from bnsampler.synthesis import synthesize
    rows = []
    for spp in KNOB_SPP:
        off, k, _ = balanced_table(spp=spp, pattern="step")
        rows.append({"spp": spp, "route": "unconstrained (balanced block)", **_stats(off, k), "seconds": 0.0})
        for name, it, T in [("projection only", 0, 0.05), ("projection + repair", 60, 0.005),
                            ("projection + repair", 120, 0.05),
                            ("projection + repair", S.DEFAULT_ITERATIONS, S.DEFAULT_TEMPERATURE)]:
            t0 = time.perf_counter()
            new, _ = S.stratify_block(off, k, iterations=it, temperature=T)
            rows.append({"spp": spp, "route": f"{name}, {it} it, T {T}", **_stats(new, k),
                         "seconds": time.perf_counter() - t0})
            print(rows[-1], flush=True)
        # Constrained synthesis from scratch: per-pixel Latin hypercube start, step target, the
        # projection as the constrain hook through the whole (fast-profile) schedule.
        rng = np.random.default_rng(1)
        n = k * k * spp
        lhs = (rng.permuted(np.tile(np.arange(spp), (k * k, 2, 1)), axis=2) + rng.random((k * k, 2, spp))) / spp
        init = S.block_points(np.transpose(lhs, (0, 2, 1)), k)
        cells = np.arange(k * k)
        base = np.stack([cells % k, cells // k], 1)[:, None, :].astype(np.float64)

        def constrain(p):
            q = S.project_strata(np.clip(p.reshape(k * k, spp, 2) * k - base, S.INSET, 1 - S.INSET))
            return ((q + base) / k).reshape(-1, 2)
        opts = {key: PROFILE[key] for key in ("alpha", "stuck_window", "dtype")}
        t0 = time.perf_counter()
        res = synthesize(spectra.get_spectrum("step"), n, seed=1, init=init, constrain=constrain, **opts)
        new = S.block_offsets(res.points, k, spp)
        rows.append({"spp": spp, "route": f"constrained synthesis from LHS, {res.iterations} it", **_stats(new, k),
                     "seconds": time.perf_counter() - t0})
        print(rows[-1], flush=True)
    lines = ["# Routes to a per-pixel N-rooks step block", "",
             "`python -m eval nrooks --sections routes`; step, tile seed 0; seconds on this project's "
             "2-core machine while other jobs shared it (compare within the table only).", "",
             "| spp | route | nu_eff | Omega | delta_min | N-rooks defect | seconds |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['spp']} | {r['route']} | {r['nu_eff']:.3f} | {r['omega']:.3f} | {r['delta_min']:.3f} | "
                     f"{r['defect']:.3f} | {r['seconds']:.1f} |")
    atomic.write_text(out / "routes.md", fp.stamp_markdown("\n".join(lines)))
    return rows


def section_placement(out: Path, *, spp: int = 16, seeds: int = 4) -> list[dict]:
    """Clamp vs reflect placement (`bnsampler.stratify.project_strata`) of -nrooks and -mj at ``spp``.

    Builds both blocks from the step table, renders them through ``mi.render`` as ``tile_file``
    samplers on the edges and sphere-image cases of `eval samplers` (the references it cached
    under ``out/samplers``, so run ``--sections render`` first) and scores them the same way.
    """
    import glob
    import re as _re
    import mitsuba as mi
    from bnsampler import analysis
    from bnsampler.mitsuba.tables import balanced_table
    from bnsampler.pointset import save_points
    from bnsampler.tiles import cache_dir
    from . import running as SM
    from ..harness.imageio import read_exr
    from ..harness.psnr import psnr
    SM.setup_mitsuba()
    cfg = SM.Config()
    base, k, _ = balanced_table(spp=spp, pattern="step")
    rows = []
    for strata in (None, "mj"):
        for placement in ("clamp", "reflect"):
            if placement == "clamp":  # the sampler's own table (clamp is what stratify_block defaults to)
                new = balanced_table(spp=spp, pattern="step" + (S.MJ_SUFFIX if strata else S.NROOKS_SUFFIX))[0]
            else:
                new, _ = S.stratify_block(base, k, strata=strata, placement=placement)
            ph = (new * spp) % 1
            st = analysis.statistics(S.block_points(new, k))
            path = cache_dir() / f"nrooks-placement-{strata or 'nrooks'}-{placement}-spp{spp}.npz"  # a tile_file
            save_points(path, S.block_points(new, k))
            row = {"pattern": "step-mj" if strata else "step-nrooks", "placement": placement, "spp": spp,
                   "nu_eff": st["nu_eff"], "omega": st["omega"],
                   "on_edges": float(np.mean((ph < 1e-3) | (ph > 1 - 1e-3)))}
            for case_name in ("edges", "sphere-image"):
                case = SM.CASES[case_name]
                case.setup()
                text, params, _ = case.source(cfg)
                refs = glob.glob(str(out / "samplers" / case_name / "reference-*.exr"))
                ref = read_exr(max(refs, key=lambda f: Path(f).stat().st_mtime))  # the current one
                xml = SM.with_block(text, "sampler", f'<sampler type="bluenoise"><integer name="sample_count" '
                                    f'value="{spp}"/><string name="tile_file" value="{path}"/></sampler>')
                live = _re.sub(r"<!--.*?-->", "", xml, flags=_re.S)
                used = {key: str(v) for key, v in {**params, "spp": spp}.items() if f"${key}" in live}
                scene = mi.load_string(xml, **used)
                v = [psnr(np.array(mi.render(scene, seed=sd)), ref, colour=case.colour) for sd in range(seeds)]
                row[case_name] = (float(np.mean(v)), float(np.std(v, ddof=1)))
            rows.append(row)
            print(row, flush=True)
    lines = [f"# Clamp vs reflect placement into the strata ({spp} spp, step)", "",
             f"`python -m eval nrooks --sections placement`; {seeds} seeds, PSNR as in eval samplers (same "
             "references). on edges = fraction of coordinates within 1e-3 of a stratum edge.", "",
             "| pattern | placement | nu_eff | Omega | on edges | edges dB | sphere-image dB |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['pattern']} | {r['placement']} | {r['nu_eff']:.3f} | {r['omega']:.3f} | {r['on_edges']:.3f} | "
                     f"{r['edges'][0]:.2f} ± {r['edges'][1]:.2f} | {r['sphere-image'][0]:.2f} ± {r['sphere-image'][1]:.2f} |")
    # rendered from tile files of step-nrooks and step-mj, not from the sampler's default pattern
    atomic.write_text(out / "placement.md", fp.stamp_markdown("\n".join(lines), deliberate={"pattern": "step-nrooks/step-mj"}))
    return rows


# ---------------------------------------------------------------------------------------------
# renders (through `eval samplers`), goal and Pareto

def knob_patterns(base: str = "step", spps=KNOB_SPP) -> list[str]:
    """Pattern names along the constraint-strength knob: none, ``-strata<m>``, ``-nrooks``, ``-mj``."""
    ms = sorted({m for spp in spps for m in S.valid_strata(spp)[1:-1]})
    return [base] + [f"{base}-strata{m}" for m in ms] + [f"{base}{S.NROOKS_SUFFIX}", f"{base}{S.MJ_SUFFIX}"]


def section_render(out: Path, *, seeds: int, spp_list=EDGE_SPP, zp_spp=ZP_SPP, knob: bool = True) -> None:
    """Run `eval samplers` (its registry has the ``edges`` case) into ``out/samplers``.

    Each run's ``samplers.csv``/``samplers.md`` is kept as ``samplers-<run>.csv``/``.md`` (a run
    rewrites the plain names); cells done before are reused.
    """
    import shutil
    from . import running
    d = out / "samplers"
    common = ["--seeds", str(seeds), "--out", str(d), "--quiet", "--samplers", *STOCK]
    head = ["step", "step" + S.NROOKS_SUFFIX, "step" + S.MJ_SUFFIX]
    runs = [("main", ["--scenes", "edges", "sphere-image", "--spp", *map(str, spp_list), "--patterns", *head])]
    if zp_spp:
        runs.append(("zoneplate", ["--scenes", "zoneplate", "--spp", *map(str, zp_spp), "--patterns", *head]))
    if knob:
        for spp in KNOB_SPP:
            ok = [p for p in knob_patterns() if p not in head and _knob_ok(p, spp)]
            runs.append((f"knob{spp}", ["--scenes", "edges", "sphere-image", "--spp", str(spp), "--patterns", *ok]))
    for tag, args in runs:
        running.main(args + common)
        for ext in ("csv", "md"):
            shutil.copyfile(d / f"samplers.{ext}", d / f"samplers-{tag}.{ext}")


def read_rows(out: Path) -> list[dict]:
    """The rows of every ``out/samplers/samplers-<run>.csv`` (numbers converted, first of duplicates)."""
    rows, seen = [], set()
    for path in sorted((out / "samplers").glob("samplers-*.csv")):
        with open(path, newline="") as fh:
            got = list(csv.DictReader(fh))
        for r in got:
            for key in ("psnr_mean", "psnr_std", "seconds", "structure_db", "lf_energy", "reference_ceiling_db"):
                r[key] = float(r[key]) if r.get(key) not in (None, "") else float("nan")
            for key in ("requested_spp", "spp"):
                r[key] = int(r[key])
            r["label"] = f"bluenoise({r['pattern']})" if r["sampler"] == "bluenoise" else r["sampler"]
            if (r["case"], r["label"], r["requested_spp"]) not in seen:
                seen.add((r["case"], r["label"], r["requested_spp"]))
                rows.append(r)
    return rows


def _get(rows, case, label, spp):
    return next((r for r in rows if r["case"] == case and r["label"] == label and r["requested_spp"] == spp), None)


def summarize(out: Path, rows: list[dict], blocks: list[dict]) -> str:
    """The N-rooks variants' goal at each spp: edges margin and smooth share, for -nrooks and -mj."""
    lines = ["# The N-rooks goal, checked", "",
             "From eval/results/nrooks/samplers/samplers-*.csv (`python -m eval nrooks --sections render`). "
             "edges: scenes/edges.xml, rays, box filter, linear PSNR; sphere: image protocol (sRGB PSNR). "
             "best stock = the better of multijitter and ldsampler where it ran at the column's spp or "
             "below (ldsampler runs at 16 for 32 and 64 for 128: marked *). margin = pattern - best stock "
             "on edges (>= 0: at least as good as the best stock sampler); share = (pattern - best stock) / "
             "(step - best stock) on the sphere (>= 90 %: most of step's gain kept).", "",
             "| spp | pattern | edges dB | best stock edges | margin | sphere dB | step sphere | best stock sphere | share | goal met |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for spp in sorted({r["requested_spp"] for r in rows if r["case"] == "edges"}):
        stock_e = [r for lab in ("multijitter", "ldsampler") if (r := _get(rows, "edges", lab, spp))]
        stock_s = [r for lab in ("multijitter", "ldsampler") if (r := _get(rows, "sphere-image", lab, spp))]
        step_s = _get(rows, "sphere-image", "bluenoise(step)", spp)
        if not stock_e or not stock_s or step_s is None:
            continue
        be = max(stock_e, key=lambda r: r["psnr_mean"])
        bs = max(stock_s, key=lambda r: r["psnr_mean"])
        for pat in ("step", "step" + S.NROOKS_SUFFIX, "step" + S.MJ_SUFFIX):
            e, s_ = _get(rows, "edges", f"bluenoise({pat})", spp), _get(rows, "sphere-image", f"bluenoise({pat})", spp)
            if e is None or s_ is None:
                continue
            margin = e["psnr_mean"] - be["psnr_mean"]
            gain = step_s["psnr_mean"] - bs["psnr_mean"]
            share = (s_["psnr_mean"] - bs["psnr_mean"]) / gain if gain > 0 else float("nan")
            met = margin >= 0 and share >= 0.9
            star = lambda r: r["label"] + ("*" if r["spp"] != spp else "")  # noqa: E731
            lines.append(f"| {spp} | {pat} | {e['psnr_mean']:.2f} | {be['psnr_mean']:.2f} ({star(be)}) | {margin:+.2f} | "
                         f"{s_['psnr_mean']:.2f} | {step_s['psnr_mean']:.2f} | {bs['psnr_mean']:.2f} ({star(bs)}) | "
                         f"{100 * share:.0f} % | {'yes' if met else 'no'} |")
    zp = [r for r in rows if r["case"] == "zoneplate" and r["sampler"] == "bluenoise"]
    if zp:
        lines += ["", "Zone plate, the error character at 1-4 spp (PSNR; structure score in dB, "
                  "`eval.samplers.error_character`; low-frequency error energy):", "",
                  "| spp | pattern | PSNR | structure dB | lf energy |", "|---|---|---|---|---|"]
        for r in sorted(zp, key=lambda r: (r["requested_spp"], r["pattern"])):
            lines.append(f"| {r['requested_spp']} | {r['pattern']} | {r['psnr_mean']:.2f} ± {r['psnr_std']:.2f} | "
                         f"{r['structure_db']:.1f} | {r['lf_energy']:.2e} |")
    text = fp.stamp_markdown("\n".join(lines))
    atomic.write_text(out / "summary.md", text)
    return text


def _knob_label(spp: int, pat: str) -> str:
    strata = S.split_pattern(pat)[1]
    return {None: "none", 0: "N-rooks", "mj": "MJ"}.get(strata, f"m={strata}")


def section_pareto(out: Path, rows: list[dict], blocks: list[dict]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(KNOB_SPP), figsize=(6.5 * len(KNOB_SPP), 5))
    for ax, spp in zip(np.atleast_1d(axes), KNOB_SPP):
        pts = []
        for pat in knob_patterns():
            if not _knob_ok(pat, spp):
                continue
            e, s_ = _get(rows, "edges", f"bluenoise({pat})", spp), _get(rows, "sphere-image", f"bluenoise({pat})", spp)
            b = next((b for b in blocks if b["name"] == pat and b["spp"] == spp), None)
            if e and s_ and b:
                pts.append((e["psnr_mean"], s_["psnr_mean"], b["omega"], _knob_label(spp, pat)))
        if pts:
            P = np.array([p[:3] for p in pts], dtype=float)
            ax.plot(P[:, 0], P[:, 1], "-", color="0.6", zorder=1)
            sc = ax.scatter(P[:, 0], P[:, 1], c=P[:, 2], cmap="viridis", s=80, zorder=2, edgecolor="k")
            for x, y, om, lab in pts:
                ax.annotate(f"{lab}\nΩ={om:.3f}", (x, y), textcoords="offset points", xytext=(7, -6), fontsize=7)
            fig.colorbar(sc, ax=ax, label="Ω of the film block")
        for lab, mk, col in (("independent", "x", "C0"), ("stratified", "s", "C1"), ("multijitter", "^", "C3"),
                             ("ldsampler", "D", "C4")):
            e, s_ = _get(rows, "edges", lab, spp), _get(rows, "sphere-image", lab, spp)
            if e and s_:
                note = "" if e["spp"] == spp else f" ({e['spp']} spp)"
                ax.scatter([e["psnr_mean"]], [s_["psnr_mean"]], marker=mk, color=col, s=60, label=lab + note, zorder=3)
        ax.set_xlabel("edges PSNR, dB (scenes/edges.xml, rays, box filter)")
        ax.set_ylabel("sphere PSNR, dB (image protocol)")
        ax.set_title(f"{spp} spp: bluenoise(step) along the stratification knob")
        ax.legend(fontsize=7, loc="lower left")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, out / "pareto.png")
    plt.close(fig)


def build_parser() -> argparse.ArgumentParser:
    """The options of ``python -m eval nrooks``."""
    ap = commandline.parser("nrooks", __doc__)
    ap.add_argument("--sections", nargs="+", default=[x for x in SECTIONS if x != "placement"], choices=SECTIONS,
                    help='which parts to run (placement is not in the default set) (default: %(default)s)')
    ap.add_argument("--seeds", type=int, default=4, help="renders per cell (default 4)")
    ap.add_argument("--spp", type=int, nargs="+", default=list(EDGE_SPP), help="spp of edges/sphere (default 16 32 64 128)")
    ap.add_argument("--zoneplate-spp", type=int, nargs="*", default=list(ZP_SPP),
                    help="spp of the zone plate (none given: leave it out) (default: %(default)s)")
    ap.add_argument("--block-spp", type=int, nargs="+", default=list(BLOCK_SPP),
                    help="spp of the blocks section (default: %(default)s)")
    ap.add_argument("--bases", nargs="+", default=list(BLOCK_BASES),
                    help="base patterns of the blocks section (default: %(default)s)")
    ap.add_argument("--no-knob", action="store_true",
                    help="render and measure only m = 1 and m = spp (and MJ), not the -strata<m> patterns")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT,
                    help='output directory (default: eval/results/nrooks)')
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)
    if a.seeds < 2:
        ap.error("--seeds must be >= 2 (a standard deviation is reported)")
    for opt, values in (("--spp", a.spp), ("--zoneplate-spp", a.zoneplate_spp), ("--block-spp", a.block_spp)):
        if any(s < 1 or s > 1024 for s in values):
            ap.error(f"{opt} values must be in [1, 1024]")
    a.out.mkdir(parents=True, exist_ok=True)
    blocks = None
    if "routes" in a.sections:
        section_routes(a.out)
    if "blocks" in a.sections:
        blocks = section_blocks(a.out, tuple(a.block_spp), tuple(a.bases), knob=not a.no_knob,
                                command="python -m eval nrooks " + " ".join(sys.argv[1:] if argv is None else argv))
    if "render" in a.sections:
        section_render(a.out, seeds=a.seeds, spp_list=tuple(a.spp), zp_spp=tuple(a.zoneplate_spp),
                       knob=not a.no_knob)
    if "placement" in a.sections:
        section_placement(a.out, seeds=a.seeds)
    if "pareto" in a.sections:
        blocks = blocks if blocks is not None else json.loads((a.out / "blocks.json").read_text())
        rows = read_rows(a.out)
        section_pareto(a.out, rows, blocks)
        print(summarize(a.out, rows, blocks))
    return 0
