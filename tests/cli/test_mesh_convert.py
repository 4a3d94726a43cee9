"""crystal-studio mesh convert and the tangent keys of mesh inspect."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from crystal_studio.cli import main
from crystal_studio.mesh import read_obj
from crystal_studio.mesh.meshjson import read_mesh_json
from crystal_studio.mesh.tangents import tangent_frames

DATA = Path(__file__).resolve().parents[1] / "data" / "mikktspace"
MIRRORED = DATA / "mirrored_plane.obj"


@pytest.mark.parametrize("mode", [None, "seed", "per_fragment", "mikktspace"])
def test_convert_writes_mesh_json_with_frames(tmp_path, capsys, mode):
    out = tmp_path / "plane.json"
    args = ["mesh", "convert", str(MIRRORED), str(out)] + (["--tangents", mode] if mode else [])
    assert main(args) == 0
    err = capsys.readouterr().err
    assert f"wrote {out}" in err and f"tangents {mode or 'mikktspace'}" in err
    mesh = read_mesh_json(out)
    expected = tangent_frames(read_obj(MIRRORED), mode or "mikktspace")
    assert mesh.has_tangents and mesh.vertex_count == expected.mesh.vertex_count
    assert mesh.tangents.tobytes() == expected.tangents.tobytes()
    np.testing.assert_array_equal(mesh.triangles, expected.mesh.triangles)


def test_convert_keeps_stored_frames_unless_a_mode_is_given(tmp_path, capsys):
    first, second, third = (tmp_path / f"{n}.json" for n in "abc")
    assert main(["mesh", "convert", str(MIRRORED), str(first), "--tangents", "seed"]) == 0
    assert main(["mesh", "convert", str(first), str(second)]) == 0
    assert "tangents file" in capsys.readouterr().err
    assert first.read_text() == second.read_text()
    assert main(["mesh", "convert", str(first), str(third), "--tangents", "mikktspace"]) == 0
    assert read_mesh_json(third).vertex_count > read_mesh_json(first).vertex_count


@pytest.mark.parametrize("args, message", [
    (["missing.obj", "out.json"], "missing.obj: no such file"),
    ([str(MIRRORED), "out.txt"], "unsupported output format '.txt'; expected .json"),
    ([str(MIRRORED), "nowhere/out.json"], "output folder does not exist"),
])
def test_convert_errors_are_one_line(tmp_path, capsys, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    assert main(["mesh", "convert", *args]) == 1
    err = capsys.readouterr().err
    assert err.startswith("crystal-studio: error: ") and message in err
    assert err.count("\n") == 1


def test_convert_reports_a_malformed_input(tmp_path, capsys):
    bad = tmp_path / "head.json"
    bad.write_text(json.dumps({"format": "crystal-studio-mesh", "version": 1,
                               "positions": [[0, 0, 0], [1, 0]], "triangles": []}))
    assert main(["mesh", "convert", str(bad), str(tmp_path / "o.json")]) == 1
    err = capsys.readouterr().err
    assert f"{bad}: positions[1]: expected 3 numbers, found 2" in err
    with pytest.raises(SystemExit) as e:  # usage errors exit 2
        main(["mesh", "convert", str(MIRRORED), "o.json", "--tangents", "x"])
    assert e.value.code == 2


def test_inspect_reports_tangent_statistics(capsys):
    assert main(["mesh", "inspect", str(MIRRORED), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["tangent_mode"] == "mikktspace"
    assert stats["handedness_flips"] == 64 and stats["mirrored_uv_islands"] == 1
    assert stats["uv_islands"] == 2 and stats["tangent_fallback_count"] == 0
    assert stats["max_abs_t_dot_n"] < 1e-6 and abs(stats["min_tangent_length"] - 1) < 1e-6
    assert stats["tangent_split_vertices"] == 9 and stats["triangle_count"] == 128
    assert main(["mesh", "inspect", str(MIRRORED), "--json", "--tangents", "seed"]) == 0
    assert json.loads(capsys.readouterr().out)["tangent_mode"] == "seed"
    assert main(["mesh", "inspect", str(MIRRORED)]) == 0
    text = capsys.readouterr().out
    assert "handedness flips" in text and "1 of 2" in text
