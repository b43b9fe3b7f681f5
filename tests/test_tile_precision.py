"""eval.experiments.tile_precision: the precision switch is scoped to its block."""
import os

import pytest

from bnsampler.methods import common
from eval.experiments import tile_precision
from eval.samplers import tile_size


@pytest.mark.parametrize("dtype", tile_precision.DTYPES)
def test_precision_block_sets_and_restores(tmp_path, monkeypatch, dtype):
    monkeypatch.setenv("BNSAMPLER_CACHE", "/elsewhere")
    before = {k: p["far_dtype"] for k, p in common.PROFILES.items()}
    with tile_precision._precision(dtype, tmp_path):
        assert {p["far_dtype"] for p in common.PROFILES.values()} == {dtype}
        assert os.environ["BNSAMPLER_CACHE"] == str(tmp_path)
        marked = tile_size.stamp([65536], ["step"])["deliberate"].get("synthesis")
        assert marked == (None if dtype == before["fast"] else f"far_dtype={dtype}")
    assert {k: p["far_dtype"] for k, p in common.PROFILES.items()} == before
    assert os.environ["BNSAMPLER_CACHE"] == "/elsewhere"
    assert "synthesis" not in tile_size.stamp([65536], ["step"])["deliberate"]


def test_precision_block_restores_on_error(tmp_path):
    before = common.PROFILES["fast"]["far_dtype"]
    with pytest.raises(RuntimeError):
        with tile_precision._precision("float64", tmp_path):
            raise RuntimeError("inside")
    assert common.PROFILES["fast"]["far_dtype"] == before
