"""The benchmark scripts refuse bad input with one line naming the field and exit 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "bench"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(BENCH / "bench_md_vs_edmd.py"), *args], capture_output=True, text=True, timeout=120)


def fake_edmd(root: Path) -> Path:
    """A directory shaped like an EDMD checkout (the sources are never compiled here)."""
    for variant, name in [("Single", "mdSingle"), ("Cell", "mdCell")]:
        (root / variant).mkdir(parents=True)
        (root / variant / f"{name}.c").write_text("")
        (root / variant / f"{name}.h").write_text("")
    (root / "Single" / "mt19937ar.c").write_text("")
    return root


@pytest.mark.parametrize(
    "args, field",
    [
        (["--sizes", "10"], "--sizes"),
        (["--phis", "0.7"], "--phis"),
        (["--repeats", "0"], "--repeats"),
    ],
)
def test_bench_md_vs_edmd_rejects_out_of_range_input(tmp_path, args, field):
    result = run("--edmd", str(fake_edmd(tmp_path / "EDMD")), *args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and "allowed" in lines[0], result.stderr
    assert result.stdout == ""


def test_bench_md_vs_edmd_rejects_a_directory_without_edmd(tmp_path):
    result = run("--edmd", str(tmp_path))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "--edmd" in lines[0] and "mdSingle.c" in lines[0], result.stderr


@pytest.mark.parametrize("args, field", [(["--systems", "3:0.7"], "--systems"), (["--systems", "two"], "--systems"),
                                         (["--repeats", "0"], "--repeats")])
def test_bench_md_vs_edmd_whole_rejects_out_of_range_input(tmp_path, args, field):
    result = subprocess.run([sys.executable, str(BENCH / "bench_md_vs_edmd_whole.py"), "--edmd", str(fake_edmd(tmp_path / "EDMD")),
                             *args], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], result.stderr
    assert result.stdout == ""
