"""The package's shape: one installed namespace, no import circle, imports running one way."""

import ast
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Folders of the installed namespace: beliefjax/ itself, envs/ as beliefjax.envs, models/ as beliefjax.mjcf.
TREES = {"beliefjax": ROOT / "beliefjax", "beliefjax.envs": ROOT / "envs", "beliefjax.mjcf": ROOT / "models"}
# The faces: CLIs and configs. The library's core never imports them, nor Hydra or matplotlib.
FACES = {"beliefjax.collect", "beliefjax.importer", "beliefjax.train", "beliefjax.demo", "beliefjax.plan",
         "beliefjax.config", "beliefjax.viz", "beliefjax.pipeline"}
CORE_PREFIXES = ("beliefjax.belief", "beliefjax.models", "beliefjax.planner", "beliefjax.env", "beliefjax.types",
                 "beliefjax.data", "beliefjax.rollout", "beliefjax.envs", "beliefjax.dataclass_config")


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg, root in TREES.items():
        for p in root.rglob("*.py"):
            rel = p.relative_to(root).with_suffix("")
            parts = [pkg, *rel.parts]
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = p
    return mods


def _top_level_imports(path: Path, name: str) -> set[str]:
    """Modules imported at module level (not inside functions: those are lazy on purpose)."""
    tree = ast.parse(path.read_text())
    out = set()
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    for node in tree.body:
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(pkg.split(".")[: len(pkg.split(".")) - node.level + 1] + ([base] if base else []))
            out.add(base)
            out |= {f"{base}.{a.name}" for a in node.names}
    return out


def test_no_import_circle_among_library_modules():
    mods = _modules()
    graph = {m: {i for i in _top_level_imports(p, m) if i in mods and i != m} for m, p in mods.items()}
    state: dict[str, int] = {}

    def visit(m, stack):
        state[m] = 1
        for n in graph[m]:
            if n.startswith(m + "."):  # a package's __init__ importing its own submodules
                continue
            if state.get(n) == 1:
                raise AssertionError(f"import circle: {' -> '.join([*stack, m, n])}")
            if state.get(n) is None:
                visit(n, [*stack, m])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])


def test_core_never_imports_faces_hydra_or_matplotlib():
    mods = _modules()
    bad = []
    for m, p in mods.items():
        if not m.startswith(CORE_PREFIXES):
            continue
        for i in _top_level_imports(p, m):
            if i in FACES or i.split(".")[0] in ("hydra", "omegaconf", "matplotlib"):
                bad.append(f"{m} imports {i}")
    assert not bad, bad


def test_one_installed_name_and_a_light_import():
    # From another directory, so that the checkout's folders are not on the path.
    code = ("import importlib.util, sys, beliefjax; "
            "print(importlib.util.find_spec('envs') is None, importlib.util.find_spec('models') is None, "
            "sorted(m for m in ('mujoco', 'matplotlib', 'hydra', 'beliefjax.envs.hand') if m in sys.modules))")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-c", code], cwd="/", capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "True True []", out.stdout
    # The systems and the MJCF files come through the one namespace.
    from beliefjax.envs import available

    from beliefjax import mjcf

    assert {"point2d", "point2d_authors", "acrobot", "hand"} <= set(available())
    assert mjcf.path("adaptive_hand.xml").is_file()
