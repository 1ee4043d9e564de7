"""Files written all at once: a kill, an error or an interrupt in the middle of a write leaves the
file as it was, never half written (models, checkpoints, results files, database slices, caches)."""
from __future__ import annotations

import contextlib
import os
from typing import IO, Iterator


@contextlib.contextmanager
def atomic_write(path: str, mode: str = "wb", *, durable: bool = False) -> Iterator[IO]:
    """Open ``<path>.tmp<pid>`` beside ``path`` for writing and rename it over ``path`` once the block
    ends without an error; on an error or an interrupt the temp file is removed and ``path`` stays as
    it was. ``durable`` also flushes the data to the disk before the rename (checkpoints: a power cut
    keeps either the old one or the new one). A process killed mid-write leaves only its temp file,
    which names the file it was writing (``checkpoint.pt.tmp123``)."""
    path = os.fspath(path)
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        with open(tmp, mode) as f:
            yield f
            if durable:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise
