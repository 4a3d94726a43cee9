"""The CLI's progress line: frames done, rate, ETA; failures on their own line."""

from __future__ import annotations

import io

from crystal_studio.batch import BatchProgress, FrameFailure
from crystal_studio.batch.command import ProgressBar, format_eta


def test_format_eta():
    assert [format_eta(s) for s in (None, 0, 42.4, 61, 3723)] == [
        "--:--", "0:00", "0:42", "1:01", "1:02:03"]


def snapshot(rendered, total=10, skipped=0, failed=0, elapsed=4.0, last=None):
    eta = elapsed / rendered * (total - rendered - skipped - failed) if rendered else None
    return BatchProgress(total=total, rendered=rendered, skipped=skipped, failed=failed,
                         retried=failed, elapsed=elapsed, eta=eta, last=last)


def test_progress_lines_off_a_terminal_are_throttled_and_failures_shown():
    out = io.StringIO()
    bar = ProgressBar(stream=out, every=3600)
    bar(snapshot(0, skipped=2))
    bar(snapshot(4, skipped=2))  # within the interval: no line
    failure = FrameFailure(index=7, name="frame_0007.png", label="shininess=8",
                           error="ResourceError: x.obj: mesh not found", attempts=2)
    bar(snapshot(4, skipped=2, failed=1, last=failure))
    bar(snapshot(7, skipped=2, failed=1, elapsed=7.0))  # the last frame: always a line
    lines = out.getvalue().splitlines()
    assert lines[0] == ("[######------------------------] 2/10 frames, 2 skipped  - frames/s  "
                        "ETA --:--")
    assert lines[1] == ("crystal-studio: warning: frame frame_0007.png failed (2 attempts): "
                        "ResourceError: x.obj: mesh not found")
    assert lines[2] == ("[##############################] 10/10 frames, 2 skipped, 1 failed, "
                        "1 retried  1.00 frames/s  ETA 0:00")
    assert len(lines) == 3
    quiet = io.StringIO()
    ProgressBar(quiet=True, stream=quiet)(snapshot(3))
    assert quiet.getvalue() == ""
