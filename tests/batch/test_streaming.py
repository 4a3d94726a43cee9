"""Batch memory stays flat in the frame count: a window of futures, frames streamed.

The loop keeps at most a window of frames submitted, drops each future as it is handled,
and waits through one ``as_completed`` (``distributed.wait(FIRST_COMPLETED)`` in a loop left
a waiter per pending future behind at every call: 5.9 GB after 152 frames of a 20 000-frame
turntable). The contact sheet and the GIF read the frames back one at a time, and the sheet
shrinks its thumbnails to stay an image.
"""

from __future__ import annotations

import asyncio
import time

import pytest
from PIL import Image

from crystal_studio.batch import BatchError, assemble, plan_batch, run_batch, runner
from crystal_studio.batch.assemble import check_outputs, sheet_layout

from .conftest import turntable_spec


async def _loop_tasks() -> int:
    return len(asyncio.all_tasks())


def test_only_a_window_of_frames_is_submitted_and_waiters_do_not_pile_up(
        tmp_path, client, monkeypatch):
    monkeypatch.setattr(runner, "MIN_WINDOW", 3)
    monkeypatch.setattr(runner, "WINDOW_PER_THREAD", 1)  # two worker threads: window 3
    futures, tasks = [], []

    def progress(p):
        futures.append(len(client.futures))
        tasks.append(client.sync(_loop_tasks))

    result = run_batch(turntable_spec(frames=30, samples=1), tmp_path, client=client,
                       progress=progress)
    assert result.ok and len(result.rendered) == 30
    assert max(futures) <= 3, futures  # never the whole batch at once
    # The client loop's tasks stay bounded by the window (not frames × polls).
    assert max(tasks) - min(tasks) < 40, tasks
    deadline = time.monotonic() + 10  # released from the client's loop, a moment later
    while client.futures and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not client.futures  # every future released


def test_the_contact_sheet_shrinks_to_stay_under_its_pixel_cap(tmp_path, monkeypatch):
    spec = turntable_spec(frames=9, contact_sheet={"thumbnail": 48})
    assert run_batch(spec, tmp_path, workers=1).ok
    with Image.open(tmp_path / "contact_sheet.png") as im:
        full = im.size
    assert full == sheet_layout(9, 3, (48, 48), True)[0]
    monkeypatch.setattr(assemble, "SHEET_MAX_PIXELS", 100 * 100)
    assemble.write_contact_sheet(tmp_path, plan_batch(spec), plan_batch(spec).spec.sheet())
    with Image.open(tmp_path / "contact_sheet.png") as im:
        assert im.size[0] * im.size[1] <= 100 * 100 and im.size[0] < full[0]


def test_outputs_may_sit_in_subfolders_of_the_output_folder(tmp_path):
    spec = turntable_spec(frames=2, video=["movies/t.gif"],
                          contact_sheet={"path": "sheets/all.png"})
    result = run_batch(spec, tmp_path, workers=1)
    assert result.ok
    assert sorted(p.relative_to(tmp_path).as_posix() for p in result.outputs) == [
        "movies/t.gif", "sheets/all.png"]
    (tmp_path / "blocked").write_text("a file")
    from crystal_studio.batch import load_spec

    bad = load_spec(turntable_spec(frames=2, video=["blocked/t.gif"]))
    with pytest.raises(BatchError, match="is a file; expected a folder"):
        check_outputs(bad, tmp_path)


def test_a_gif_too_big_for_the_memory_budget_is_refused_before_rendering(
        tmp_path, monkeypatch):
    monkeypatch.setenv("CRYSTAL_STUDIO_MEMORY_BUDGET", "1M")
    spec = {**turntable_spec(frames=400, video=["t.gif"]), "width": 64, "height": 64}
    with pytest.raises(BatchError, match=r"video\[0\]: a GIF of 400 frames of 64×64"):
        run_batch(spec, tmp_path)
    assert not list(tmp_path.iterdir())
