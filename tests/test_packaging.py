"""The package ships what it needs: every subpackage is listed in pyproject.toml, the bundled URDF is found."""

from __future__ import annotations

import sys
from pathlib import Path

import cfpath
from cfpath.model.dh import ARM6_URDF_PATH

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_in_pyproject():
    """The package list is explicit (robots/ is mapped to cfpath.robots): a package left out would be missing from
    wheels while every test run from the source tree still passes."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    src = ROOT / "src"
    found = {".".join(p.parent.relative_to(src).parts) for p in (src / "cfpath").rglob("__init__.py")}
    assert found <= listed, f"add {sorted(found - listed)} to [tool.setuptools] packages in pyproject.toml"
    assert config["package-dir"]["cfpath.robots"] == "robots"
    assert (ROOT / "robots" / "urdf" / "arm6.urdf").is_file()


def test_the_bundled_urdf_is_found_and_loads():
    assert ARM6_URDF_PATH.is_file() and ARM6_URDF_PATH.parent.name == "urdf"
    assert cfpath.load_robot("arm6").urdf_path == ARM6_URDF_PATH
