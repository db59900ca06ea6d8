"""The README's 'Typical use' block, run as written on the LM-O sample: its dataset root, output folder and
model endpoint replaced by the sample, a temporary folder and a loopback model answering "yes"."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
from pathlib import Path

import pytest

from helpers_cli import BOPASK
from helpers_qa import serve_llm

README = Path(__file__).resolve().parent.parent / "README.md"


def typical_use() -> list[list[str]]:
    """The commands of the README's 'Typical use' block, each split as a shell would."""
    block = re.search(r"## Typical use\s+```bash\n(.*?)```", README.read_text(), re.S)
    assert block, "README.md has no 'Typical use' bash block"
    return [shlex.split(line) for line in block.group(1).splitlines() if line.startswith("bopask ")]


@pytest.fixture()
def endpoint():
    """A loopback chat endpoint answering "yes" to everything."""
    with serve_llm("yes") as url:
        yield url


@pytest.mark.slow
def test_typical_use_on_lmo(lmo_root: Path, tmp_path: Path, endpoint: str) -> None:
    commands = typical_use()
    assert [c[1] for c in commands] == ["info", "generate", "export", "predict", "score", "report"]
    out = tmp_path / "out"
    # The README's placeholders; the LM-O sample has a test split only.
    swap = {"/data/bop/hope": str(lmo_root), "val": "test", "http://127.0.0.1:8000/v1": endpoint}
    for cmd in commands:
        args = [swap.get(a, a).replace("out/hope", str(out)) for a in cmd[1:]]
        p = subprocess.run([*BOPASK, *args], capture_output=True, text=True, timeout=900, cwd=tmp_path)
        assert p.returncode == 0, (cmd, p.stderr[-2000:])
        assert "Traceback" not in p.stderr, cmd
    records = sum(len(f.read_text().splitlines()) for f in (out / "qa").glob("*.jsonl"))
    predictions = [json.loads(x) for x in (out / "predictions.jsonl").read_text().splitlines()]
    assert records > 0 and len(predictions) == records
    assert {p["prediction"] for p in predictions} == {"yes"}
    assert list((out / "export").rglob("*.json"))
    assert (out / "report" / "index.html").is_file()
