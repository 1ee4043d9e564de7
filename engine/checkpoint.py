"""Training checkpoints: one file holding everything a killed run needs to continue exactly.

Written atomically (temp file + rename, so a kill never leaves half a checkpoint under the real name).
Never an arbitrary pickle, in either of the two encodings of the same payload:

- a learner whose state is numpy arrays and plain data (the n-tuple learners) is written as a zip of
  ``.npy`` arrays plus the payload as JSON (``checkpoint.json``, each array replaced by its name), read
  with ``allow_pickle=False``; torch is never imported for it (importing torch alone took 1.3 s of a
  15 s 2048 training run). A large float32 table is stored sparse (``engine.sparse``: ``NAME.mask.npy``
  and ``NAME.values.npy``, its fill and shape in the JSON) where that is smaller — version 2; version 1
  files, all arrays whole, still load;
- a state holding torch tensors (the MLP learners, their optimisers) is written by ``torch.save`` and
  read with ``torch.load(weights_only=True)``; numpy arrays in it are stored as tensors and come back
  as numpy arrays.

``load_checkpoint`` reads both, whichever the file is.
"""
from __future__ import annotations

import json
import os
import subprocess
from typing import Any

import numpy as np

from engine.files import atomic_write
from engine.sparse import pack_sparse, sparse_pays, unpack_sparse
from engine.value import ModelFileError, safe_torch_load

CHECKPOINT_FORMAT = "tdplay-checkpoint"
CHECKPOINT_VERSION = 2
READABLE_VERSIONS = (1, 2)


