"""``bluenoise`` inside ``dr.freeze``: frozen renders and gradient steps equal the unfrozen ones.

Every case runs in a child process (tests/mitsuba_subprocess.py), so that anything that aborts
the process (Dr.Jit terminates on host work it cannot record) fails the test, not the suite.
Tolerances: the unfrozen render of the same seed, to float rounding of the splats (the
Lanczos-filtered scenes accumulate with atomics, whose order varies from run to run).
"""
from __future__ import annotations

from pathlib import Path

import pytest

from mitsuba_subprocess import run

SCENES = Path(__file__).resolve().parent.parent / "scenes"
SCENE_NAMES = sorted(p.stem for p in SCENES.glob("*.xml"))
#: Scenes that Dr.Jit cannot freeze with any sampler: a bitmap texture on an area emitter reads
#: a variable that Mitsuba does not traverse (`test_bitmap_emitter_cannot_be_frozen_by_any_sampler`).
UNFREEZABLE = ["image_plane"]

FROZEN_SCENES = '''
import drjit as dr, os, tempfile
mi.file_resolver().prepend({scenes!r})
image = os.path.join(tempfile.mkdtemp(), "image.exr")
mi.Bitmap(np.random.default_rng(0).random((16, 16, 3)).astype(np.float32)).write(image)

@dr.freeze
def frozen(scene, seed, spp):
    return mi.render(scene, seed=seed, spp=spp)

result = {{}}
for name in {names!r}:
    kw = dict(res="8", spp="16")
    if name == "image_plane":
        kw["image"] = image
    scene = mi.load_string(scene_xml(name), **kw)
    for spp in {spps!r}:
        errs, changes = [], []
        prev = None
        for seed in (1, 2, 3):
            a = np.array(frozen(scene, mi.UInt32(seed), spp))
            b = np.array(mi.render(scene, seed=seed, spp=spp))
            errs.append(float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-6)))
            if prev is not None:
                changes.append(float(np.abs(a - prev).max()))
            prev = a
        result[name + "@" + str(spp)] = dict(err=max(errs), change=min(changes), shape=list(a.shape))
emit(result=result, recordings=frozen.n_recordings)
'''


def _check(result, spps):
    for key, r in result.items():
        assert r["shape"] == [8, 8, 3], (key, r)
        assert r["err"] < 1e-5, (key, r)  # frozen == unfrozen (relative to the image's peak)
        assert r["change"] > 1e-4, (key, r)  # and another seed gives another image


def test_frozen_render_equals_unfrozen_on_every_scene():
    """Every scene of scenes/ (8 x 8 film, loaded at 16 spp), rendered at its own spp, frozen."""
    names = [n for n in SCENE_NAMES if n not in UNFREEZABLE]
    assert len(names) >= 6
    out = run(FROZEN_SCENES.format(scenes=str(SCENES), names=names, spps=[16]))
    assert sorted(k.split("@")[0] for k in out["result"]) == names
    _check(out["result"], [16])


FREEZABLE = [n for n in SCENE_NAMES if n not in UNFREEZABLE]


@pytest.mark.parametrize("names", [FREEZABLE[0::2], FREEZABLE[1::2]])
def test_frozen_render_at_another_spp(names):
    """spp at render time smaller (4) and larger (64) than the scene's 16, as the tutorials do,
    on every scene that can be frozen."""
    out = run(FROZEN_SCENES.format(scenes=str(SCENES), names=names, spps=[4, 64]))
    assert len(out["result"]) == 2 * len(names)
    _check(out["result"], [4, 64])


def test_bitmap_emitter_cannot_be_frozen_by_any_sampler():
    """image_plane.xml (a bitmap texture on an area emitter) fails to record with the stock
    ``independent`` sampler as with ``bluenoise``: the same Dr.Jit error, raised, not an abort;
    unfrozen, ``bluenoise`` renders it."""
    out = run('''
    import drjit as dr, os, tempfile
    image = os.path.join(tempfile.mkdtemp(), "image.exr")
    mi.Bitmap(np.random.default_rng(0).random((16, 16, 3)).astype(np.float32)).write(image)
    msgs = {}
    for sampler in ("independent", "bluenoise"):
        xml = scene_xml("image_plane").replace('type="bluenoise"', 'type="%s"' % sampler)
        scene = mi.load_string(xml, res="8", spp="16", image=image)
        try:
            dr.freeze(lambda sc, seed: mi.render(sc, seed=seed, spp=16))(scene, mi.UInt32(1))
            msgs[sampler] = None
        except RuntimeError as exc:
            e = exc
            while e.__cause__ is not None:
                e = e.__cause__
            msgs[sampler] = str(e)
        msgs[sampler + "_mean"] = float(np.array(mi.render(scene, seed=1)).mean())
    emit(**msgs)
    ''')
    for sampler in ("independent", "bluenoise"):
        assert out[sampler] and "was created before recording was started" in out[sampler], out
        assert out[sampler + "_mean"] > 0
    assert out["bluenoise_mean"] == pytest.approx(out["independent_mean"], rel=0.05)


