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


def test_polars_is_required_from_the_version_that_reads_gaitsweeps_files() -> None:
    from packaging.requirements import Requirement

    requires = [Requirement(r) for r in importlib.metadata.requires("gaitsweep") or []]

    def needed(python: str) -> dict[str, str]:
        """What a plain install (no extras) needs on that Python."""
        env = {"python_version": python, "python_full_version": f"{python}.0", "extra": ""}
        return {r.name: str(r.specifier) for r in requires if r.marker is None or r.marker.evaluate(env)}

    oldest = ".".join(map(str, gaitsweep.POLARS_READING_GAITSWEEP))
    assert needed("3.10") == needed("3.13") == {"polars": f">={oldest}"}, requires
    # Python 3.9's Polars are older: pyarrow reads the tables there.
    assert needed("3.9").keys() == {"polars", "pyarrow"}, requires
    assert gaitsweep._version("1.43.2") == (1, 43, 2) == gaitsweep._version("1.43.2rc1")
    assert gaitsweep._version("2.0") == (2, 0) > (1, 43, 2)


def test_the_package_is_typed_and_ships_its_stubs() -> None:
    folder = Path(gaitsweep.__file__).parent
    for name in ["py.typed", "_gaitsweep.pyi"]:
        assert (folder / name).is_file(), name
    native = [p.name for p in folder.iterdir() if p.name.startswith("_gaitsweep.") and p.suffix in (".so", ".pyd")]
    assert native and all(".abi3." in n or n.endswith(".pyd") for n in native), native


def test_the_command_is_installed_beside_python() -> None:
    exe = shutil.which("gaitsweep", path=str(Path(sys.executable).parent))
    assert exe is not None
