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


def test_the_package_version_is_the_projects():
    import panav

    text = (ROOT / "pyproject.toml").read_text()
    assert f'version = "{panav.__version__}"' in text
    assert f"## [{panav.__version__}]" in (ROOT / "CHANGELOG.md").read_text()
