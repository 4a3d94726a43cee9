"""Progressive rendering: pass order, AA, background under AA, determinism, cancel."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import renderer
from renderer import config as C
from renderer import layout as L
from renderer.aa import filter_weight, sample_offsets
from renderer.background import background_image
from renderer.inputs import Camera, Textures, background_row, light_row

from .conftest import make_inputs, uv_sphere


@pytest.fixture(scope="module")
def scene():
    p, n, uv, t = uv_sphere(64, 32)
    return make_inputs(
        p,
        n,
        uv,
        t,
        background=background_row(L.BG_MODE_GRADIENT, top=(0.0, 0.2, 0.8), bottom=(0.8, 0.2, 0.0)),
        lights=[
            light_row(L.LIGHT_DIRECTIONAL, vector=(-1, -1, -1)),
            light_row(L.LIGHT_AMBIENT, intensity=0.1),
        ],
    )


def test_pass_order_preview_full_then_aa(scene):
    frames = list(renderer.render_progressive(scene, 96, 64, 6, wave_seconds=0.0))
    names = [f.pass_name for f in frames]
    assert names[0] == "preview" and names[1] == "full" and set(names[2:]) == {"aa"}
    assert [f.samples for f in frames[1:]] == list(range(1, 7))
    assert frames[-1].final and not any(f.final for f in frames[:-1])
    for f in frames:
        assert f.rgb.shape == (64, 96, 3) and f.rgb.dtype == np.float32
    assert set(frames[-1].aovs) == {"depth", "normal", "shadow", "object_id"}
    assert frames[-1].aovs["object_id"].dtype == np.int32


def test_bit_identical_for_same_seed_whatever_the_waves(scene):
    a = renderer.render(scene, 80, 60, 9)
    frames = list(renderer.render_progressive(scene, 80, 60, 9, wave_seconds=0.0))
    b = frames[-1]
    assert a.rgb.tobytes() == b.rgb.tobytes() and a.alpha.tobytes() == b.alpha.tobytes()
    c = renderer.render(scene, 80, 60, 9)
    assert a.rgb.tobytes() == c.rgb.tobytes()


def test_seed_changes_the_pattern(scene):
    from dataclasses import replace

    a = renderer.render(scene, 80, 60, 4)
    b = renderer.render(replace(scene, seed=7), 80, 60, 4)
    assert a.rgb.tobytes() != b.rgb.tobytes()
    assert not np.array_equal(sample_offsets(8, 8, 1, 0), sample_offsets(8, 8, 1, 7))


def test_sample_offsets_are_in_the_pixel_and_stratified():
    offs = np.stack([sample_offsets(16, 16, s) for s in range(1, 65)])
    assert offs.min() >= -0.5 and offs.max() < 0.5
    # Snapped to 1/256 pixel.
    assert np.all(np.round(offs * 256) == offs * 256)
    # Per pixel, 64 Halton samples land in every cell of a 4×4 grid.
    cells = np.floor((offs[:, 3, 5] + 0.5) * 4).astype(int)
    assert len({(a, b) for a, b in cells}) == 16


def test_sample_offsets_are_cached_per_size_sample_and_seed():
    from renderer import aa

    a = sample_offsets(40, 30, 2, 5)
    assert sample_offsets(40, 30, 2, 5) is a  # the studio's next render reuses it
    assert sample_offsets(40, 30, 2, 6) is not a
    assert sample_offsets(30, 40, 2, 5).shape == (40, 30, 2)
    kept = a.copy()
    aa._offset_cache.clear()
    assert np.array_equal(sample_offsets(40, 30, 2, 5), kept)  # recomputed: the same
    # Bounded: a frame too big for a quarter of the budget is not kept.
    side = int((aa.OFFSET_CACHE_BYTES // 4 / 8) ** 0.5) + 8
    big = sample_offsets(side, side, 1, 0)
    assert sample_offsets(side, side, 1, 0) is not big


def test_filters_weights():
    assert (
        filter_weight(C.FILTER_BOX, 0.49, -0.5) == 1.0 and filter_weight(C.FILTER_BOX, 0.5, 0) == 0
    )
    assert filter_weight(C.FILTER_TENT, 0.5, 0.0) == pytest.approx(0.5)
    assert filter_weight(C.FILTER_TENT, 1.0, 0.0) == 0.0
    g0, g1 = filter_weight(C.FILTER_GAUSSIAN, 0, 0), filter_weight(C.FILTER_GAUSSIAN, 1.0, 0)
    assert g0 > g1 > 0 and filter_weight(C.FILTER_GAUSSIAN, 1.5, 0) == 0.0


@pytest.mark.parametrize("filt", [C.FILTER_BOX, C.FILTER_TENT, C.FILTER_GAUSSIAN])
def test_aa_edge_coverage_is_fractional(filt):
    # A half-plane whose edge runs down the middle of pixel column 8 (ortho, exact).
    cam = Camera(
        position=(0, 0, 5), target=(0, 0, 0), up=(0, 1, 0), orthographic=True, ortho_height=2.0
    )
    x_edge = (8.5 / 16) * 2 - 1
    pos = np.array([[x_edge, -3, 0], [3, -3, 0], [3, 3, 0], [x_edge, 3, 0]], np.float32)
    inputs = make_inputs(
        pos,
        np.tile([[0, 0, 1]], (4, 1)),
        np.zeros((4, 2)),
        np.array([[0, 1, 2], [0, 2, 3]]),
        camera=cam,
        aa_filter=filt,
    )
    frame = renderer.render(inputs, 16, 16, 64)
    col = frame.alpha[4:12, 8]
    assert np.all(np.abs(col - 0.5) < 0.08)
    assert np.all(frame.alpha[:, 10:] == 1.0) and np.all(frame.alpha[:, :6] == 0.0)


def test_background_gradient_is_composited_under_aa(scene):
    frame = renderer.render(scene, 64, 64, 16)
    bg = background_image(scene.background, scene.textures, 64, 64)
    empty = frame.alpha == 0
    assert empty.sum() > 1000
    # Fully background pixels equal the gradient (up to the jittered positions).
    np.testing.assert_allclose(frame.rgb[empty], bg[empty], atol=0.8 / 64 + 1e-4)
    # Edge pixels blend: never darker than both the object and the background.
    edge = (frame.alpha > 0.2) & (frame.alpha < 0.8)
    assert edge.sum() > 20
    assert np.all(frame.rgb[edge].sum(-1) > 0.05)


def test_background_image_fit_modes():
    img = np.zeros((2, 4, 3), np.float32)
    img[:, :2] = (1, 0, 0)
    img[:, 2:] = (0, 0, 1)
    tex = Textures.pack([img])
    for fit, left in [(L.FIT_STRETCH, (1, 0, 0)), (L.FIT_FILL, (1, 0, 0)), (L.FIT_FIT, (1, 0, 0))]:
        bg = background_row(L.BG_MODE_IMAGE, color=(0, 1, 0), tex_index=0, fit=fit)
        out = background_image(bg, tex, 40, 40)
        np.testing.assert_allclose(out[20, 2], left if fit != L.FIT_FIT else left, atol=1e-6)
        if fit == L.FIT_FIT:  # letterboxed: the 2:1 image fills rows 10 … 29
            np.testing.assert_allclose(out[2, 20], (0, 1, 0))
            np.testing.assert_allclose(out[20, 38], (0, 0, 1), atol=1e-6)
        if fit == L.FIT_FILL:  # cropped: the middle column is the red/blue border
            np.testing.assert_allclose(out[2, 2], (1, 0, 0), atol=1e-6)
    bg = background_row(L.BG_MODE_IMAGE, tex_index=0, fit=L.FIT_TILE)
    out = background_image(bg, tex, 16, 4)
    np.testing.assert_allclose(out[1, 0], (1, 0, 0))
    np.testing.assert_allclose(out[1, 4], (1, 0, 0))
    np.testing.assert_allclose(out[1, 7], (0, 0, 1))


def test_cancel_before_start_yields_nothing(scene):
    tok = renderer.CancelToken()
    tok.cancel()
    assert list(renderer.render_progressive(scene, 64, 64, 4, cancel=tok)) == []
    assert renderer.render(scene, 64, 64, 4, cancel=tok) is None


def test_cancel_from_another_thread_stops_quickly(scene):
    tok = renderer.CancelToken()
    seen = []

    def consume():
        for f in renderer.render_progressive(scene, 400, 400, 256, cancel=tok):
            seen.append(f.pass_name)

    th = threading.Thread(target=consume)
    th.start()
    time.sleep(0.3)
    t0 = time.perf_counter()
    tok.cancel()
    th.join(5)
    assert not th.is_alive()
    assert time.perf_counter() - t0 < 0.5
    assert "full" in seen and len(seen) < 256


def test_two_renders_in_parallel_threads_agree(scene):
    out = {}

    def run(k):
        out[k] = renderer.render(scene, 120, 90, 4).rgb

    ths = [threading.Thread(target=run, args=(k,)) for k in range(3)]
    for th in ths:
        th.start()
    for th in ths:
        th.join()
    assert out[0].tobytes() == out[1].tobytes() == out[2].tobytes()


def test_thread_limit_caps_only_the_calling_thread_and_keeps_the_bits(scene):
    from renderer import threads as T

    seen = {}

    def kernel_threads(counter, tag):  # a stand-in kernel: record which threads ran
        seen.setdefault(tag, set()).add(threading.get_ident())

    full = renderer.render(scene, 120, 90, 4).rgb
    other = {}
    with T.limit(1):
        assert T.current_threads() == 1
        T.parallel_items(kernel_threads, 64, "limited")
        # Another thread keeps the process's count while this one is limited.
        th = threading.Thread(target=lambda: other.update(n=T.current_threads()))
        th.start()
        th.join()
        one = renderer.render(scene, 120, 90, 4).rgb
        with T.limit(3):
            assert T.current_threads() == min(3, T.N_THREADS)
        assert T.current_threads() == 1
    assert T.current_threads() == T.N_THREADS and other["n"] == T.N_THREADS
    assert seen["limited"] == {threading.get_ident()}
    T.parallel_items(kernel_threads, 64, "free")
    assert len(seen["free"]) == T.N_THREADS  # the calling thread and the pool's
    assert one.tobytes() == full.tobytes()  # the thread count never changes a pixel


def test_flag_set_before_event_still_counts_as_cancelled(scene):
    # The state a kernel can observe mid-cancel: the flag is set, the event not yet.
    tok = renderer.CancelToken()
    tok.flag[0] = 1
    assert tok.cancelled
    assert renderer.render(scene, 64, 64, 1, cancel=tok) is None


@pytest.mark.parametrize("bad", [dict(samples=0), dict(width=0), dict(wave_seconds=float("nan"))])
def test_bad_arguments_are_rejected(scene, bad):
    args = dict(width=8, height=8, samples=1) | bad
    wave = args.pop("wave_seconds", 0.1)
    with pytest.raises(ValueError):
        list(renderer.render_progressive(scene, wave_seconds=wave, **args))


def test_tent_splatting_equals_the_gather_of_the_filter():
    # The tent accumulates by splatting each sample onto 2×2 pixels; the general gather
    # over 3×3 neighbours with filter_weight is the reference.
    from renderer.aa import Accumulator, _accumulate
    from renderer.frame import cancel_flag
    from renderer.threads import parallel_items

    rng = np.random.default_rng(7)
    h, w = 17, 23
    color = rng.random((h, w, 3), np.float32)
    sid = np.where(rng.random((h, w)) < 0.6, 1, -1).astype(np.int32)
    jitter = (rng.integers(-128, 128, (h, w, 2)) / 256).astype(np.float32)
    jitter[0, 0] = 0.0  # exactly on the centre: only the own pixel
    acc = Accumulator(h, w, C.FILTER_TENT)
    acc.add(color, sid, jitter)
    ref = Accumulator(h, w, C.FILTER_TENT)
    parallel_items(
        _accumulate, h, color, sid, jitter, True, C.FILTER_TENT, ref.sums, cancel_flag(None)
    )
    # float32 sums in different orders: equal to a few units in the last place.
    np.testing.assert_allclose(acc.rgb, ref.rgb, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(acc.alpha, ref.alpha, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(acc.weight, ref.weight, rtol=1e-6, atol=1e-7)
    assert ref.weight.min() > 0.2  # every pixel got its neighbours' weights


def test_preview_upsampling_is_nearest_neighbour():
    # Against NumPy's fancy indexing: each output pixel takes source (⌊y h/H⌋, ⌊x w/W⌋),
    # for three-channel and single-channel images and sizes that are not multiples.
    from renderer.aa import upsample_nearest

    rng = np.random.default_rng(5)
    for shape, (hh, ww) in (((7, 5, 3), (30, 17)), ((4, 9), (13, 40)), ((3, 3, 3), (3, 3))):
        src = rng.random(shape, np.float32)
        out = upsample_nearest(src, hh, ww)
        iy = np.arange(hh) * shape[0] // hh
        ix = np.arange(ww) * shape[1] // ww
        assert out.shape == (hh, ww) + shape[2:]
        np.testing.assert_array_equal(out, src[iy][:, ix])
