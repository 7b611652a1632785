"""`generated/` holds the compiler's output for every model, and must equal what it writes today.

Refresh after a deliberate change with:  pytest tests/test_generated.py --update-generated
and review the diff.
"""

import pytest

import pogc
from conftest import MODELS, ROOT
from pogc.formats import FORMATS

GENERATED = ROOT / "generated"
EXTENSIONS = {"text": "txt", "latex": "tex", "json": "json"}
CASES = [(path.stem, fmt) for path in sorted(MODELS.glob("*.pog")) for fmt in FORMATS]


@pytest.mark.parametrize("stem,fmt", CASES, ids=[f"{s}-{f}" for s, f in CASES])
def test_generated_state_space_is_current(stem, fmt, update_generated):
    source = f"models/{stem}.pog"
    model = pogc.compile_source((ROOT / source).read_text(), source)
    produced = FORMATS[fmt](model)
    target = GENERATED / f"{stem}_state_space.{EXTENSIONS[fmt]}"
    if update_generated:
        GENERATED.mkdir(exist_ok=True)
        target.write_text(produced)
    assert target.exists(), f"{target} is missing: run pytest {__file__} --update-generated"
    assert target.read_text() == produced, f"{target} is stale: run pytest tests/test_generated.py --update-generated"


def test_output_does_not_depend_on_hash_seed():
    """The same bytes under different PYTHONHASHSEEDs (sets and dicts iterate differently)."""
    import subprocess
    import sys
    script = ("import pogc, pogc.formats as f; m = pogc.load('models/engine.pog', n=3); "
              "print(f.to_text(m) + f.to_latex(m) + f.to_json(m))")
    outputs = {subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, check=True,
                              env={"PYTHONHASHSEED": seed, "PATH": ""}).stdout for seed in ("0", "1", "12345")}
    assert len(outputs) == 1
