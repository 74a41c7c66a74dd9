"""Ctrl-C and SIGTERM while a Python callback blocks (issue 28, finding 3), in child
processes: a controller whose ``inner`` sleeps or spins, a sleeping ``reference=``
callable, a sleeping arm controller (``arm_controller=``), ``run_batch`` with such a
controller, and ``uamkit tune`` with a Python
controller class. The run is stopped by the signal within seconds (the callbacks run on
the main thread, where the handlers act at once while a callback sleeps or spins in
Python code) and the signal's exception comes out as itself: ``KeyboardInterrupt`` on
SIGINT, the handler's ``KeyboardInterrupt`` subclass on SIGTERM, exit 130 / 143 from the
CLI; never a ``ControllerError``.

Each child announces on stderr that its callback is about to block, so the signal is
sent at a known moment, not after a guessed delay.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.subprocess

# The child: runs ``MODE`` with a callback that blocks once the run has begun; prints
# ``caught <exception class>`` and exits 42 when an interrupt comes out of the run.
CHILD = r"""
import signal, sys, time
import uamkit

class Terminated(KeyboardInterrupt):
    pass

def on_term(signum, frame):
    raise Terminated()

signal.signal(signal.SIGTERM, on_term)
mode = sys.argv[1]

def block():
    print("blocking", file=sys.stderr, flush=True)
    if mode == "spin":
        while True:
            pass
    time.sleep(600)

class Blocking:
    def outer(self, t, state, ref, dt):
        return 2.0 * 9.81, [0.0, 0.0, 0.0]

    def inner(self, t, state, dt):
        if t > 0.05:
            block()
        return [0.0, 0.0, 0.0]

def reference(t):
    if t > 0.05:
        block()
    return uamkit.RefPoint([0.0, 0.0, 1.0])

class BlockingArm:
    model_terms = "none"
    calls = 0

    def update(self, measured, reference, model, dt):
        self.calls += 1
        if self.calls > 50:
            block()
        return [0.0, 0.0, 0.0]

try:
    if mode in ("sleep", "spin"):
        uamkit.simulate("hover", Blocking(), duration=5.0)
    elif mode == "reference":
        uamkit.simulate("hover", reference=reference, duration=5.0)
    elif mode == "arm":
        uamkit.simulate("paper-attitude-s1-actuated", arm_controller=BlockingArm(), duration=5.0)
    elif mode == "batch":
        uamkit.run_batch([("hover", None, {"duration": 1.0}), ("hover", Blocking())], workers=2)
except KeyboardInterrupt as exc:
    print(f"caught {type(exc).__name__}", flush=True)
    sys.exit(42)
print("the run ended without the signal", flush=True)
"""

# A Python controller class for ``uamkit tune MODULE:Class``: its ``inner`` sleeps.
SLOW_MODULE = """
import sys, time

class Slow:
    tunable = {"k": (0.5, 2.0, "linear")}

    def __init__(self, k=1.0):
        self.k = k

    def outer(self, t, state, ref, dt):
        return 2.0 * 9.81, [0.0, 0.0, 0.0]

    def inner(self, t, state, dt):
        if t > 0.05:
            print("blocking", file=sys.stderr, flush=True)
            time.sleep(600)
        return [0.0, 0.0, 0.0]
"""

# Wide margins for a loaded 2-core machine: a prompt stop takes well under a second.
READY_TIMEOUT = 90.0
STOP_WITHIN = 5.0


def _signal_when_blocking(
    argv: list[str], sig: int, env: dict[str, str] | None = None
) -> tuple[int, str, str, float]:
    """Starts ``argv``, waits for ``blocking`` on its stderr, sends ``sig``; returns
    (status, stdout, stderr, seconds from the signal to the exit)."""
    proc = subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        # SIGINT as a terminal would send it (a child of a background job may inherit
        # SIG_IGN for it; Python then installs no KeyboardInterrupt handler).
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert proc.stderr is not None
    seen = b""
    deadline = time.monotonic() + READY_TIMEOUT
    try:
        while b"blocking" not in seen:
            left = deadline - time.monotonic()
            assert left > 0, f"the callback never blocked: {seen.decode(errors='replace')}"
            ready, _, _ = select.select([proc.stderr], [], [], left)
            if ready:
                chunk = os.read(proc.stderr.fileno(), 65536)
                assert chunk or proc.poll() is None, seen.decode(errors="replace")
                seen += chunk
        time.sleep(0.2)  # well inside the blocking call
        sent = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    took = time.monotonic() - sent
    return proc.returncode, out.decode(), (seen + err).decode(errors="replace"), took


@pytest.mark.parametrize("mode", ["sleep", "spin", "reference", "arm", "batch"])
@pytest.mark.parametrize(
    ("sig", "exception"),
    [(signal.SIGINT, "KeyboardInterrupt"), (signal.SIGTERM, "Terminated")],
    ids=["SIGINT", "SIGTERM"],
)
def test_a_signal_stops_a_blocking_python_callback(mode: str, sig: int, exception: str) -> None:
    code, out, err, took = _signal_when_blocking([sys.executable, "-c", CHILD, mode], sig)
    assert (code, out.strip()) == (42, f"caught {exception}"), err
    assert "ControllerError" not in err
    assert took < STOP_WITHIN, f"took {took:.2f} s to stop"


@pytest.mark.parametrize(
    ("sig", "status", "line"),
    [(signal.SIGINT, 130, "uamkit: interrupted"), (signal.SIGTERM, 143, "uamkit: terminated")],
    ids=["SIGINT", "SIGTERM"],
)
def test_the_cli_exits_130_or_143_while_a_python_controller_sleeps(
    tmp_path: Path, sig: int, status: int, line: str
) -> None:
    (tmp_path / "slow_controller.py").write_text(SLOW_MODULE)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(tmp_path), env.get("PYTHONPATH", "")) if p)
    argv = [sys.executable, "-m", "uamkit.cli", "tune", "slow_controller:Slow"]
    argv += ["--scenario", "hover", "--trials", "1", "--samples", "1"]
    argv += ["--out", str(tmp_path / "tuned"), "--no-progress"]
    code, _, err, took = _signal_when_blocking(argv, sig, env)
    lines = [ln for ln in err.splitlines() if ln.strip() and ln != "blocking"]
    assert (code, lines) == (status, [line]), err
    assert took < STOP_WITHIN, f"took {took:.2f} s to stop"
