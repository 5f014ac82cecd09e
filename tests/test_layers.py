"""The layers of the code (the import-linter contract of pyproject.toml) and a start-up that imports little."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numba", "scipy", "pyarrow", "h5py", "matplotlib", "plyfile", "laspy", "networkx", "openai", "PIL")


def test_the_import_contract_holds():
    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    if not Path(exe).exists():
        pytest.skip("import-linter is not installed (pip install -e '.[test]')")
    r = subprocess.run([exe, "--config", str(ROOT / "pyproject.toml")], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1 kept, 0 broken" in r.stdout


def _modules_after(code: str) -> list[str]:
    probe = (f"import sys\n{code}\n"
             f"print(__import__('json').dumps(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r}))))")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_panav_help_imports_no_heavy_library():
    assert _modules_after("from panav.cli import main\nmain(['--help'])") == []


def test_panav_info_imports_no_kernel_reader_or_plotting_library(small_mapdir):
    loaded = _modules_after(f"from panav.cli import main\nassert main(['info', {str(small_mapdir)!r}]) == 0")
    assert loaded == [], loaded


def test_a_build_refused_at_once_imports_no_heavy_library(tmp_path):
    """A user's mistake is told in the time Python starts: no numba, no scipy before the input is read."""
    (tmp_path / "map.yaml").write_text("image: missing.png\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                                       "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    code = (f"from panav.cli import main\n"
            f"assert main(['-q', 'build', {str(tmp_path / 'map.yaml')!r}, '-o', {str(tmp_path / 'm')!r}]) == 2")
    assert _modules_after(code) == []


def test_the_package_version_is_the_projects():
    import panav

    text = (ROOT / "pyproject.toml").read_text()
    assert f'version = "{panav.__version__}"' in text
    assert f"## [{panav.__version__}]" in (ROOT / "CHANGELOG.md").read_text()


def _import_graph():
    """panav's modules and whom each imports (every import, deferred ones inside functions too), from the source."""
    import ast

    import networkx as nx

    src = ROOT / "src"
    g = nx.DiGraph()

    def exists(name):
        p = src / name.replace(".", "/")
        return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()

    for path in (src / "panav").rglob("*.py"):
        parts = list(path.relative_to(src).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        mod = ".".join(parts[:-1] if is_pkg else parts)
        pkg = mod if is_pkg else mod.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.ImportFrom):
                base = pkg.split(".")[:len(pkg.split(".")) - (node.level - 1)] if node.level else []
                t = ".".join(base + ([node.module] if node.module else [])) if node.level else (node.module or "")
                targets = [t] + [f"{t}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            for t in targets:
                if t.startswith("panav") and t != mod and exists(t):
                    g.add_edge(mod, t)
    return g


def test_no_two_modules_import_each_other():
    """No import cycle between modules, deferred imports included (a package's ``__init__``, which re-exports its
    modules lazily, is not a module of its own here)."""
    import networkx as nx

    g = _import_graph()
    pkgs = [n for n in g if (ROOT / "src" / n.replace(".", "/") / "__init__.py").is_file()]
    g.remove_nodes_from(pkgs)
    assert list(nx.simple_cycles(g)) == []
    assert "panav.selection.selectors" not in nx.descendants(g, "panav.selection.base")
