"""The documentation cannot rot: the site (guides + API reference from the docstrings) builds with
``mkdocs --strict``, a broken reference fails that build, and every ``python`` block of the tutorial
docs/python.md runs, in order, as one script."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytest.importorskip("mkdocs")
pytest.importorskip("mkdocstrings_handlers.python")


def _build(config: Path, site: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(config),
                           "-d", str(site)], capture_output=True, text=True, cwd=config.parent, timeout=300)


def test_the_site_builds_strictly_with_the_api_reference(tmp_path):
    res = _build(ROOT / "mkdocs.yml", tmp_path / "site")
    assert res.returncode == 0, res.stdout + res.stderr
    ref = (tmp_path / "site" / "reference" / "index.html").read_text()
    import reactive_lang as rl

    documented = set(re.findall(r'id="reactive_lang\.(\w+)"', ref))
    for name in rl.__all__:
        if name != "__version__":
            assert name in documented, f"{name} is public but missing from the API reference"
    assert (tmp_path / "site" / "python" / "index.html").exists()


def test_a_broken_reference_fails_the_build(tmp_path):
    # the same site, plus a page that names an API object that does not exist
    shutil.copytree(ROOT / "docs", tmp_path / "docs")
    shutil.copy(ROOT / "mkdocs.yml", tmp_path / "mkdocs.yml")
    (tmp_path / "reactive_lang").symlink_to(ROOT / "reactive_lang")
    page = tmp_path / "docs" / "reference.md"
    page.write_text(page.read_text() + "\nSee [the runner][reactive_lang.no_such_name].\n")
    res = _build(tmp_path / "mkdocs.yml", tmp_path / "site")
    assert res.returncode != 0 and "no_such_name" in res.stdout + res.stderr


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_every_python_block_of_the_tutorial_runs(tmp_path, monkeypatch):
    blocks = _python_blocks((ROOT / "docs" / "python.md").read_text())
    assert len(blocks) >= 6
    text = "\n".join(blocks)
    for call in ("rl.compile(", "rl.run(", "rl.sweep(", 'res.log["tcp_pos"]', "except rl.ProgramError"):
        assert call in text, call
    monkeypatch.chdir(tmp_path)  # the tutorial writes its figure into the working directory
    namespace: dict = {"__name__": "__tutorial__"}
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/python.md[block {i}]", "exec"), namespace)
    assert (tmp_path / "tcp_pos.png").stat().st_size > 1000
