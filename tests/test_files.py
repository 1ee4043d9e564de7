"""engine.files.atomic_write: a file is replaced whole or not at all."""
from __future__ import annotations

import os

import pytest

from engine.files import atomic_write


def test_a_write_replaces_the_file_whole_or_leaves_it_as_it_was(tmp_path):
    path = tmp_path / "model.npz"
    path.write_bytes(b"old")
    with atomic_write(str(path), durable=True) as f:
        f.write(b"new")
        assert path.read_bytes() == b"old"            # nothing reaches the file before the block ends
    assert path.read_bytes() == b"new"
    for error in (ValueError("disk"), KeyboardInterrupt()):
        with pytest.raises(type(error)):
            with atomic_write(str(path), "w") as f:
                f.write("half")
                raise error
        assert path.read_bytes() == b"new"
        assert os.listdir(tmp_path) == ["model.npz"]   # the temp file went with the error
    with atomic_write(str(tmp_path / "fresh.json"), "w") as f:
        f.write("{}")
    assert (tmp_path / "fresh.json").read_text() == "{}"


def test_the_temp_file_names_what_it_was_writing(tmp_path):
    """A process killed mid-write leaves ``<name>.tmp<pid>``, which a resumed run recognises
    (the trainer removes ``*.pt.tmp*`` / ``*.npz.tmp*`` from its folder)."""
    path = tmp_path / "checkpoint.pt"
    with atomic_write(str(path)) as f:
        names = os.listdir(tmp_path)
        f.write(b"x")
    assert names == [f"checkpoint.pt.tmp{os.getpid()}"] and ".pt.tmp" in names[0]
