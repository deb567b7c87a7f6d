"""The wheel built from this tree: it carries every shipped agent and every config YAML, and
setuptools builds it without its "absent from the packages configuration" warning."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from test_packaging import ROOT, _setuptools

pytestmark = pytest.mark.slow


def _source_copy(dest: Path) -> Path:
    """The project files a build reads (pyproject, README, the mapped folders), copied to ``dest``
    so the build writes nothing into the working tree."""
    shutil.copy2(ROOT / "pyproject.toml", dest)
    shutil.copy2(ROOT / "README.md", dest)
    skip = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "*.pyc")
    for folder in set(_setuptools()["package-dir"].values()):
        shutil.copytree(ROOT / folder, dest / folder, ignore=skip)
    return dest


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> tuple[set[str], str]:
    """(names in the wheel, the build's output)."""
    src = _source_copy(tmp_path_factory.mktemp("src"))
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-v",
         "-w", str(out), str(src)],
        capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    (whl,) = out.glob("octarm_gym-*.whl")
    with zipfile.ZipFile(whl) as zf:
        return set(zf.namelist()), proc.stdout + proc.stderr


def test_wheel_carries_every_shipped_agent(wheel) -> None:
    names, _ = wheel
    agents = sorted(p.parent.name for p in (ROOT / "agents" / "zoo").glob("*/config.yml"))
    assert agents, "no shipped agents found"
    for name in agents:
        for file in sorted((ROOT / "agents" / "zoo" / name).iterdir()):
            assert f"octarm_gym/agents/zoo/{name}/{file.name}" in names, (name, file.name)


def test_wheel_carries_every_config_yaml(wheel) -> None:
    names, _ = wheel
    configs = sorted(p for ext in ("*.yaml", "*.yml") for p in (ROOT / "configs").rglob(ext))
    assert configs
    for path in configs:
        assert f"octarm_gym/configs/{path.relative_to(ROOT / 'configs').as_posix()}" in names, path


def test_build_has_no_unlisted_package_warning(wheel) -> None:
    _, log = wheel
    assert "absent from the `packages` configuration" not in log
