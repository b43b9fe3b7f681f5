"""The fingerprint of the defaults that shape a result file, computed from the code.

A result file under ``eval/results`` records which defaults it was made with, so that
``python -m eval results --check`` (`eval.maintenance.results`) finds every file a later change
of defaults leaves stale. How to use it in a writer: call `fingerprint(scope)` once per run and
embed it the way the file type allows: a Markdown report ends with `markdown_line` (or pass the
text through `stamp_markdown`); a JSON payload gets a ``"fingerprint"`` key (`stamp_json`, before
`eval.harness.store.write_json` computes its digest); a CSV gets a last column ``fingerprint``
(`CSV_COLUMN`, the same value on every row), or is covered by the JSON sidecar of the same stem;
an image is covered by the Markdown file that embeds it or by a JSON sidecar of the same stem.
``scope`` names the defaults that shaped the file: ``"patterns"`` (point sets from the shipped
pattern tiles: the paper's tables and figures), ``"sampler"`` (rendered with the ``bluenoise``
sampler from its shipped tables, which carry the synthesis route they were built with: every
component but ``synthesis``), ``"tiles"`` (a run that builds tiles or tables itself: all of
`COMPONENTS`), ``"synthesis"`` (point sets and patterns only: the pattern parameters and the
synthesis route; ``sizes=`` names the point counts, see `current`) or ``"none"`` (shaped by
none of these defaults).
A file made on purpose under other settings names them: ``fingerprint("sampler",
deliberate={"tile_points": 4096})`` records ``tile_points=4096`` and ``(deliberate:
tile_points=4096)``; the check then compares every other component.

The components (`current`): ``tile_points`` (`bnsampler.mitsuba.mapping.DEFAULT_TILE_POINTS`),
``tables`` (`bnsampler.mitsuba.tables.TABLE_VERSION` and a digest of the shipped tables'
arrays), ``dimensions`` and ``pattern`` (the sampler's ``DEFAULT_DIMENSIONS`` and
``DEFAULT_PATTERN``, read from its source so that no Mitsuba variant is needed), ``patterns``
(a digest of the shipped pattern tiles' arrays, the default step and single-peak spectra and
the N-rooks/multi-jitter repair schedule) and ``synthesis`` (a digest of the ``fast``
profile's route at each size: the cut-off and far field it resolves to and the options in force
there, at every power of two from 64 to `ROUTE_UP_TO` points unless ``sizes`` names others).
Options that are off (None or False), and far-field options where the far field does not run,
do not enter the digests, so an option that is off by default leaves every fingerprint as it was.

>>> fp = fingerprint("synthesis")
>>> parse(markdown_line("synthesis")).values == parse_value(fp).values
True
>>> stale_components(parse_value(fp))
[]
"""
from __future__ import annotations

import ast
import functools
import hashlib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

from bnsampler.errors import BNSamplerError

__all__ = ["COMPONENTS", "SCOPES", "CSV_COLUMN", "ROUTE_UP_TO", "FingerprintError", "Fingerprint",
           "current", "fingerprint", "markdown_line", "stamp_markdown", "stamp_json", "parse",
           "parse_value", "stale_components"]

#: every component, in the order a fingerprint lists them
COMPONENTS = ("tile_points", "tables", "dimensions", "pattern", "patterns", "synthesis")
#: scope -> the components that shape a file of that kind
SCOPES = {"sampler": COMPONENTS[:5], "tiles": COMPONENTS, "synthesis": ("patterns", "synthesis"),
          "patterns": ("patterns",), "none": ()}
#: the CSV column that carries the fingerprint
CSV_COLUMN = "fingerprint"
#: the synthesis route enters the fingerprint at the powers of two from 64 to this many points:
#: the paper's sizes and the sampler's tiles (twice the default tile); larger sets are
#: experiments whose files state their own settings
ROUTE_UP_TO = 1 << 15
_PREFIX = "fingerprint: "
_NONE = "none"
_ROUTE_NAME = re.compile(r"ROUTE|NUFFT")
#: the sizes the ``synthesis`` component covers unless a writer names its own
DEFAULT_SIZES = tuple(1 << k for k in range(6, ROUTE_UP_TO.bit_length()))


class FingerprintError(BNSamplerError):
    """A bad scope or component name; the message lists the valid ones."""


@dataclass(frozen=True)
class Fingerprint:
    """A parsed fingerprint: recorded ``values`` and the ``deliberate`` settings it declares."""

    values: dict = field(default_factory=dict)
    deliberate: dict = field(default_factory=dict)


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=repr).encode()).hexdigest()[:10]


