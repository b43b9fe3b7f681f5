"""``python -m eval results --check``: result files whose fingerprint of the defaults is stale."""
from __future__ import annotations

import json

import pytest

from eval import cli
from eval.harness import fingerprint as fp
from eval.harness.store import read_json, write_json
from eval.maintenance import results


def _states(root):
    return {str(s.path.relative_to(root)): s for s in results.check_tree(root)}


def test_fingerprint_follows_the_code(monkeypatch):
    now = fp.current("tiles")
    assert list(now) == list(fp.COMPONENTS)
    from bnsampler.mitsuba import mapping
    assert now["tile_points"] == str(mapping.DEFAULT_TILE_POINTS)
    assert fp.current("synthesis", sizes=[4096]) == {"patterns": now["patterns"],
                                                     "synthesis@4096": fp._synthesis((4096,))}
    recorded = fp.parse_value(fp.fingerprint())
    assert fp.stale_components(recorded) == []
    # a change of a default is seen: the recorded value differs from the code's
    real = fp._current()
    monkeypatch.setattr(fp, "_current", lambda: tuple((k, "changed" if k == "tile_points" else v)
                                                      for k, v in real))
    assert [k for k, _, _ in fp.stale_components(recorded)] == ["tile_points"]


def test_route_sizes_are_separate():
    small, large = fp._synthesis((4096,)), fp._synthesis((65536,))
    assert small != large and fp._synthesis((4096,)) == small  # deterministic, size-specific


@pytest.mark.parametrize("bad", ["tile_points", "nonsense=1", "colour=red"])
def test_bad_fingerprints_are_refused(bad):
    with pytest.raises(ValueError):
        fp.parse_value(bad)


def test_bad_scope_and_deliberate_are_refused():
    with pytest.raises(ValueError, match="scope must be one of"):
        fp.fingerprint("everything")
    with pytest.raises(ValueError, match="not in scope"):
        fp.fingerprint("synthesis", deliberate={"tile_points": 4096})


def _tree(tmp_path):
    root = tmp_path / "results"
    (root / "a").mkdir(parents=True)
    (root / "a" / "good.md").write_text(fp.stamp_markdown("# ok\n\n![](plot.png)\n"))
    (root / "a" / "plot.png").write_bytes(b"png")
    (root / "a" / "beside.png").write_bytes(b"png")  # not linked: the directory's report covers it
    stale = fp.markdown_line().replace(f"tile_points={fp.current()['tile_points']}", "tile_points=4096")
    (root / "b").mkdir()
    (root / "b" / "old.md").write_text(f"# old\n\n![](err.png)\n\n{stale}\n")
    (root / "b" / "err.png").write_bytes(b"png")
    (root / "b" / "planned.md").write_text(fp.stamp_markdown("# deliberate", deliberate={"tile_points": 4096}))
    (root / "b" / "bare.md").write_text("# no fingerprint\n")
    value = fp.fingerprint("synthesis", sizes=[1024])
    (root / "c.csv").write_text(f"x,{fp.CSV_COLUMN}\n1,{value}\n2,{value}\n")
    (root / "t.csv").write_text("x\n1\n")
    write_json(root / "t.json", fp.stamp_json({"key": {"a": 1}}, "none"))
    (root / "lone.json").write_text(json.dumps([1, 2]))
    (root / "c").mkdir()
    (root / "c" / "orphan.exr").write_bytes(b"exr")
    (root / "m").mkdir()
    (root / "m" / "index.json").write_text(json.dumps(fp.stamp_json({"a": {"spp": 4}}, "none")))
    (root / "m" / "a.mean.exr").write_bytes(b"exr")  # covered by its directory's manifest
    return root


def test_check_sorts_every_file(tmp_path):
    root = _tree(tmp_path)
    got = {k: s.state for k, s in _states(root).items()}
    assert got == {
        "a/good.md": "current", "a/plot.png": "current", "a/beside.png": "current",
        "b/old.md": "stale", "b/err.png": "stale", "b/planned.md": "deliberate", "b/bare.md": "no fingerprint",
        "c.csv": "current", "t.csv": "current", "t.json": "current", "lone.json": "uncovered",  # a list
        "c/orphan.exr": "uncovered",  # no sidecar, no link, no report in c/ or above
        "m/index.json": "current", "m/a.mean.exr": "current"}


