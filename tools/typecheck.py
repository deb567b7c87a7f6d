"""Run mypy on the layers as the import package ``octarm_gym`` they are installed as.

pyproject's ``package-dir`` maps top-level folders (``model/``, ``envs/``, ...) into
``octarm_gym.*``; an editable install resolves that at run time, which a static checker cannot
follow. This script builds ``build/typecheck/octarm_gym/`` from symlinks (the package's own
files, and one link per mapped folder), then runs mypy on it with ``mypy_path`` pointing
there (``[tool.mypy]`` in pyproject.toml). Usage: ``python tools/typecheck.py [mypy args]``;
the exit code is mypy's.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

ROOT = Path(__file__).resolve().parents[1]
TREE = ROOT / "build" / "typecheck"


def build_tree(root: Path = ROOT, tree: Path = TREE) -> Path:
    """``tree/octarm_gym`` mirroring the installed package; returns ``tree``."""
    with open(root / "pyproject.toml", "rb") as fh:
        mapping = tomllib.load(fh)["tool"]["setuptools"]["package-dir"]
    if tree.exists():
        shutil.rmtree(tree)
    top = tree / "octarm_gym"
    top.mkdir(parents=True)
    for path in sorted((root / mapping["octarm_gym"]).glob("*.py")):
        (top / path.name).symlink_to(path)
    for name, folder in sorted(mapping.items()):
        if name != "octarm_gym":
            dest = tree.joinpath(*name.split("."))
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.symlink_to(root / folder, target_is_directory=True)
    return tree


def main(argv: list[str]) -> int:
    build_tree()
    cmd = [sys.executable, "-m", "mypy", *argv]
    return subprocess.call(cmd, cwd=ROOT, env={**os.environ, "MYPYPATH": str(TREE)})


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
