"""eval.experiments.tile_precision: the precision switch is scoped to its block, the restamp exact."""
import os

import pytest

from bnsampler.methods import common
from eval.experiments import tile_precision


@pytest.mark.parametrize("dtype", tile_precision.DTYPES)
def test_precision_block_sets_and_restores(tmp_path, monkeypatch, dtype):
    monkeypatch.setenv("BNSAMPLER_CACHE", "/elsewhere")
    before = {k: p["far_dtype"] for k, p in common.PROFILES.items()}
    with tile_precision._precision(dtype, tmp_path):
        assert {p["far_dtype"] for p in common.PROFILES.values()} == {dtype} == {common.DEFAULTS["far_dtype"]}
        assert os.environ["BNSAMPLER_CACHE"] == str(tmp_path)
    assert {k: p["far_dtype"] for k, p in common.PROFILES.items()} == before
    assert os.environ["BNSAMPLER_CACHE"] == "/elsewhere"


def test_precision_block_restores_on_error(tmp_path):
    before = common.PROFILES["fast"]["far_dtype"]
    with pytest.raises(RuntimeError):
        with tile_precision._precision("float64", tmp_path):
            raise RuntimeError("inside")
    assert common.PROFILES["fast"]["far_dtype"] == before


def test_restamp_replaces_the_fingerprint_and_refuses_a_file_without_it(tmp_path):
    for name in ("tiles.md", "tiles.csv", "run.json"):
        (tmp_path / name).write_text(f"{name}: fingerprint: a=1 synthesis@65536=abc\n")
    tile_precision.restamp(tmp_path, "a=1 synthesis@65536=abc", "a=1 synthesis@65536=far_dtype=float64")
    assert (tmp_path / "tiles.csv").read_text() == "tiles.csv: fingerprint: a=1 synthesis@65536=far_dtype=float64\n"
    with pytest.raises(RuntimeError, match="does not carry"):
        tile_precision.restamp(tmp_path, "a=1 synthesis@65536=abc", "x")