def _on(options: dict) -> dict:
    return {k: v for k, v in options.items() if v is not None and v is not False}


def _sampler_constant(name: str) -> str:
    """A string constant of the sampler module, read from its source (``os.environ.get``'s default)."""
    src = Path(__file__).resolve().parents[2] / "bnsampler" / "mitsuba" / "sampler.py"
    for node in ast.parse(src.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == name for t in node.targets):
            value = node.value
            if isinstance(value, ast.Call) and len(value.args) == 2:  # os.environ.get(NAME, default)
                value = value.args[1]
            return str(ast.literal_eval(value))
    raise FingerprintError(f"bnsampler/mitsuba/sampler.py defines no {name}")


def _arrays_digest(folder: Path) -> str:
    """A digest of the names and arrays of the ``.npz`` files in ``folder``."""
    import numpy as np
    h = hashlib.sha256()
    for path in sorted(folder.glob("*.npz")):
        h.update(path.name.encode())
        with np.load(path) as data:
            for key in sorted(data.files):
                h.update(key.encode() + np.ascontiguousarray(data[key]).tobytes())
    return h.hexdigest()


def _tables() -> str:
    """`TABLE_VERSION` and a digest of the shipped balanced tables' names and arrays."""
    from bnsampler.mitsuba.tables import TABLE_VERSION, shipped_dir
    return f"v{TABLE_VERSION}-{_arrays_digest(shipped_dir)[:10]}"


def _patterns() -> str:
    from bnsampler import spectra, stratify
    from bnsampler.patterns import synthesized
    from bnsampler.tiles import shipped_dir
    return _digest({"tiles": _arrays_digest(shipped_dir), "step": repr(spectra.get_spectrum("step")),
                    "single-peak": repr(spectra.get_spectrum(synthesized.DEFAULT_PEAK_PRESET)),
                    "repair": [stratify.DEFAULT_ITERATIONS, stratify.DEFAULT_TEMPERATURE, stratify.INSET]})


def _route(n: int) -> dict:
    """The synthesis route of the ``fast`` profile at ``n`` points (cut-off, far field, options)."""
    import inspect

    from bnsampler.methods import common
    fast = common.PROFILES["fast"]
    far_ok = "far" in inspect.signature(common.resolve_r_cut).parameters
    r_cut = common.resolve_r_cut(n, fast["r_cut"], **({"far": True} if far_ok else {}))
    far = None
    if hasattr(common, "resolve_far_field"):  # a target with a spectrum (step, single-peak)
        far = common.resolve_far_field(n, fast.get("far_field"), r_cut, True)
    on = _on(fast)
    options = {k: v for k, v in on.items() if k != "r_cut" and (far or not k.startswith("far_"))
               and (on.get("finish") or not k.startswith("finish"))}
    return {"r_cut": r_cut, "far_field": far, "options": options}


def _synthesis(sizes: tuple[int, ...]) -> str:
    from bnsampler.methods import common
    routes = {name: getattr(common, name) for name in dir(common)
              if name.isupper() and _ROUTE_NAME.search(name)}
    return _digest({"route": [_route(n) for n in sizes], "routes": _on(routes)})


def _sizes(key: str) -> tuple[int, ...]:
    """The sizes of a ``synthesis`` or ``synthesis@n1,n2`` key."""
    if "@" not in key:
        return DEFAULT_SIZES
    try:
        return tuple(int(x) for x in key.split("@", 1)[1].split(","))
    except ValueError:
        raise FingerprintError(f"bad sizes in fingerprint component {key!r}") from None


@functools.lru_cache(maxsize=1)
def _current() -> tuple:
    from bnsampler.mitsuba.mapping import DEFAULT_TILE_POINTS
    return (("tile_points", str(DEFAULT_TILE_POINTS)), ("tables", _tables()),
            ("dimensions", _sampler_constant("DEFAULT_DIMENSIONS")),
            ("pattern", _sampler_constant("DEFAULT_PATTERN")),
            ("patterns", _patterns()), ("synthesis", _synthesis(DEFAULT_SIZES)))


