"""docs/tutorial.md's Python blocks run as written, after its shell blocks.

The Rust test `tests/integration/tutorial.rs` runs the shell blocks and checks the figures; this
one runs them again in a scratch directory (with `$TECPIV_BIN` or this clone's release binary
first on the PATH) so that the Python blocks, in order and in one namespace, read the series
file those commands wrote.
"""

import os
import subprocess
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[2]
TUTORIAL = ROOT / "docs" / "tutorial.md"


def blocks(lang: str) -> list[str]:
    """The contents of every fenced block of `lang` in the tutorial, in order."""
    out, inside = [], False
    for line in TUTORIAL.read_text().splitlines():
        if not inside and line.strip() == f"```{lang}":
            inside = True
            out.append("")
        elif inside and line.strip() == "```":
            inside = False
        elif inside:
            out[-1] += line + "\n"
    assert not inside, f"an unclosed {lang} block in {TUTORIAL}"
    return out


def test_the_tutorials_python_blocks_read_the_series_its_commands_wrote(tmp_path, capsys):
    binary = Path(os.environ.get("TECPIV_BIN", ROOT / "target" / "release" / "tecpiv")).resolve()
    assert binary.is_file(), f"{binary}: build it first (cargo build --release) or set TECPIV_BIN"
    (tmp_path / "tests").symlink_to(ROOT / "tests")
    env = dict(os.environ, PATH=f"{binary.parent}{os.pathsep}{os.environ['PATH']}")
    shell = blocks("sh")
    assert shell, "the tutorial has no sh blocks"
    for block in shell:
        run = subprocess.run(
            ["bash", "-euo", "pipefail", "-c", block],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
        )
        assert run.returncode == 0, f"{block}\n{run.stderr}"

    python = blocks("python")
    assert len(python) >= 2, "the tutorial's xarray and pivpy blocks"
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        namespace: dict = {}
        for block in python:
            exec(compile(block, str(TUTORIAL), "exec"), namespace)
    finally:
        os.chdir(cwd)

    # The xarray block printed the last pair's frames and times: the shipped series' last two.
    printed = capsys.readouterr().out
    assert "Fuerteventura_000004.jpeg" in printed and "Fuerteventura_000005.jpeg" in printed
    last = namespace["last"]
    assert float(last.t) - float(last.t_a) == 1.0
    assert namespace["piv"].sizes["t"] == 5
