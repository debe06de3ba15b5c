"""engine/io/lock.py: two savers of one project take turns on its lock file."""

from __future__ import annotations

import threading
import time

import pytest
from falloff.engine import ProjectFileError
from falloff.engine.io.lock import file_lock


def test_a_second_holder_waits_and_then_gives_up_naming_the_lock(tmp_path):
    target = str(tmp_path / "p.falloff")
    with file_lock(target, 1.0):
        assert (tmp_path / ".p.falloff.lock").exists()
        got: list[BaseException | None] = []

        def other() -> None:  # flock is per open file, so another open in a thread contends
            try:
                with file_lock(target, 0.2):
                    got.append(None)
            except ProjectFileError as exc:
                got.append(exc)

        t = threading.Thread(target=other)
        t.start()
        t.join(10)
        assert len(got) == 1 and isinstance(got[0], ProjectFileError)
        assert ".p.falloff.lock" in str(got[0]) and "try again" in str(got[0])


def test_the_lock_passes_to_the_next_saver_once_released(tmp_path):
    target = str(tmp_path / "p.falloff")
    order: list[str] = []
    held = threading.Event()

    def first() -> None:
        with file_lock(target, 5.0):
            held.set()
            time.sleep(0.3)
            order.append("first done")

    t = threading.Thread(target=first)
    t.start()
    held.wait(5)
    with file_lock(target, 5.0):
        order.append("second in")
    t.join(5)
    assert order == ["first done", "second in"]


def test_a_folder_without_write_access_is_a_clear_error(tmp_path):
    with pytest.raises(ProjectFileError, match="lock file"), file_lock(str(tmp_path / "missing" / "p.falloff"), 0.1):
        pass
