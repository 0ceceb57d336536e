"""agents.progress and agents.threads: progress lines for logs, torch's thread count."""

from __future__ import annotations

import io

import pytest

from agents.progress import ProgressLines, format_duration, progress_mode
from agents.threads import set_torch_threads


def test_durations_read_as_a_person_writes_them():
    assert format_duration(0.4) == "0 s"
    assert format_duration(59) == "59 s"
    assert format_duration(185) == "3 min 5 s"
    assert format_duration(2 * 3600 + 7 * 60 + 30) == "2 h 7 min"


def test_a_line_is_printed_only_when_due(monkeypatch):
    clock = iter([100.0, 101.0, 105.0, 131.0])  # start, then three updates
    monkeypatch.setattr("agents.progress.time.monotonic", lambda: next(clock))
    out = io.StringIO()
    lines = ProgressLines(total=1000, start=100, every_s=30, stream=out)
    lines.update(200, last_eval=None)  # 1 s in: not due
    lines.update(300, last_eval=None)  # 5 s in: not due
    lines.update(400, last_eval=12.345)  # 31 s in: due; 300 steps in 31 s, 600 left: 62 s
    printed = out.getvalue().splitlines()
    assert printed == [
        "progress: 400/1000 steps (40 %), 10 steps/s, last evaluation 12.3, about 1 min 2 s left"
    ]


def test_progress_is_a_bar_on_a_terminal_and_lines_elsewhere():
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    assert progress_mode(True, Terminal()) == "bar"
    assert progress_mode(True, io.StringIO()) == "lines"
    assert progress_mode(False, Terminal()) == "off"


def test_torch_threads_are_set_and_zero_keeps_the_default(monkeypatch):
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    monkeypatch.setenv("OMP_NUM_THREADS", "7")
    try:
        set_torch_threads(0)
        assert torch.get_num_threads() == before
        set_torch_threads(1)
        assert torch.get_num_threads() == 1
        import os

        assert os.environ["OMP_NUM_THREADS"] == "1"  # inherited by subprocess env workers
        with pytest.raises(ValueError, match="torch threads must be >= 0"):
            set_torch_threads(-2)
    finally:
        torch.set_num_threads(before)
