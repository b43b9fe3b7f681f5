"""The scaling benchmark's cells: reused only when both the route and the synthesis code match."""
import json
import subprocess

import pytest

from eval.bench import bench_scaling as bs


def _cell(tmp_path, **over):
    rec = {"n": 4096, "seconds": 1.0, "route_digest": bs.route_digest(4096), "code_digest": bs.code_digest()}
    rec.update(over)
    path = tmp_path / "cell.json"
    path.write_text(json.dumps(rec))
    return path


def test_code_digest_is_stable_and_covers_the_synthesis_sources():
    assert bs.code_digest() == bs.code_digest() and len(bs.code_digest()) == 10
    root = bs.Path(bs.synthesize.__code__.co_filename).resolve().parent
    files = {p.relative_to(root).as_posix() for pattern in bs.CODE for p in root.glob(pattern)}
    assert {"methods/heck2013.py", "methods/farfield.py", "kernels.py", "synthesis.py"} <= files


def test_a_matching_cell_is_reused_without_running(tmp_path, monkeypatch):
    monkeypatch.setattr(subprocess, "run", lambda *a, **k: pytest.fail("ran a child for a current cell"))
    assert bs.cached_child(_cell(tmp_path), 4096, {}, 0, 0, "default")["seconds"] == 1.0


@pytest.mark.parametrize("stale", ["route_digest", "code_digest"])
def test_a_cell_of_other_route_or_code_runs_again(tmp_path, monkeypatch, stale):
    fresh = {"n": 4096, "seconds": 2.0}
    calls = []

    def fake_run(cmd, **kw):
        calls.append(cmd)
        return subprocess.CompletedProcess(cmd, 0, stdout=json.dumps(fresh) + "\n")

    monkeypatch.setattr(subprocess, "run", fake_run)
    cell = _cell(tmp_path, **{stale: "0000000000"})
    rec = bs.cached_child(cell, 4096, {}, 0, 0, "default")
    assert len(calls) == 1 and rec["seconds"] == 2.0 and json.loads(cell.read_text())["label"] == "default"


def test_table_only_keeps_a_cell_of_other_code_with_a_warning_and_drops_other_routes(tmp_path, capsys):
    rec = bs.cached_child(_cell(tmp_path, code_digest="0000000000"), 4096, {}, 0, 0, "default", run=False)
    assert rec["seconds"] == 1.0 and "other synthesis code" in capsys.readouterr().err
    assert bs.cached_child(_cell(tmp_path, route_digest="x"), 4096, {}, 0, 0, "default", run=False) is None
    assert bs.cached_child(tmp_path / "missing.json", 4096, {}, 0, 0, "default", run=False) is None


def test_code_digest_ignores_comments_and_docstrings_but_not_code():
    src = 'def f(x):\n    """Doc."""\n    return x + 1  # add one\n'
    assert bs.code_text(src) == bs.code_text("def f(x):\n    return x + 1\n")
    assert bs.code_text(src) != bs.code_text("def f(x):\n    return x + 2\n")
    assert bs.code_text('"""Only a docstring."""\n') == bs.code_text("")


def test_code_cell_reuses_a_record_of_the_current_code_and_remakes_one_of_other_code(tmp_path):
    cell, calls = tmp_path / "c.json", []

    def make():
        calls.append(1)
        return {"x": len(calls)}

    assert bs.code_cell(cell, make) == {"x": 1, "code_digest": bs.code_digest()}
    assert bs.code_cell(cell, make)["x"] == 1 and len(calls) == 1       # reused
    cell.write_text(json.dumps({"x": 7, "code_digest": "other"}))
    assert bs.code_cell(cell, make)["x"] == 2 and len(calls) == 2       # other code: made again
