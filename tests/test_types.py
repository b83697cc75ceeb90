"""All of src/strapdown type-checks: mypy with the configuration in pyproject.toml reports no error."""

from pathlib import Path

import mypy.api

ROOT = Path(__file__).resolve().parents[1]


def test_mypy_finds_no_error_in_the_configured_modules(monkeypatch):
    monkeypatch.chdir(ROOT)  # the configured files are relative to the checkout
    out, err, status = mypy.api.run(["--config-file", "pyproject.toml", "--cache-dir", ".mypy_cache"])
    assert status == 0, out + err
    # the configuration covers every module of the package, not a hand-picked subset
    n_modules = len(list((ROOT / "src" / "strapdown").rglob("*.py")))
    assert n_modules >= 90
    assert f"Success: no issues found in {n_modules} source files" in out
