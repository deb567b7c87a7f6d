"""The layering of the package, checked over its import graph (every ``import`` statement,
also the lazy ones inside functions): arrows only run downward.

    utilities (octarm_gym.config, octarm_gym.files)
      <- model <- envs <- baselines <- agents, hardware <- apps
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _package_dirs() -> dict[str, Path]:
    """Import prefix -> source folder, read from pyproject's package-dir (longest prefix first)."""
    with open(ROOT / "pyproject.toml", "rb") as fh:
        mapping = tomllib.load(fh)["tool"]["setuptools"]["package-dir"]
    return {k: ROOT / v for k, v in sorted(mapping.items(), key=lambda kv: -len(kv[0]))
            if k != "octarm_gym.configs"}


FOLDERS = _package_dirs()
# layer -> its rank; a module may import its own rank or lower
LAYERS = {
    "util": 0, "model": 1, "envs": 2, "baselines": 3, "agents": 4, "hardware": 4, "apps": 5,
}
# layers of one rank that must not import each other
INDEPENDENT = [("agents", "hardware")]


def layer_of(module: str) -> str | None:
    """Layer of an ``octarm_gym`` module name (None for third-party modules)."""
    parts = module.split(".")
    if parts[0] != "octarm_gym":
        return None
    if len(parts) == 1 or parts[1] in ("config", "files", "registration", "configs"):
        return "util"
    if parts[1] in LAYERS:
        return parts[1]
    raise AssertionError(f"module {module} belongs to no layer; add it to tests/test_layers.py")


def package_modules() -> dict[str, Path]:
    out: dict[str, Path] = {}
    for prefix, folder in FOLDERS.items():
        for path in folder.rglob("*.py"):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            name = ".".join([prefix, *parts])
            out.setdefault(name, path)
    return out


def imports_of(name: str, path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base[: len(base) - node.level + (1 if is_pkg else 0)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
    return {m for m in out if m.split(".")[0] == "octarm_gym"}


def _known(mod: str, modules: dict[str, Path]) -> bool:
    return mod in modules


def test_every_module_has_a_layer() -> None:
    modules = package_modules()
    assert len(modules) > 30
    for name in modules:
        layer_of(name)


def test_imports_only_point_downward() -> None:
    modules = package_modules()
    bad = []
    for name, path in sorted(modules.items()):
        src = layer_of(name)
        for mod in sorted(imports_of(name, path)):
            if not _known(mod, modules):  # "from pkg import name" also yields pkg.name
                continue
            dst = layer_of(mod)
            if LAYERS[dst] > LAYERS[src]:
                bad.append(f"{name} ({src}) imports {mod} ({dst})")
            if (src, dst) in INDEPENDENT or (dst, src) in INDEPENDENT:
                bad.append(f"{name} ({src}) imports its sibling layer {mod} ({dst})")
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_the_checker_sees_an_upward_import(tmp_path: Path) -> None:
    """The graph walk resolves relative and lazy imports (else the test above is vacuous)."""
    src = tmp_path / "core.py"
    src.write_text("def f():\n    from ..apps.leaderboard import runner\n    import octarm_gym.envs\n")
    found = imports_of("octarm_gym.model.core", src)
    assert "octarm_gym.apps.leaderboard" in found and "octarm_gym.envs" in found
    assert layer_of("octarm_gym.apps.leaderboard") == "apps"
    assert LAYERS[layer_of("octarm_gym.envs")] > LAYERS[layer_of("octarm_gym.model.core")]


def test_model_imports_without_gymnasium_or_sb3() -> None:
    """The model layer runs with gymnasium, stable_baselines3 and torch unimportable."""
    code = (
        "import sys\n"
        "for m in ('gymnasium', 'stable_baselines3', 'torch'):\n"
        "    sys.modules[m] = None\n"
        "import numpy as np\n"
        "from octarm_gym.model.dynamics import PlanarPCC\n"
        "from octarm_gym.model.params import default_params\n"
        "from octarm_gym.model.actuation import PneumaticActuation\n"
        "import octarm_gym.model.spatial_kinematics, octarm_gym.model.master_arm\n"
        "m = PlanarPCC(default_params())\n"
        "print(np.isfinite(m.forward_dynamics(m.params.q_rest, np.zeros(6), np.zeros(6))).all())\n"
        "print(sorted(k for k in sys.modules if k.startswith(('gymnasium.', 'stable_baselines3.'))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[:2] == ["True", "[]"]


@pytest.mark.parametrize("name", ["stable_baselines3", "torch", "octarm_gym.envs"])
def test_importing_the_model_does_not_load(name: str) -> None:
    code = f"import sys, octarm_gym.model.dynamics; print({name!r} in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
