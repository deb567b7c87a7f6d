"""The layering of the package, checked over its import graph (every ``import`` statement,
also the lazy ones inside functions): arrows only run downward.

    utilities (octarm_gym.config, octarm_gym.files, octarm_gym.registration and the task
    table octarm_gym.envs.tasks) <- model <- envs <- evaluation <- baselines <- agents,
    hardware <- apps

And the packages above the envs meet other packages' objects only through public names: no
``obj._private`` attribute and no ``from ... import _private`` across packages.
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
    "util": 0, "model": 1, "envs": 2, "evaluation": 3, "baselines": 4, "agents": 5,
    "hardware": 5, "apps": 6,
}
# layers of one rank that must not import each other
INDEPENDENT = [("agents", "hardware")]


def layer_of(module: str) -> str | None:
    """Layer of an ``octarm_gym`` module name (None for third-party modules)."""
    parts = module.split(".")
    if parts[0] != "octarm_gym":
        return None
    if len(parts) == 1 or parts[1] in ("config", "files", "registration", "schema", "configs"):
        return "util"
    if module == "octarm_gym.envs.tasks":
        # the task table: pure data the utility layer (registration) reads; ranked there, so
        # the graph test keeps it free of any env, model or Gymnasium import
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


@pytest.mark.parametrize("name", ["stable_baselines3", "torch", "octarm_gym.envs.core",
                                  "octarm_gym.envs.base"])
def test_importing_the_model_does_not_load(name: str) -> None:
    code = f"import sys, octarm_gym.model.dynamics; print({name!r} in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


def test_importing_the_model_loads_only_the_task_table_of_the_envs() -> None:
    """``import octarm_gym`` registers the envs from the table; no env module comes along."""
    code = ("import sys, octarm_gym.model.dynamics\n"
            "print(sorted(m for m in sys.modules if m.startswith('octarm_gym.envs')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(["octarm_gym.envs", "octarm_gym.envs.tasks"])


# ------------------------------------------------------------------ private names
# the packages whose modules must reach other packages' objects through public names only
PUBLIC_ONLY = ("hardware", "agents", "baselines", "apps")
# (module, accessed expression) pairs allowed, each with its reason
PRIVATE_ALLOWED = {
    # stable-baselines3's policy forward without the numpy wrapping: the ONNX export traces it
    ("octarm_gym.agents.export", "self.policy._predict"),
    # an argparse dest the CLI sets on its own Namespace (apps/cli.py), not another's object
    ("octarm_gym.apps.cli", "args._module"),
    # the module's own class: a private check of the config object it just built
    ("octarm_gym.apps.leaderboard.config", "cfg._check_episodes"),
}


def _package_of(module: str) -> str:
    """``octarm_gym.apps.leaderboard.x`` -> ``octarm_gym.apps.leaderboard`` (a module's package)."""
    return module.rsplit(".", 1)[0]


def private_accesses(name: str, path: Path) -> list[str]:
    """Private-name uses of ``name`` (source ``path``) that reach outside its own package:
    ``x._attr`` on anything but ``self``/``cls`` or a module of its own package, and
    ``from octarm_gym.<other package> import _x``. Dunders are public."""
    tree = ast.parse(path.read_text(), filename=str(path))
    own = _package_of(name)
    same_package: set[str] = set()  # local names bound to modules of the own package
    out: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and not node.level:
            for a in node.names:
                target = f"{node.module}.{a.name}"
                if _package_of(target) == own or node.module == own:
                    same_package.add(a.asname or a.name)
                if a.name.startswith("_") and not a.name.startswith("__") \
                        and node.module.startswith("octarm_gym") and node.module != own \
                        and _package_of(node.module) != own:
                    out.append(f"from {node.module} import {a.name}")
            private_module = any(p.startswith("_") and not p.startswith("__")
                                 for p in node.module.split("."))
            if private_module and node.module.startswith("octarm_gym") \
                    and _package_of(node.module) != own:
                out.append(f"from {node.module} import ...")
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                and not node.attr.startswith("__")):
            continue
        base = node.value
        if isinstance(base, ast.Name) and (base.id in ("self", "cls") or base.id in same_package):
            continue
        out.append(ast.unparse(node))
    return [x for x in out if (name, x) not in PRIVATE_ALLOWED]


def test_no_private_names_across_packages() -> None:
    bad = []
    for name, path in sorted(package_modules().items()):
        if layer_of(name) in PUBLIC_ONLY:
            bad += [f"{name}: {x}" for x in private_accesses(name, path)]
    assert not bad, "private names used across packages:\n" + "\n".join(bad)


def test_the_allowlist_has_no_stale_entries() -> None:
    modules = package_modules()
    for name, expr in PRIVATE_ALLOWED:
        src = modules[name].read_text()
        assert expr in src, f"{name} no longer uses {expr}: drop it from PRIVATE_ALLOWED"


def test_the_private_check_sees_the_mirror_pattern(tmp_path: Path) -> None:
    """``env._core._observe(...)`` and a private import from the envs are caught; ``self._x``
    and dunders are not."""
    src = tmp_path / "task.py"
    src.write_text("from octarm_gym.envs.core import _helper, row_info\n"
                   "def f(env, self):\n"
                   "    env._core._observe(None)\n    self._x = env.__class__\n")
    found = private_accesses("octarm_gym.hardware.task", src)
    assert sorted(found) == sorted(["from octarm_gym.envs.core import _helper",
                                    "env._core._observe", "env._core"])


def test_no_private_module_is_imported_from_another_package() -> None:
    """``octarm_gym.model._pcc_kernels`` and the like are the model's own: every other package
    (the envs included) reaches them through the public module that wraps them."""
    bad = []
    for name, path in sorted(package_modules().items()):
        for mod in sorted(imports_of(name, path)):
            parts = mod.split(".")
            private = any(p.startswith("_") and not p.startswith("__") for p in parts[:-1])
            if private and _package_of(".".join(parts[:-1])) != _package_of(name):
                bad.append(f"{name} imports {mod}")
    assert not bad, "\n".join(bad)
