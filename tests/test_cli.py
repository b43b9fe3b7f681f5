"""The `bnsampler` command: generate / stats / patterns, and its errors."""
import json
import subprocess
import sys


from bnsampler.cli import main
from bnsampler.pointset import load_points


def test_generate_and_stats_json(tmp_path, capsys):
    out = tmp_path / "j.npz"
    assert main(["generate", "jittered", "-n", "1024", "--seed", "2", "-o", str(out), "-q"]) == 0
    pts, meta = load_points(out)
    assert pts.shape == (1024, 2) and meta["pattern"] == "jittered" and meta["seed"] == 2
    capsys.readouterr()
    assert main(["stats", str(out), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    for key in ("n", "nu_eff", "omega", "delta_min", "delta_avg", "q6"):
        assert key in stats
    assert abs(stats["nu_eff"] - 0.24) < 0.05  # jittered grid, Table I


def test_generate_step_records_synthesis_metadata(tmp_path):
    out = tmp_path / "s.npz"
    assert main(["generate", "step", "-n", "256", "-o", str(out), "-q", "--max-iterations", "30"]) == 0
    _, meta = load_points(out)
    assert meta["target"]["kind"] == "step" and meta["iterations"] == 30
    assert meta["final_energy"] > 0 and meta["seconds"] > 0


def test_errors_are_clear_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "x.npz"
    assert main(["generate", "no-such", "-n", "16", "-o", str(out)]) == 2
    assert "valid patterns" in capsys.readouterr().err
    assert main(["generate", "random", "-n", "1", "-o", str(out)]) == 2
    assert "n must be" in capsys.readouterr().err
    assert main(["generate", "step", "-n", "256", "--nu0", "1.3", "-o", str(out), "-q"]) == 2
    assert "nu_max" in capsys.readouterr().err
    assert not out.exists()
    (tmp_path / "bad.txt").write_text("0.5 0.5\n")
    assert main(["stats", str(tmp_path / "bad.txt")]) == 2
    assert "n >= 2" in capsys.readouterr().err


def test_console_script_lists_patterns():
    res = subprocess.run([sys.executable, "-m", "bnsampler.cli", "patterns"], capture_output=True, text=True)
    assert res.returncode == 0
    for name in ("random", "jittered", "dart-throwing", "step", "single-peak", "fpo", "cvt", "rank-1"):
        assert f"{name}" in res.stdout


def test_closed_pipe_ends_quietly():
    # `bnsampler patterns | head`: the reader is gone before the output is flushed
    p = subprocess.Popen([sys.executable, "-m", "bnsampler.cli", "patterns"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    p.stdout.close()
    err = p.stderr.read().decode()
    assert p.wait() == 1
    assert "Traceback" not in err and "BrokenPipeError" not in err, err


def test_patterns_listing_imports_no_numba_scipy_or_mitsuba():
    # Start-up: the registry lists every pattern without numba (bnsampler.lazy), scipy,
    # Mitsuba or the optimizers
    code = ("import sys, io, contextlib\nfrom bnsampler.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()): main(['patterns'])\n"
            "print(sorted(m for m in sys.modules if m.startswith(('bnsampler.methods.heck2013', "
            "'bnsampler.methods.zhou2012', 'bnsampler.methods.annealing', "
            "'numba', 'scipy', 'mitsuba', 'drjit'))))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]", res.stdout


def test_generate_all_pairs_and_cut_off_flags(tmp_path):
    out = tmp_path / "c.npz"
    assert main(["generate", "step", "-n", "300", "-o", str(out), "-q", "--max-iterations", "5",
                 "--r-cut", "4", "--start", "jittered"]) == 0
    _, meta = load_points(out)
    assert meta["synthesis"]["r_cut"] == 4.0 and meta["synthesis"]["kernel"] == "cells"
    assert meta["synthesis"]["start"] == "jittered" and meta["n"] == 300
    assert main(["generate", "step", "-n", "300", "-o", str(out), "-q", "--max-iterations", "5",
                 "--all-pairs"]) == 0
    assert load_points(out)[1]["synthesis"]["kernel"] == "pairs"


def test_generate_finish_flags_reach_the_synthesis(tmp_path, capsys):
    """--finish and --finish-from take the run to its second stage; a bad value names the option."""
    out = tmp_path / "f.npz"
    assert main(["generate", "step", "-n", "600", "-o", str(out), "-q", "--r-cut", "4",
                 "--finish", "pairs", "--finish-from", "0.05"]) == 0
    syn = load_points(out)[1]["synthesis"]
    assert syn["finish"] == "pairs" and syn["finish_from"] == 0.05
    assert syn["route"] == "cells, then pairs" and len(syn["stages"]) == 2
    assert main(["generate", "step", "-n", "600", "-o", str(tmp_path / "g.npz"), "-q",
                 "--finish", "pairs", "--finish-from", "5"]) == 2
    assert "finish_from" in capsys.readouterr().err and not (tmp_path / "g.npz").exists()