def _pack(obj: Any) -> Any:
    import torch
    if isinstance(obj, np.ndarray):
        return {"__ndarray__": torch.from_numpy(np.ascontiguousarray(obj))}
    if isinstance(obj, dict):
        return {str(k): _pack(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_pack(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _unpack(obj: Any) -> Any:
    if isinstance(obj, dict):
        if set(obj) == {"__ndarray__"}:
            return obj["__ndarray__"].numpy()
        return {k: _unpack(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_unpack(v) for v in obj]
    return obj


def git_revision() -> str:
    try:
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True,
                             text=True, timeout=5)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


_JSON_MEMBER = "checkpoint.json"


def _plain(obj: Any) -> bool:
    """True if ``obj`` is numpy arrays and JSON data only (no torch tensors): the numpy encoding fits."""
    if isinstance(obj, dict):
        return all(_plain(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return all(_plain(v) for v in obj)
    return obj is None or isinstance(obj, (np.ndarray, np.generic, bool, int, float, str))


def _to_json(obj: Any, arrays: dict[str, np.ndarray]) -> Any:
    """``obj`` with every array moved into ``arrays`` and replaced by ``{"__ndarray__": name}``."""
    if isinstance(obj, np.ndarray):
        name = f"a{len(arrays)}"
        arrays[name] = np.ascontiguousarray(obj)
        return {"__ndarray__": name}
    if isinstance(obj, dict):
        return {str(k): _to_json(v, arrays) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_to_json(v, arrays) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _from_json(obj: Any, arrays: Any) -> Any:
    if isinstance(obj, dict):
        if set(obj) == {"__ndarray__"}:
            return arrays[obj["__ndarray__"]]
        if set(obj) == {"__ndarray__", "fill", "shape"}:          # a table stored sparse
            name, shape = obj["__ndarray__"], tuple(obj["shape"])
            return unpack_sparse(arrays[f"{name}.mask"], arrays[f"{name}.values"], float(obj["fill"]),
                                 int(np.prod(shape))).reshape(shape)
        return {k: _from_json(v, arrays) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_from_json(v, arrays) for v in obj]
    return obj


def _write_numpy(f, payload: dict[str, Any]) -> None:
    import zipfile
    arrays: dict[str, np.ndarray] = {}
    header = _to_json(payload, arrays)
    members: dict[str, np.ndarray] = {}
    sparse: dict[str, dict[str, Any]] = {}
    for name, a in arrays.items():
        if sparse_pays(a):
            fill, mask, values = pack_sparse(a)
            if mask.nbytes + values.nbytes < a.nbytes:
                members[f"{name}.mask"], members[f"{name}.values"] = mask, values
                sparse[name] = {"fill": fill, "shape": list(a.shape)}
                continue
        members[name] = a
    if sparse:
        header = _mark_sparse(header, sparse)
    with zipfile.ZipFile(f, "w", zipfile.ZIP_STORED, allowZip64=True) as z:
        z.writestr(_JSON_MEMBER, json.dumps(header))
        for name, a in members.items():
            with z.open(f"{name}.npy", "w", force_zip64=True) as out:
                np.lib.format.write_array(out, a, allow_pickle=False)


def _mark_sparse(obj: Any, sparse: dict[str, dict[str, Any]]) -> Any:
    """The JSON header with each sparse array's reference given its fill and shape."""
    if isinstance(obj, dict):
        if set(obj) == {"__ndarray__"}:
            return {**obj, **sparse[obj["__ndarray__"]]} if obj["__ndarray__"] in sparse else obj
        return {k: _mark_sparse(v, sparse) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_mark_sparse(v, sparse) for v in obj]
    return obj


def _read_numpy(path: str) -> Any:
    """The payload of a numpy-encoded checkpoint, or None if ``path`` is not one (no JSON member)."""
    import zipfile
    try:
        z = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError):
        return None
    with z:
        names = z.namelist()
        if _JSON_MEMBER not in names:
            return None
        try:
            header = json.loads(z.read(_JSON_MEMBER))
            arrays = {}
            for name in names:
                if name.endswith(".npy"):
                    with z.open(name) as member:
                        arrays[name[:-4]] = np.lib.format.read_array(member, allow_pickle=False)
            return _from_json(header, arrays)
        except (zipfile.BadZipFile, KeyError, ValueError, OSError, EOFError) as e:
            raise ModelFileError(f"{path}: unreadable or corrupt checkpoint ({type(e).__name__})") from None


def save_checkpoint(path: str, *, game: str, encoder: str, games_played: int, chunks_done: int,
                    config: dict[str, Any], learner_state: dict[str, Any], extra: dict[str, Any] | None = None) -> None:
    payload = {
        "format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, "game": game, "encoder": encoder,
        "games_played": int(games_played), "chunks_done": int(chunks_done),
        "config": json.dumps(config, sort_keys=True), "git_revision": git_revision(),
        "learner": learner_state, "extra": json.dumps(extra or {}),
    }
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with atomic_write(path, durable=True) as f:
        if _plain(learner_state):
            _write_numpy(f, payload)
        else:
            import torch
            torch.save({**payload, "learner": _pack(learner_state)}, f)


def load_checkpoint(path: str, *, game: str | None = None, encoder: str | None = None) -> dict[str, Any]:
    """Read and validate a checkpoint; refuses foreign, truncated and other-game/encoder files clearly."""
    payload = _read_numpy(path) if os.path.isfile(path) else None
    numpy_file = payload is not None
    if not numpy_file:
        payload = safe_torch_load(path)
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise ModelFileError(f"{path}: not a tdplay training checkpoint")
    if payload.get("version") not in READABLE_VERSIONS:
        raise ModelFileError(f"{path}: checkpoint version {payload.get('version')} is not supported")
    if game is not None and payload["game"] != game:
        raise ModelFileError(f"{path}: checkpoint is for game {payload['game']!r}, not {game!r}")
    if encoder is not None and payload["encoder"] != encoder:
        raise ModelFileError(f"{path}: checkpoint uses encoder {payload['encoder']!r}, this learner uses {encoder!r}")
    payload = dict(payload)
    payload["config"] = json.loads(payload["config"])
    payload["extra"] = json.loads(payload["extra"])
    if not numpy_file:
        payload["learner"] = _unpack(payload["learner"])
    return payload
