"""PEP 517 backend: maturin, but never a toolchain download.

maturin installs Rust by itself when cargo is missing; deltamix wants the build to stop with a
clear message instead, so that a machine without cargo is told what to install.
"""

import os
import shutil

_MESSAGE = (
    "deltamix: building needs the Rust toolchain (cargo) on PATH and none was found; "
    "install Rust (e.g. your distribution's cargo/rustc packages or rustup) and retry. "
    "No toolchain is downloaded by this build."
)


def _require_cargo():
    if shutil.which("cargo") is None:
        raise SystemExit(_MESSAGE)
    os.environ["MATURIN_NO_INSTALL_RUST"] = "1"


def get_requires_for_build_wheel(config_settings=None):
    _require_cargo()
    import maturin

    return maturin.get_requires_for_build_wheel(config_settings)


def get_requires_for_build_sdist(config_settings=None):
    import maturin

    return maturin.get_requires_for_build_sdist(config_settings)


def get_requires_for_build_editable(config_settings=None):
    _require_cargo()
    import maturin

    return maturin.get_requires_for_build_editable(config_settings)


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    _require_cargo()
    import maturin

    return maturin.build_wheel(wheel_directory, config_settings, metadata_directory)


def build_editable(wheel_directory, config_settings=None, metadata_directory=None):
    _require_cargo()
    import maturin

    return maturin.build_editable(wheel_directory, config_settings, metadata_directory)


def build_sdist(sdist_directory, config_settings=None):
    import maturin

    return maturin.build_sdist(sdist_directory, config_settings)


def prepare_metadata_for_build_wheel(metadata_directory, config_settings=None):
    _require_cargo()
    import maturin

    return maturin.prepare_metadata_for_build_wheel(metadata_directory, config_settings)
