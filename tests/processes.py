"""Code run apart from the test process, and calls that must not block.

- :func:`python_env`: the environment a fresh interpreter needs to import this checkout.
- :func:`run_python`: run code in a fresh interpreter, return the finished process.
- :func:`child`: run code in a fresh interpreter that reports a dict, with what it allocated.
- :func:`deadline`: fail with ``TimeoutError`` instead of hanging on a blocked ``open()`` or read.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# Defined before the child's code: the memory probes it may call.
_HEAD = """\
import json as _json
def _status_mb(field):
    for line in open('/proc/self/status'):
        if line.startswith(field + ':'):
            return int(line.split()[1]) / 1024
def _reset_peak():
    global _base_mb
    with open('/proc/self/clear_refs', 'w') as fh:
        fh.write('5')
    _base_mb = _status_mb('VmRSS')
_base_mb = 0.0
"""

# Run after it: the child's findings (``_out``) and its memory, as the last line of stdout.
_TAIL = """
_out['peak_mb'] = _status_mb('VmHWM')
_out['base_mb'] = _base_mb
_out['grew_mb'] = _out['peak_mb'] - _base_mb
print(_json.dumps(_out))
"""


def python_env() -> dict[str, str]:
    """``os.environ`` with this checkout first on ``PYTHONPATH`` (``falloff`` and ``tests`` import)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
    return env


def run_python(code: str, *args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    """Run ``code`` (dedented) as ``python -c code args...``; stdout and stderr are captured as text."""
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=python_env(),
    )


def child(code: str, *args: str, timeout: float = 120.0) -> dict:
    """Run ``code`` in a fresh interpreter; it leaves its findings in a dict named ``_out``.

    The code may call ``_reset_peak()`` once its baseline is in memory (imports, a sound file
    opened). The result gains ``base_mb`` (resident memory at that call), ``peak_mb`` (the
    highest resident memory after it, Linux's VmHWM reset through ``/proc/self/clear_refs``) and
    ``grew_mb``, their difference: what the hostile part alone allocated. Measuring growth, not
    the whole process, keeps the bound independent of how large the baseline happens to be (and
    ``ru_maxrss`` would not do: a child starts with its parent's peak).
    """
    out = run_python(_HEAD + textwrap.dedent(code) + _TAIL, *args, timeout=timeout)
    assert out.returncode == 0, out.stdout + out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@contextlib.contextmanager
def deadline(seconds: float = 20.0) -> Iterator[None]:
    """Fail (TimeoutError) instead of hanging: SIGALRM interrupts a blocked open() or read()."""

    def expire(signum, frame):
        raise TimeoutError(f"still blocked after {seconds} s")

    old = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