def test_frozen_function_follows_film_size_crop_and_spp():
    """One frozen function, then another spp, film size and crop window: each call re-records
    (or replays) and gives the unfrozen image of that configuration, never the old one."""
    out = run('''
    import drjit as dr
    scene = mi.load_string(scene_xml("cornell_small"), res="8", spp="16")

    @dr.freeze
    def frozen(scene, seed, spp):
        return mi.render(scene, seed=seed, spp=spp)

    params = mi.traverse(scene)
    rows = []
    def check(label, spp):
        for seed in (5, 6, 7):
            a = np.array(frozen(scene, mi.UInt32(seed), spp))
            b = np.array(mi.render(scene, seed=seed, spp=spp))
            rows.append(dict(label=label, shape=list(a.shape), ref_shape=list(b.shape),
                             err=float(np.abs(a - b).max()), recordings=frozen.n_recordings))
    check("start", 16)
    check("spp 4", 4)
    mi.render(scene, seed=1, spp=16)  # the sample count back at 16: a replay at 4 must still fit
    check("spp 4 again", 4)
    size_key = [k for k in params.keys() if k.endswith("film.size")][0]
    params[size_key] = [12, 8]
    params.update()
    check("film 12x8", 16)
    params[size_key.replace("film.size", "film.crop_offset")] = [2, 1]
    params[size_key.replace("film.size", "film.crop_size")] = [6, 4]
    params.update()
    check("crop 6x4 at (2, 1)", 16)
    emit(rows=rows)
    ''')
    rows = out["rows"]
    labels = ["start", "spp 4", "spp 4 again", "film 12x8", "crop 6x4 at (2, 1)"]
    assert [r["label"] for r in rows[::3]] == labels
    for r in rows:
        assert r["shape"] == r["ref_shape"] and r["err"] < 1e-5, r
    assert [r["shape"] for r in rows[::3]] == [[8, 8, 3], [8, 8, 3], [8, 8, 3], [8, 12, 3], [4, 6, 3]]
    # every configuration change records again (the count grows at each first call)
    firsts = [r["recordings"] for i, r in enumerate(rows[::3]) if labels[i] != "spp 4 again"]
    assert firsts == sorted(firsts) and len(set(firsts)) == 4, firsts


def test_spp_without_a_resident_table_is_refused_then_made_resident():
    """A sample count whose table is not on the device (256: its tile is shipped, its table
    is not): one clear error inside dr.freeze (uploading cannot be recorded), and after
    make_resident the frozen render is right."""
    out = run('''
    import drjit as dr
    scene = mi.load_string(scene_xml("cornell_small"), res="8", spp="16")

    @dr.freeze
    def frozen(scene, seed, spp):
        return mi.render(scene, seed=seed, spp=spp)

    try:
        frozen(scene, mi.UInt32(1), 256)
        message = None
    except Exception as exc:
        chain, e = [], exc
        while e is not None:
            chain.append(e)
            e = e.__cause__ or e.__context__
        ours = [x for x in chain if isinstance(x, bnsampler.mitsuba.SamplerError)]
        message = str(ours[0]) if ours else repr(chain)
    bnsampler.mitsuba.make_resident(scene, 256)
    a = np.array(frozen(scene, mi.UInt32(1), 256))
    b = np.array(mi.render(scene, seed=1, spp=256))
    emit(message=message, err=float(np.abs(a - b).max()))
    ''')
    msg = out["message"]
    assert msg and "\n" not in msg and "sample_count=256" in msg and "make_resident(scene, 256)" in msg, msg
    assert out["err"] < 1e-5


PRB_STEP = '''
import drjit as dr
d = mi.cornell_box()
d["integrator"] = {{"type": "prb", "max_depth": 3}}
d["sensor"]["film"]["width"] = d["sensor"]["film"]["height"] = 16
d["sensor"]["sampler"] = {{"type": "bluenoise", "sample_count": 16}}
scene = mi.load_dict(d)
params = mi.traverse(scene)
key = "red.reflectance.value"
ref = mi.render(scene, seed=100, spp=32)

def step(scene, params, ref, seed, spp):
    img = mi.render(scene, params, seed=seed, spp=spp)
    loss = dr.mean(dr.square(img - ref), axis=None)
    dr.backward(loss)
    return loss

frozen = dr.freeze(step)
rows = []
for spp in {spps!r}:
    for seed in (1, 2, 3):
        got = []
        for fn in (frozen, step):
            dr.enable_grad(params[key])
            params.update()
            loss = fn(scene, params, ref, mi.UInt32(seed), spp)
            got.append((float(loss.array[0]), np.array(dr.grad(params[key])).tolist()))
            dr.set_grad(params[key], 0)
            dr.disable_grad(params[key])
        rows.append(dict(spp=spp, seed=seed, frozen=got[0], plain=got[1]))
# a count with no resident table: refused inside the recording (raised, not an abort)
dr.enable_grad(params[key])
params.update()
try:
    frozen(scene, params, ref, mi.UInt32(1), 24)
    refused = None
except Exception as exc:
    e = exc
    while e is not None and not isinstance(e, bnsampler.mitsuba.SamplerError):
        e = e.__cause__ or e.__context__
    refused = str(e) if e is not None else repr(exc)
dr.set_grad(params[key], 0)
emit(rows=rows, refused=refused)
'''


def test_frozen_prb_gradient_step_equals_unfrozen():
    """prb: render with params, loss, dr.backward, frozen: the unfrozen loss and gradient, at the
    scene's spp (16) and at 4."""
    import numpy as np
    out = run(PRB_STEP.format(spps=[16, 4]))
    rows = out["rows"]
    assert out["refused"] and "make_resident(scene, 24)" in out["refused"], out["refused"]
    assert len(rows) == 6
    for r in rows:
        (lf, gf), (lp, gp) = r["frozen"], r["plain"]
        assert lf == pytest.approx(lp, rel=1e-5), r
        gf, gp = np.array(gf), np.array(gp)
        assert np.abs(gp).max() > 0  # a real gradient
        assert np.abs(gf - gp).max() <= 1e-4 * np.abs(gp).max() + 1e-9, r
    # seeds change the loss (the frozen step is not replaying one seed)
    assert len({round(r["frozen"][0], 9) for r in rows}) == len(rows)
