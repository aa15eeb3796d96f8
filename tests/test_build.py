"""The build backend refuses to fetch a toolchain: without cargo it stops with a clear message."""

import os
import subprocess
import sys
from pathlib import Path

BACKEND = Path(__file__).resolve().parents[1] / "build_backend"


def test_missing_cargo_stops_the_build_with_a_message(tmp_path):
    script = "import deltamix_build; deltamix_build.get_requires_for_build_wheel()"
    environment = dict(os.environ, PATH=str(tmp_path), PYTHONPATH=str(BACKEND))
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=environment)
    assert result.returncode != 0
    assert "needs the Rust toolchain (cargo)" in result.stderr and "No toolchain is downloaded" in result.stderr
