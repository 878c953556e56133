"""Whether a result file is the one that was written: HDF5's own Fletcher32 checksum on every
numeric array (checked by the library on each read of its data, by any reader), and two SHA-256
kept as attributes: ``checksum_metadata``, of the attributes, the names of the joints and
actuators and every variable's dimensions, shape and attributes, and ``checksum_arrays``, of the
numeric arrays' values. The last covers what Fletcher32 cannot: damage to a chunk's address in
the file reads as the fill value (NaN), unchecked. A file that fails any of them,
cannot be opened or lacks a field that readers need is a ``DamagedResult``.

Files written before the checksums (legmodel 0.9.3 and earlier) have neither and still load:
the checks they can have (it opens, it has its fields, its JSON attributes decode) still apply.
"""

from __future__ import annotations

import gc
import hashlib
import json
import sys
import threading
import traceback
from pathlib import Path

import numpy as np
import xarray as xr

__all__ = ["CHECKSUMS", "JSON_ATTRS", "DamagedResult", "arrays_checksum", "checked", "checksums", "damage_of",
           "discard_quietly", "encoding", "metadata_checksum"]

#: The attributes holding the SHA-256 (hex) of the metadata and of the numeric arrays.
CHECKSUMS = ("checksum_metadata", "checksum_arrays")
#: Attributes stored as JSON text.
JSON_ATTRS = ("stages", "verification", "weights", "settings", "tasks", "starts", "spec")
#: What every reader of a result needs: the summary entry is made of these.
REQUIRED_ATTRS = ("configuration", "converged", "status", "stages", "verification")
REQUIRED_VARIABLES = ("k", "n", "actuator")


_QUIET = threading.Lock()


class DamagedResult(ValueError):
    """A result file that cannot be trusted: ``reason`` says why, in a few words."""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path, self.reason = Path(path), reason
        super().__init__(f"damaged result {self.path.name} ({reason})")


def encoding(ds: xr.Dataset) -> dict[str, dict]:
    """Fletcher32 on every numeric variable and coordinate (HDF5 cannot filter the text ones: the
    metadata checksum covers those). Lossless: it adds 4 bytes per chunk, no number changes."""
    return {name: {"fletcher32": True} for name, v in ds.variables.items() if v.dtype.kind in "biuf"}

def _plain(value: object) -> object:
    """An attribute as JSON, the same whether read from a Dataset in memory or from its file."""
    if isinstance(value, str):
        return value
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    a = np.asarray(value)
    return (a.astype(np.int64) if a.dtype.kind == "b" else a).tolist()

def metadata_checksum(ds: xr.Dataset) -> str:
    """SHA-256 of the metadata: every attribute but the checksum, and each variable's dimensions,
    shape, attributes and (for text ones) values, in a fixed order."""
    variables = {}
    for name, v in ds.variables.items():
        entry = {"dims": list(v.dims), "shape": list(v.shape), "attrs": {k: _plain(x) for k, x in v.attrs.items()}}
        if v.dtype.kind not in "biufc":
            entry["values"] = [str(x) for x in np.asarray(v.values).ravel()]
        variables[str(name)] = entry
    attrs = {k: _plain(x) for k, x in ds.attrs.items() if k not in CHECKSUMS}
    text = json.dumps({"attrs": attrs, "variables": variables}, sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()

def damage_of(error: BaseException) -> str:
    """The few words a reader is told about a file HDF5 refused."""
    text = str(error).strip("'\"").splitlines()[0] if str(error) else type(error).__name__
    if "filter returned failure" in text:
        return "Fletcher32 checksum of its arrays failed"  # HDF5's, of a chunk
    if "truncated file" in text:
        return "truncated"
    if "file signature not found" in text:
        return "not an HDF5 file"
    return f"cannot be read: {text[:100]}"

def discard_quietly(error: BaseException) -> None:
    """Free what a failed open left in ``error``'s frames without a word: h5netcdf's half-made
    File cannot close when collected, and says so as an "Exception ignored" traceback on stderr."""
    with _QUIET:  # one swap at a time: two threads interleaved could leave the silent hook in place
        hook = sys.unraisablehook
        sys.unraisablehook = lambda _: None
        try:
            traceback.clear_frames(error.__traceback__)
            error.__traceback__ = None
            gc.collect()
        finally:
            sys.unraisablehook = hook

def arrays_checksum(ds: xr.Dataset) -> str:
    """SHA-256 of every numeric variable's name, type, shape and values (little-endian; one NaN
    for all), in the order of their names."""
    h = hashlib.sha256()
    for name in sorted(str(n) for n in ds.variables):
        a = np.asarray(ds.variables[name].values)
        if a.dtype.kind not in "biuf":
            continue
        a = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))
        if a.dtype.kind == "f":
            a = np.where(np.isnan(a), np.nan, a).astype(a.dtype)
        h.update(f"{name}:{a.dtype.str}:{a.shape}:".encode())
        h.update(a.tobytes())
    return h.hexdigest()

def checksums(ds: xr.Dataset) -> dict[str, str]:
    """The checksum attributes a file of ``ds`` carries."""
    return dict(zip(CHECKSUMS, (metadata_checksum(ds), arrays_checksum(ds)), strict=True))

def checked(ds: xr.Dataset, path: str | Path, loaded: bool) -> dict:
    """The JSON attributes of an opened result file, decoded, once it passed its checksums (when
    it has them; the arrays' only when ``loaded``) and has every field readers need; else
    ``DamagedResult``."""
    meta, arrays = (ds.attrs.get(k) for k in CHECKSUMS)
    if meta is not None and meta != metadata_checksum(ds):
        raise DamagedResult(path, "checksum of its metadata failed")
    if loaded and arrays is not None and arrays != arrays_checksum(ds):
        raise DamagedResult(path, "checksum of its arrays failed")
    missing = [*(k for k in REQUIRED_ATTRS if k not in ds.attrs), *(v for v in REQUIRED_VARIABLES if v not in ds)]
    if missing:
        raise DamagedResult(path, f"lacks {', '.join(missing)}")
    decoded = {}
    for key in JSON_ATTRS:
        if isinstance(ds.attrs.get(key), str):
            try:
                decoded[key] = json.loads(ds.attrs[key])
            except ValueError:
                raise DamagedResult(path, f"attribute {key} is not JSON") from None
    return decoded
