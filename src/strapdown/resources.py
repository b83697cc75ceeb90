"""Where the shipped recordings and assets live, installed or in a checkout.

``pip install .`` puts ``recordings/`` and ``assets/`` under
``<prefix>/share/strapdown/``; an editable install or a checkout uses the
top-level folders of the source tree.  ``STRAPDOWN_HOME`` overrides both.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["resource_dirs", "find_resource"]


def resource_dirs(kind: str) -> list[Path]:
    """Candidate folders for ``kind`` ("recordings" or "assets"), most specific first."""
    out: list[Path] = []
    env = os.environ.get("STRAPDOWN_HOME")
    if env:
        out.append(Path(env) / kind)
    out.append(Path(__file__).resolve().parents[2] / kind)  # src layout checkout / editable install
    out.append(Path(sys.prefix) / "share" / "strapdown" / kind)
    out.append(Path.cwd() / kind)
    return out


def find_resource(kind: str, name: str) -> Path:
    """Path of a shipped file, e.g. ``find_resource("recordings", "sled.mcap")``.

    Raises FileNotFoundError listing where it looked.
    """
    tried = []
    for d in resource_dirs(kind):
        p = d / name
        if p.is_file():
            return p
        tried.append(str(p))
    raise FileNotFoundError(f"{kind}/{name} not found; looked in: " + ", ".join(tried))
