"""The wheel's package list: every folder with Python code under a mapped layer folder is a
listed package (a new subfolder cannot silently drop out), and each mapped folder exists."""

from __future__ import annotations

from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

ROOT = Path(__file__).resolve().parents[1]


def _setuptools() -> dict:
    with open(ROOT / "pyproject.toml", "rb") as fh:
        return tomllib.load(fh)["tool"]["setuptools"]


def _packages_on_disk() -> set[str]:
    found: set[str] = set()
    for prefix, folder in _setuptools()["package-dir"].items():
        root = ROOT / folder
        for path in root.rglob("*"):
            if not path.is_dir() or "__pycache__" in path.parts:
                continue
            holds_code = any(path.glob("*.py"))
            holds_yaml = prefix == "octarm_gym.configs" and any(path.glob("*.yaml"))
            if holds_code or holds_yaml:
                found.add(".".join([prefix, *path.relative_to(root).parts]))
        found.add(prefix)
    return found


def test_every_code_folder_is_a_listed_package() -> None:
    listed = set(_setuptools()["packages"])
    on_disk = _packages_on_disk()
    # shipped agent run folders are package data of octarm_gym.agents.zoo, not packages
    on_disk = {p for p in on_disk if not p.startswith("octarm_gym.agents.zoo.")}
    assert on_disk - listed == set(), "folders with code missing from pyproject packages"
    assert listed - on_disk == set(), "listed packages with no folder"


def test_every_mapped_folder_exists() -> None:
    for prefix, folder in _setuptools()["package-dir"].items():
        assert (ROOT / folder / "__init__.py").is_file(), (prefix, folder)
