"""A first run on a cold numba cache says it is compiling (one line on stderr, also when no
terminal is attached); a run on the warm cache does not."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from octarm_gym.apps.cli import COMPILE_NOTICE

DEMO = [sys.executable, "-m", "octarm_gym.apps.cli", "demo", "--seconds", "0.2"]


@pytest.mark.slow
def test_a_cold_cache_prints_the_compile_line_with_stdout_piped(tmp_path):
    """An empty ``NUMBA_CACHE_DIR``: the line comes as compilation starts (the process is
    stopped there; compiling everything takes a minute)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path), "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(DEMO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    try:
        seen = []
        for line in proc.stderr:  # EOF if the process ends without the line
            seen.append(line.rstrip("\n"))
            if COMPILE_NOTICE in line:
                break
    finally:
        proc.kill()
        proc.communicate(timeout=60)
    assert seen and seen[-1] == COMPILE_NOTICE, seen


@pytest.mark.slow
def test_a_warm_cache_prints_no_compile_line():
    env = {**os.environ, "MPLBACKEND": "Agg"}
    first = subprocess.run(DEMO, capture_output=True, text=True, env=env, timeout=900)
    assert first.returncode == 0, first.stderr  # compiles into the cache if it was cold
    warm = subprocess.run(DEMO, capture_output=True, text=True, env=env, timeout=900)
    assert warm.returncode == 0, warm.stderr
    assert COMPILE_NOTICE not in warm.stderr
    assert "X [m]" in warm.stdout


def test_a_user_error_stays_one_line():
    """The notice comes with compilation, not with every command: a bad option is one line."""
    proc = subprocess.run([sys.executable, "-m", "octarm_gym.apps.cli", "demo", "--seconds", "-1"],
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "NUMBA_CACHE_DIR": "/nonexistent-octarm-cache"})
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [proc.stderr.strip()]
    assert proc.stderr.startswith("octarm: error:")


def _wait_for_line(capsys, timeout: float = 60.0) -> str:
    """The first stderr line printed by the progress heartbeat (``timeout`` is a hang guard)."""
    import time

    seen = ""
    end = time.monotonic() + timeout
    while time.monotonic() < end and "\n" not in seen:
        time.sleep(0.01)
        seen += capsys.readouterr().err
    return seen.splitlines()[0] if seen else ""


@pytest.mark.parametrize("terminal", [False, None])
def test_progress_lines_when_the_bar_is_off_or_not_on_a_terminal(capsys, terminal):
    """``--no-progress`` (enabled=False) or output to a pipe/file: a plain line every few
    seconds, so a long first episode (compiling) is not silence."""
    import io

    from rich.console import Console

    from octarm_gym.apps.progress import progress_bar

    if terminal is None:  # the bar is on, but its console is a file
        bar = progress_bar(True, Console(file=io.StringIO()), every=0.01)
    else:
        bar = progress_bar(False, every=0.01)
    with bar:
        task = bar.add_task("episodes", total=7)
        bar.advance(task, 2)
        line = _wait_for_line(capsys)
    assert line.startswith("episodes: 2/7, ") and line.endswith(" s"), line


def test_a_terminal_gets_the_live_bar_and_no_lines(capsys):
    import io
    import time

    from rich.console import Console

    from octarm_gym.apps.progress import progress_bar

    out = io.StringIO()
    with progress_bar(True, Console(file=out, force_terminal=True), every=0.01) as bar:
        bar.add_task("episodes", total=3)
        time.sleep(0.1)
    assert capsys.readouterr().err == ""
    assert "episodes" in out.getvalue()
