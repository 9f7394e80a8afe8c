"""The README's two set-up commands exist, and CI runs the test one verbatim."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    first_screen = text[: text.index("## What it does")]
    blocks = re.findall(r"```bash\n(.*?)```", first_screen, re.S)
    return [line for block in blocks for line in block.splitlines()
            if line.strip() and not line.startswith("#")]


def test_two_commands_on_the_first_screen():
    commands = readme_commands()
    assert len(commands) == 2
    assert "pip install ." in commands[0] and "wholebody-cwc" in commands[0]
    assert "[test]" in commands[1] and "pytest" in commands[1]


def test_ci_runs_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text()
    assert readme_commands()[1] in ci


def test_tutorial_code_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = (ROOT / "docs" / "tutorial.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    exec(compile(code, "docs/tutorial.md", "exec"), {})
    assert (tmp_path / "plan.json").is_file()


def test_ruff_clean():
    import shutil
    import subprocess
    import sys

    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    result = subprocess.run([ruff, "check", "wholebody_cwc", "tests", "examples"], cwd=ROOT,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout[-3000:]


DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md"), ROOT / "examples" / "README.md",
               ROOT / "CHANGELOG.md"])


def _resolve(dotted: str):
    """Import the longest module prefix of ``wholebody_cwc.<dotted>``, then getattr the rest."""
    import importlib

    parts = ["wholebody_cwc", *dotted.split(".")]
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for name in parts[cut:]:
            obj = getattr(obj, name)
        return obj
    raise ModuleNotFoundError(dotted)


def test_formulation_map_names_real_functions():
    """Every `path` of the equation → function table resolves below wholebody_cwc."""
    text = (ROOT / "docs" / "formulation.md").read_text()
    table = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line][1:]
    paths = {p for line in table for p in re.findall(r"`([a-z_]+(?:\.[A-Za-z_]\w*)+)`",
                                                     line.split("|")[3])}
    assert len(paths) >= 20
    missing = []
    for path in sorted(paths):
        try:
            _resolve(path)
        except (AttributeError, ModuleNotFoundError):
            missing.append(path)
    assert not missing, f"docs/formulation.md names what does not exist: {missing}"


def test_paths_and_imports_in_docs_exist():
    """Files `wholebody_cwc/...py` and `from wholebody_cwc... import ...` lines in the docs and
    examples are real (the CHANGELOG's history of old paths excepted)."""
    bad = []
    for doc in [d for d in DOCS if d.name != "CHANGELOG.md"] + sorted(
        (ROOT / "examples").glob("*.py")
    ):
        text = doc.read_text()
        for path in re.findall(r"wholebody_cwc/[\w/]+\.py", text):
            if not (ROOT / path).is_file():
                bad.append(f"{doc.name}: {path}")
        for module, names in re.findall(r"from (wholebody_cwc[\w.]*) import ([\w, ]+)", text):
            for name in (n.strip() for n in names.split(",") if n.strip()):
                try:
                    _resolve(f"{module}.{name}".removeprefix("wholebody_cwc").lstrip("."))
                except (AttributeError, ModuleNotFoundError):
                    bad.append(f"{doc.name}: from {module} import {name}")
        for dotted in re.findall(r"`wholebody_cwc\.((?:[a-z_]+\.)*[A-Za-z_]\w*)", text):
            if dotted in ("plan", "footsteps", "com_region"):  # file-format names, not modules
                continue
            try:
                _resolve(dotted)
            except (AttributeError, ModuleNotFoundError):
                bad.append(f"{doc.name}: wholebody_cwc.{dotted}")
    assert not bad, bad


def _doc_blocks():
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for i, code in enumerate(re.findall(r"```python\n(.*?)```", doc.read_text(), re.S)):
            yield pytest.param(code, id=f"{doc.name}#{i}")


@pytest.mark.parametrize("code", list(_doc_blocks()))
def test_every_doc_code_block_runs(code, tmp_path):
    """Each ```python block of the README and docs/ runs as it stands, in a fresh folder.

    The folder holds only ``examples/`` (a link), as the repository root would for paths such as
    ``examples/tilted_stones.toml``.
    """
    import subprocess
    import sys

    (tmp_path / "examples").symlink_to(ROOT / "examples")

    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                            text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
