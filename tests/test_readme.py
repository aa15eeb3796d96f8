"""The README's examples cannot rot: every ```python block of README.md is executed, in order
and each in a fresh namespace, inside a temporary directory (files it writes land there), and
every ```toml block must be a valid deltamix System. The examples are kept small (a few
seconds in all)."""

import re
from pathlib import Path

import pytest

from deltamix import System

README = Path(__file__).resolve().parent.parent / "README.md"


def _blocks(language: str):
    text = README.read_text(encoding="utf-8")
    return re.findall(rf"^```{language}[ \t]*\n(.*?)^```[ \t]*$", text, flags=re.S | re.M)


PYTHON = _blocks("python")
TOML = _blocks("toml")


def test_the_readme_has_examples():
    assert PYTHON, "README.md has no ```python block"
    assert TOML, "README.md has no ```toml block"


@pytest.mark.parametrize("index", range(len(PYTHON)), ids=lambda i: f"python-block-{i + 1}")
def test_python_block_runs(index, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = compile(PYTHON[index], f"README.md, python block {index + 1}", "exec")
    exec(code, {"__name__": "__readme__"})


@pytest.mark.parametrize("index", range(len(TOML)), ids=lambda i: f"toml-block-{i + 1}")
def test_toml_block_is_a_system(index, tmp_path):
    path = tmp_path / "system.toml"
    path.write_text(TOML[index], encoding="utf-8")
    system = System.from_toml(path)
    assert system.species >= 1
    assert System.from_toml(system.to_toml()) == system     # written back, it reads the same
