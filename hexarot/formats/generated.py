"""Where a reader puts the URDF it generates from a user's file (Extended URDF swaps, MJCF
trees): a cache folder of hexarot's, never beside the user's file.

``$HEXAROT_CACHE_DIR/generated`` when the variable is set, else the user's cache directory
(``platformdirs.user_cache_dir("hexarot")/generated``; ``~/.cache/hexarot/generated`` on
Linux). Each source gets its own subfolder, named by a hash of its absolute path and of the
text generated, so two files of one name do not collide and a regenerated file replaces
nothing another mechanism still uses.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from ..errors import OutputError

__all__ = ["generated_dir", "generated_path"]


def generated_dir() -> Path:
    """The folder generated URDFs go to (see the module docstring)."""
    env = os.environ.get("HEXAROT_CACHE_DIR")
    if env:
        return Path(env) / "generated"
    import platformdirs

    return Path(platformdirs.user_cache_dir("hexarot", appauthor=False)) / "generated"


def generated_path(source: Path, suffix: str, text: str) -> Path:
    """The path for the ``text`` generated from ``source`` (``<stem><suffix>`` in a subfolder
    of :func:`generated_dir` named by a hash of the source's path and of the text)."""
    key = hashlib.sha256(f"{Path(source).resolve()}\0{text}".encode()).hexdigest()[:16]
    folder = generated_dir() / key
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot write the generated URDF under {folder}: "
                          f"{exc.strerror or exc}; set HEXAROT_CACHE_DIR, or pass the output "
                          "path") from None
    return folder / f"{Path(source).stem}{suffix}"
