"""Where a reader puts the URDF it generates from a user's file (Extended URDF swaps, MJCF
trees): a cache folder of hexarot's, never beside the user's file.

``$HEXAROT_CACHE_DIR/generated`` when the variable is set, else the user's cache directory
(``platformdirs.user_cache_dir("hexarot")/generated``; ``~/.cache/hexarot/generated`` on
Linux). Each source gets its own subfolder, named by a hash of its absolute path and of the
text generated, so two files of one name do not collide and a regenerated file replaces
nothing another mechanism still uses: a file already there holds that very text, and is not
written again.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from ..errors import OutputError

__all__ = ["generated_dir", "generated_path", "write_generated_urdf"]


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


def write_generated_urdf(root: ET.Element, source: Path, suffix: str,
                         out: str | Path | None = None) -> Path:
    """Write the URDF tree ``root`` generated from ``source`` to ``out``, or by default to
    :func:`generated_path` (skipped when that file exists: its folder is named by a hash of
    this very text); returns the resolved path."""
    ET.indent(root, space="  ")
    text = '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    if out is not None:
        return _atomic_write(Path(out), text).resolve()
    path = generated_path(source, suffix, text)
    if not path.is_file():
        _atomic_write(path, text)
    return path.resolve()


def _atomic_write(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file: nothing half written."""
    if path.is_dir():
        raise OutputError(f"{path} is a folder: give the name of the file to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        # mkstemp makes the file private (0600): give it the mode a plain open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