def current(scope: str = "sampler", *, sizes=None) -> dict:
    """The components of ``scope`` as the code defines them now (component -> value string).

    ``sizes``: the point counts whose synthesis route shaped the file (default `DEFAULT_SIZES`);
    the component is then named ``synthesis@n1,n2``.
    """
    if scope not in SCOPES:
        raise FingerprintError(f"scope must be one of {', '.join(SCOPES)}, not {scope!r}")
    values = {k: v for k, v in _current() if k in SCOPES[scope]}
    if sizes is not None and "synthesis" in values:
        sizes = tuple(sorted({int(n) for n in sizes}))
        if not sizes or sizes[0] < 1:
            raise FingerprintError(f"sizes must be positive point counts, got {sizes!r}")
        values = {(f"synthesis@{','.join(map(str, sizes))}" if k == "synthesis" else k):
                  (_synthesis(sizes) if k == "synthesis" else v) for k, v in values.items()}
    return values


def fingerprint(scope: str = "sampler", *, deliberate: dict | None = None, sizes=None) -> str:
    """The fingerprint value: ``key=value`` per component, then ``(deliberate: key=value, ...)``.

    ``deliberate`` maps components (of ``scope``) to the settings a file was made with on
    purpose; ``sizes`` as for `current`.
    """
    values = current(scope, sizes=sizes)
    sized = {k.split("@", 1)[0]: k for k in values}  # "synthesis" stands for its sized key
    deliberate = {k: str(v) for k, v in (deliberate or {}).items()}
    bad = sorted(set(deliberate) - set(sized))
    if bad:
        raise FingerprintError(f"deliberate component(s) {bad} not in scope {scope!r}: {', '.join(values)}")
    values.update({sized[k]: "_".join(v.split()) for k, v in deliberate.items()})
    text = " ".join(f"{k}={v}" for k, v in values.items()) or _NONE
    if deliberate:
        text += " (deliberate: " + ", ".join(f"{k}={v}" for k, v in deliberate.items()) + ")"
    return text


def markdown_line(scope: str = "sampler", **kw) -> str:
    """The line a Markdown report ends with (keywords as for `fingerprint`)."""
    return _PREFIX + fingerprint(scope, **kw)


def stamp_markdown(text: str, scope: str = "sampler", **kw) -> str:
    """``text`` ending with its fingerprint line (an earlier fingerprint line is replaced)."""
    body = "\n".join(ln for ln in text.rstrip("\n").split("\n") if not ln.startswith(_PREFIX)).rstrip("\n")
    return f"{body}\n\n{markdown_line(scope, **kw)}\n"


def stamp_json(payload: dict, scope: str = "sampler", **kw) -> dict:
    """``payload`` with a ``"fingerprint"`` key (keywords as for `fingerprint`)."""
    return {**payload, "fingerprint": fingerprint(scope, **kw)}


def parse_value(value: str) -> Fingerprint:
    """A fingerprint value (as `fingerprint` writes it) parsed.

    >>> parse_value("tile_points=4096 tables=v1 (deliberate: tile_points=4096)")
    Fingerprint(values={'tile_points': '4096', 'tables': 'v1'}, deliberate={'tile_points': '4096'})
    """
    value = value.strip()
    deliberate = {}
    m = re.search(r"\s*\(deliberate: (.*)\)\s*$", value)
    if m:
        value = value[:m.start()]
        deliberate = dict(part.split("=", 1) for part in m.group(1).split(", ") if "=" in part)
    if value == _NONE:
        return Fingerprint({}, deliberate)
    tokens = value.split()
    if not tokens or not all("=" in t for t in tokens):
        raise FingerprintError(f"not a fingerprint: {value!r}")
    values = dict(t.split("=", 1) for t in tokens)
    unknown = sorted(k for k in values if k.split("@", 1)[0] not in COMPONENTS)
    if unknown:
        raise FingerprintError(f"unknown component(s) {unknown}; valid: {', '.join(COMPONENTS)}")
    return Fingerprint(values, deliberate)


def parse(text: str) -> Fingerprint | None:
    """The fingerprint line of a Markdown text (the last one), or None if it has none."""
    lines = [ln for ln in text.split("\n") if ln.startswith(_PREFIX)]
    return parse_value(lines[-1][len(_PREFIX):]) if lines else None


def stale_components(fp: Fingerprint) -> list[tuple[str, str, str]]:
    """``(component, recorded, current)`` for every recorded component that differs from the code,
    except those the fingerprint declares deliberate."""
    now = dict(_current())
    out = []
    for k, v in fp.values.items():
        if k in fp.deliberate or k.split("@", 1)[0] in fp.deliberate:
            continue
        value = _synthesis(_sizes(k)) if k.startswith("synthesis@") else now[k]
        if value != v:
            out.append((k, v, value))
    return out
