"""The documentation: the site builds in strict mode (a broken API reference or link fails),
and every Python block of the task pages (docs/guide/*.md) runs as written."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
GUIDE = sorted((ROOT / "docs" / "guide").glob("*.md"))
BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def _mkdocs() -> list[str] | None:
    try:
        import mkdocs  # noqa: F401
        import mkdocstrings  # noqa: F401
    except ImportError:
        return None
    return [sys.executable, "-m", "mkdocs"]


@pytest.mark.slow  # ~20 s: CI runs it (the whole suite); the quick subset leaves it out
def test_the_site_builds_in_strict_mode(tmp_path):
    cmd = _mkdocs()
    if cmd is None:
        pytest.skip('mkdocs / mkdocstrings not installed: pip install -e ".[docs]"')
    p = subprocess.run(cmd + ["build", "--strict", "--site-dir", str(tmp_path / "site")],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-4000:]
    site = tmp_path / "site"
    for page in ("index.html", "api/uamqp/index.html", "guide/qp_limits/index.html"):
        assert (site / page).is_file(), page
    api = (site / "api" / "uamqp" / "index.html").read_text(encoding="utf-8")
    import uamqp

    missing = [n for n in uamqp.__all__ if n != "__version__" and f'id="uamqp.{n}"' not in api]
    assert missing == [], f"public names without an API entry: {missing}"


def test_every_task_page_is_in_the_nav_and_has_code():
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    assert len(GUIDE) == 5
    for page in GUIDE:
        assert f"guide/{page.name}" in nav, page.name
        assert BLOCK.findall(page.read_text(encoding="utf-8")), f"{page.name}: no python block"


@pytest.mark.parametrize("page", GUIDE, ids=lambda p: p.stem)
def test_the_code_of_a_task_page_runs(page, tmp_path, monkeypatch, capsys):
    """The page's blocks, in order, in one namespace, in an empty working directory."""
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": f"docs_guide_{page.stem}"}
    for i, code in enumerate(BLOCK.findall(page.read_text(encoding="utf-8")), 1):
        exec(compile(code, f"{page.name}[block {i}]", "exec"), namespace)
    assert capsys.readouterr().out.strip()  # each page prints what it shows


def test_the_docs_extra_names_what_the_site_needs():
    tomllib = pytest.importorskip("tomllib", reason="tomllib is Python >= 3.11")
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    assert {d.split(">")[0] for d in extras["docs"]} == {
        "mkdocs", "mkdocs-material", "mkdocstrings-python"}


def test_ci_installs_and_runs_what_the_readme_says():
    """The README's test line and .ci/run install the same extras (docs among them, so CI
    builds the site) and run the same pytest command."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    extras = re.compile(r'pip install (?:-q )?-e "\.\[([a-z,]+)\]"')
    line = next(ln for ln in readme.splitlines() if "pytest" in ln and "pip install" in ln)
    assert extras.search(line).group(1) == extras.search(ci).group(1)
    assert "docs" in extras.search(ci).group(1).split(",")
    assert line.rsplit("&& ", 1)[1].strip() in ci.splitlines()
