"""The README's Python, run as written (#48 item 2): its blocks, in order, saved as a script beside `models/`
and run in a fresh interpreter, as a new user who copies them runs them."""

from __future__ import annotations

import os
import re
import subprocess
import sys

from conftest import ROOT


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)


def test_the_readmes_python_runs_as_a_script(tmp_path):
    blocks = python_blocks()
    assert len(blocks) >= 2 and any("pogc.sweep" in block for block in blocks)
    script = tmp_path / "readme.py"
    # what each block's last names hold, printed, so that the run is seen to have done the work
    script.write_text("\n".join(blocks) + "\nif __name__ == '__main__':\n    print('states', len(engine.states), "
                                          "'rows', len(run.data), 'sweep', len(table.rows))\n")
    done = subprocess.run([sys.executable, str(script)], cwd=ROOT, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Traceback" not in done.stderr
    counts = done.stdout.split()
    assert counts[:1] == ["states"] and int(counts[1]) > 6 and int(counts[3]) > 100 and int(counts[5]) == 3
