"""Atomic file writes: a reader (or a crash) never sees half a file.

``with atomic_write(path, "wb") as f: ...`` writes to a temporary file in the target's
folder, flushes and fsyncs it, makes it world-readable (mkstemp files are private), and
``os.replace``s it over ``path``; on any exception the temporary file is removed and
``path`` keeps its old content.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO


@contextmanager
def atomic_write(path: str | Path, mode: str = "wb", *, suffix: str = ".tmp") -> Iterator[IO]:
    """Open a temporary sibling of ``path`` for writing; replace ``path`` with it on success."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
