from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"


def pytest_addoption(parser):
    parser.addoption("--update-generated", action="store_true", default=False,
                     help="rewrite generated/ and the golden files from what the compiler produces today")


@pytest.fixture
def update_generated(request) -> bool:
    return request.config.getoption("--update-generated")


@pytest.fixture
def compile_text():
    """Compile a model given as text; the file name makes positions readable in failures."""
    import pogc

    def build(text: str, **overrides):
        return pogc.compile_source(text, "test.pog", overrides)
    return build
