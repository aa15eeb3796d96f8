"""Helpers shared by the CLI tests."""

import os
import pty
import re
import select
import signal
import subprocess
import time

import pytest


def _read_available(fd, timeout):
    """What the terminal ``fd`` has within ``timeout`` seconds; b"" once it is closed."""
    ready, _, _ = select.select([fd], [], [], max(0.0, timeout))
    if not ready:
        return None
    try:
        return os.read(fd, 4096)
    except OSError:  # EIO: the other side of the terminal is closed
        return b""


def interrupt_when_running(command, label, startup_timeout=300.0, finish_timeout=120.0, ready=None):
    """Runs ``command`` (a deltamix CLI run) with stderr on a terminal, as a user at a shell
    would, waits until its progress bar ``label [`` shows — the run itself has started, however
    long the start-up took on a loaded machine — or, if given, until stderr matches the regular
    expression ``ready`` (e.g. a bar that counts a finished run), then sends SIGINT (a Ctrl-C)
    and returns ``(returncode, stdout, stderr)``."""
    running = re.compile(ready.encode() if ready is not None else re.escape(f"{label} [".encode()))
    controller, terminal = pty.openpty()
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=terminal)
    os.close(terminal)
    seen = b""
    try:
        deadline = time.monotonic() + startup_timeout
        while not running.search(seen):
            chunk = _read_available(controller, deadline - time.monotonic())
            if chunk is None:
                pytest.fail(f"no {'progress bar' if ready is None else repr(ready)} within {startup_timeout} s; "
                            f"stderr so far: {seen.decode(errors='replace')}")
            if not chunk:  # the process ended before its run started: the caller sees what it said
                break
            seen += chunk
        process.send_signal(signal.SIGINT)
        deadline = time.monotonic() + finish_timeout
        while True:
            chunk = _read_available(controller, deadline - time.monotonic())
            if chunk is None:
                pytest.fail(f"still running {finish_timeout} s after SIGINT; stderr: {seen.decode(errors='replace')}")
            if not chunk:
                break
            seen += chunk
        stdout = process.stdout.read()
        process.wait(timeout=finish_timeout)
    finally:
        os.close(controller)
        if process.poll() is None:
            process.kill()
            process.wait()
    return process.returncode, stdout.decode(), seen.decode(errors="replace")
