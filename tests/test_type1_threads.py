"""eval.experiments.type1_threads: its tables, the one-thread transform reproducible, bad input refused."""
import re

import pytest

from eval.experiments import type1_threads


def test_tables_and_the_one_thread_transform_is_reproducible(tmp_path):
    type1_threads.main(["--sizes", "4096", "--repeats", "3", "--out", str(tmp_path)])
    text = (tmp_path / "type1_threads.md").read_text()
    rows = dict(re.findall(r"^\| 4096 \| ([^|]+?) \| [0-9.]+ \| (\d+ of 3) \|$", text, re.M))
    assert set(rows) == {label for label, _, _ in type1_threads.CONFIGS}
    assert rows["1 thread"] == "0 of 3"      # the library's setting: the same bits every execution
    parts = re.search(r"^\| 4096 \| (\d+) \| ([0-9.]+) \| ([0-9.]+) \| ([0-9.]+) \| (-?[0-9.]+) \|", text, re.M)
    assert parts, text
    one, fft1, spread = float(parts[2]), float(parts[3]), float(parts[5])
    assert spread == pytest.approx(one - fft1, abs=2e-4)   # the parts add up to the one-thread time
    assert text.rstrip().endswith("fingerprint: none")


@pytest.mark.parametrize("argv, name", [(["--repeats", "1"], "--repeats"), (["--sizes", "8"], "--sizes")])
def test_bad_input_names_the_parameter(argv, name, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        type1_threads.main(argv + ["--out", str(tmp_path)])
    assert exc.value.code == 2 and name in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
