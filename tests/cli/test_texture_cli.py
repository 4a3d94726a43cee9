"""``crystal-studio texture voronoi``: writes the PNG, options from the model, bad values."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from crystal_studio.cli import VORONOI_OPTIONS, build_parser, main
from crystal_studio.scene import field_info
from crystal_studio.textures import VoronoiMap, bake_voronoi_map, encode_normal_map


def test_writes_a_png_of_the_requested_size_with_the_options(tmp_path, capsys):
    out = tmp_path / "v.png"
    args = [
        "texture",
        "voronoi",
        str(out),
        "--cells",
        "6",
        "--jitter",
        "0.8",
        "--seed",
        "3",
        "--tilt",
        "30",
        "--distribution",
        "cone",
        "--edge-width",
        "0.1",
        "--edge-softness",
        "2",
        "--warp",
        "0.25",
        "--warp-frequency",
        "2",
        "--size",
        "40",
    ]
    assert main(args) == 0
    with Image.open(out) as im:
        assert im.size == (40, 40) and im.mode == "RGB"
        px = np.asarray(im)
    want = VoronoiMap(
        cells=6,
        jitter=0.8,
        seed=3,
        tilt_deg=30,
        tilt_distribution="cone",
        edge_width=0.1,
        edge_softness=2,
        warp=0.25,
        warp_frequency=2,
        resolution=40,
    )
    np.testing.assert_array_equal(px, encode_normal_map(bake_voronoi_map(want)))
    assert "wrote" in capsys.readouterr().err


def test_flat_options_give_the_flat_map(tmp_path, capsys):
    out = tmp_path / "flat.png"
    argv = [
        "texture",
        "voronoi",
        str(out),
        "--tilt",
        "0",
        "--edge-width",
        "0",
        "--size",
        "16",
        "--quiet",
    ]
    assert main(argv) == 0
    assert np.all(np.asarray(Image.open(out)) == np.uint8([128, 128, 255]))
    assert capsys.readouterr().err == ""


def test_every_model_field_is_an_option():
    sub = build_parser()._subparsers._group_actions[0].choices["texture"]
    voronoi = sub._subparsers._group_actions[0].choices["voronoi"]
    dests = {a.dest for a in voronoi._actions}
    assert {f["name"] for f in field_info(VoronoiMap)} <= dests
    strings = {s for a in voronoi._actions for s in a.option_strings}
    assert set(VORONOI_OPTIONS.values()) <= strings and "--edge-width" in strings


@pytest.mark.parametrize(
    "option, value, expected",
    [
        ("--cells", "0", "an integer 1…512"),
        ("--cells", "abc", "an integer 1…512"),
        ("--cells", "2.5", "an integer 1…512"),
        ("--jitter", "1.5", "a number 0…1"),
        ("--tilt", "75", "a number 0…60"),
        ("--distribution", "gauss", "one of uniform, cone, fixed"),
        ("--edge-width", "-0.1", "a number 0…0.5"),
        ("--edge-softness", "0", "a number 0.1…8"),
        ("--warp", "nan", "a number 0…1"),
        ("--warp-frequency", "0", "an integer 1…64"),
        ("--size", "8", "an integer 16…4096"),
        ("--seed", "-3", "an integer 0…4294967295"),
    ],
)
def test_bad_values_give_one_line_naming_option_and_range(
    tmp_path, capsys, option, value, expected
):
    out = tmp_path / "bad.png"
    assert main(["texture", "voronoi", str(out), option, value]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("crystal-studio: error: ")
    assert f"{option}: expected {expected}, found '{value}'" in err
    assert not out.exists()


def test_bad_output_paths_exit_1(tmp_path, capsys):
    assert main(["texture", "voronoi", str(tmp_path / "v.jpg"), "--size", "16"]) == 1
    assert ".jpg" in capsys.readouterr().err
    assert main(["texture", "voronoi", str(tmp_path / "no" / "v.png"), "--size", "16"]) == 1
    assert "does not exist" in capsys.readouterr().err


def test_missing_output_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as e:
        main(["texture", "voronoi"])
    assert e.value.code == 2


def test_texture_noise_writes_the_tileable_texture(tmp_path, monkeypatch, capsys):
    from crystal_studio.textures import NoiseTexture, save_noise_texture

    monkeypatch.setenv("CRYSTAL_STUDIO_TEXTURE_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "n.png"
    args = ["texture", "noise", str(out), "--frequency", "4", "--octaves", "3", "--seed", "2",
            "--kind", "turbulence", "--contrast", "2", "--size", "48"]
    assert main(args) == 0
    assert "wrote" in capsys.readouterr().err
    want = save_noise_texture(tmp_path / "want.png", NoiseTexture(
        frequency=4, octaves=3, seed=2, kind="turbulence", contrast=2, resolution=48))
    with Image.open(out) as a, Image.open(want) as b:
        assert a.size == (48, 48)
        assert np.array_equal(np.asarray(a), np.asarray(b))


def test_texture_noise_bad_value_is_one_line(tmp_path, capsys):
    assert main(["texture", "noise", str(tmp_path / "n.png"), "--lacunarity", "2.5"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--lacunarity: expected an integer 1…4" in err
    assert main(["texture", "noise", str(tmp_path / "n.jpg")]) == 1
    assert "unsupported output format" in capsys.readouterr().err
