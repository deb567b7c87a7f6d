"""The type checker sees the package as installed: tools/typecheck.py's symlink tree maps every
package-dir entry onto its folder, and mypy is configured on at least model, envs and agents."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from test_packaging import ROOT, _setuptools

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]


def _tool():
    spec = importlib.util.spec_from_file_location("typecheck", ROOT / "tools" / "typecheck.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_tree_resolves_every_mapped_package_onto_its_folder(tmp_path: Path) -> None:
    tree = _tool().build_tree(ROOT, tmp_path / "tree")
    for name, folder in _setuptools()["package-dir"].items():
        node = tree.joinpath(*name.split("."))
        assert (node / "__init__.py").resolve() == (ROOT / folder / "__init__.py").resolve(), name
    assert (tree / "octarm_gym" / "model" / "dynamics.py").resolve() == ROOT / "model" / "dynamics.py"


def test_mypy_checks_model_envs_and_agents() -> None:
    with open(ROOT / "pyproject.toml", "rb") as fh:
        cfg = tomllib.load(fh)
    checked = set(cfg["tool"]["mypy"]["packages"])
    assert {"octarm_gym.model", "octarm_gym.envs", "octarm_gym.agents"} <= checked
    assert any(d.startswith("mypy") for d in cfg["project"]["optional-dependencies"]["dev"])
    makefile = (ROOT / "Makefile").read_text()
    assert "test: typecheck" in makefile and "tools/typecheck.py" in makefile
