"""The installed package: its version, metadata, typing marker and command."""

from __future__ import annotations

import importlib.metadata
import os
import re
import shutil
import sys
from pathlib import Path

import gaitsweep


def test_the_version_is_the_crates() -> None:
    version = os.environ["GAITSWEEP_VERSION"]
    assert gaitsweep.__version__ == version
    assert importlib.metadata.version("gaitsweep") == version


def test_the_metadata_names_polars_and_the_extras() -> None:
    requires = importlib.metadata.requires("gaitsweep") or []
    assert any(r.startswith("polars") and "extra" not in r for r in requires), requires
    for extra, names in {"pandas": ["pandas", "pyarrow"], "progress": ["tqdm"]}.items():
        marker = re.compile(rf"extra == [\"']{extra}[\"']")
        for name in names:
            assert any(r.startswith(name) and marker.search(r) for r in requires), (extra, name, requires)


def test_the_package_is_typed_and_ships_its_stubs() -> None:
    folder = Path(gaitsweep.__file__).parent
    for name in ["py.typed", "_gaitsweep.pyi"]:
        assert (folder / name).is_file(), name
    native = [p.name for p in folder.iterdir() if p.name.startswith("_gaitsweep.") and p.suffix in (".so", ".pyd")]
    assert native and all(".abi3." in n or n.endswith(".pyd") for n in native), native


def test_the_command_is_installed_beside_python() -> None:
    exe = shutil.which("gaitsweep", path=str(Path(sys.executable).parent))
    assert exe is not None