def test_stale_report_names_the_component(tmp_path):
    root = _tree(tmp_path)
    s = _states(root)["b/old.md"]
    assert s.detail == f"tile_points 4096 -> {fp.current()['tile_points']}"
    assert _states(root)["b/planned.md"].detail == "tile_points=4096"


def test_fingerprinted_json_still_reads_back(tmp_path):
    root = _tree(tmp_path)
    assert read_json(root / "t.json", {"a": 1})["fingerprint"] == "none"


def test_command_exit_status(tmp_path, capsys):
    root = tmp_path / "r"
    root.mkdir()
    (root / "ok.md").write_text(fp.stamp_markdown("# fine"))
    assert cli.main(["results", "--check", "--root", str(root)], prog="python -m eval") == 0
    (root / "bare.md").write_text("# none")
    assert cli.main(["results", "--check", "--root", str(root)], prog="python -m eval") == 1
    out = capsys.readouterr().out
    assert "no fingerprint: bare.md" in out and "1 current, 1 no fingerprint of 2 files" in out


#: Result files that the check reports as stale, and why; each goes once it is rerun. A file
#: outside this dict that is stale, unfingerprinted or uncovered fails the test, and so does an
#: entry that no longer matches a reported file.
KNOWN_STALE: dict[str, str] = {}


def _reported():
    root = results.RESULTS.resolve()
    return [(str(s.path.relative_to(root)), s) for s in results.check_tree()
            if s.state not in ("current", "deliberate")]


def test_committed_results_are_current():
    """Every committed result file records the defaults it was made with, and they are the code's
    (apart from `KNOWN_STALE`)."""
    reported = _reported()
    unknown = [f"{s.state}: {rel} ({s.detail})" for rel, s in reported if not rel.startswith(tuple(KNOWN_STALE))]
    assert not unknown, "\n".join(unknown)
    done = [key for key in KNOWN_STALE if not any(rel.startswith(key) for rel, _ in reported)]
    assert not done, f"current by the check, remove from KNOWN_STALE: {done}"


def test_bench_sampler_report_takes_its_stalest_section(tmp_path):
    """bench-sampler stamps each section it measures; the report's fingerprint is the stalest
    section's, and a section without one leaves the report without one."""
    from eval.bench import bench_sampler as B
    fresh = B.stamp_sections("# report\n\n## Cost (x)\n\nrow\n\n## Scalar variant (y)\n\nrow\n", "step")
    assert fresh.count(B.SECTION_STAMP) == 2
    assert _judge_md(tmp_path, B.stamp_file(fresh)) == "current"
    old = fp.fingerprint().replace(f"tile_points={fp.current()['tile_points']}", "tile_points=4096")
    merged = fresh.replace(B.SECTION_STAMP + fp.fingerprint(), B.SECTION_STAMP + old, 1)
    assert _judge_md(tmp_path, B.stamp_file(merged)) == "stale"
    dims = B.stamp_sections("# r\n\n## Cost of the dimensions (z)\n\nrow\n", "step")
    assert _judge_md(tmp_path, B.stamp_file(dims)) == "deliberate"
    bare = B.stamp_file(fresh + "\n## Bias (old)\n\nrow\n")
    assert fp.parse(bare) is None and _judge_md(tmp_path, bare) == "no fingerprint"


def _judge_md(tmp_path, text):
    (tmp_path / "r.md").write_text(text)
    return _states(tmp_path)["r.md"].state


def test_synthesis_sweep_report_is_stamped(tmp_path):
    """bench-synthesis's sweep (from cached cells, no synthesis) stamps its report and CSV, and
    links its figure: the check finds all three deliberate."""
    from types import SimpleNamespace
    from eval.bench import bench_synthesis as S
    rec = {"seconds": 1.0, "iterations": 10, "energy": 0.2, "nu_eff": 0.59, "nu_eff_error": 0.01,
           "omega": 0.02, "delta_min": 0.1}
    (tmp_path / "cells").mkdir()
    for label in ("paper defaults", "alpha=0.8"):
        name = label.replace(" ", "_") + "-n64-s1.json"
        (tmp_path / "cells" / name).write_text(json.dumps({"label": label, **rec}))
    S.sweep(SimpleNamespace(out=str(tmp_path), only=["paper defaults", "alpha=0.8"], n=64, seeds=1))
    states = {k: s.state for k, s in _states(tmp_path).items() if "/" not in k}
    assert states == {"synthesis_sweep.md": "deliberate", "synthesis_sweep.csv": "deliberate",
                      "synthesis_sweep.png": "deliberate"}
