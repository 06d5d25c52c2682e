"""Snapshots, checkpoints and atomic file writes.

A *snapshot* is what a run shows the outside world: named arrays (``x, v, m, u, rho, p`` ...)
plus a JSON ``meta`` entry, in one ``.npz`` file readable by plain ``numpy.load``.
A *checkpoint* is what a run needs to continue: arrays, scalars, nested dicts/lists of them and
``numpy.random.Generator`` objects, restored so that a restarted run is bitwise identical to an
uninterrupted one. Every file is written atomically (temporary file + ``os.replace``), so a run
killed mid-write leaves the previous file intact, never a truncated one.

Examples
--------
>>> import numpy as np, tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> p = save_snapshot(d / "snap", {"x": np.zeros((4, 2))}, {"t": 0.5})
>>> arrays, meta = load_snapshot(p)
>>> arrays["x"].shape, meta["t"], p.name
((4, 2), 0.5, 'snap.npz')
"""
from __future__ import annotations

import json
import os
import pathlib
from contextlib import contextmanager
from glob import escape as glob_escape

import numpy as np

__all__ = [
    "to_jsonable", "atomic_write_text", "atomic_path", "remove_stale_temporaries",
    "save_snapshot", "load_snapshot", "save_checkpoint", "load_checkpoint",
]

_META_KEY = "meta"
_MANIFEST_KEY = "__checkpoint__"
_CHECKPOINT_FORMAT = "meshless-checkpoint-1"
_BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")


def to_jsonable(obj, where="value"):
    """Convert ``obj`` to plain JSON types (dict with str keys, list, float, int, str, bool, None).

    numpy arrays become (nested) lists, numpy scalars Python scalars, tuples lists and
    ``pathlib.Path`` strings. Not an equation from a paper: the storage convention of
    :mod:`meshless.study` (case results) and of snapshot metadata.

    Parameters
    ----------
    obj : object
        The value to convert.
    where : str
        Name used in the error message (e.g. the key path of ``obj``).

    Returns
    -------
    object
        A value that ``json.dumps`` accepts.

    Raises
    ------
    TypeError
        If a value has no JSON form (complex numbers, arbitrary objects); the message names
        the key path.
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, float)) and not isinstance(obj, np.generic):
        return obj
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "biuf" or obj.dtype.kind in "US":
            return obj.tolist()
        raise TypeError(f"{where}: numpy array of dtype {obj.dtype} has no JSON form; "
                        "convert it to a float/int/str array first")
    if isinstance(obj, np.generic):
        if obj.dtype.kind in "biufUS":
            return obj.item()
        raise TypeError(f"{where}: numpy scalar of dtype {obj.dtype} has no JSON form")
    if isinstance(obj, pathlib.PurePath):
        return str(obj)
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            if isinstance(k, (np.integer, int)) and not isinstance(k, bool):
                k = str(int(k))
            if not isinstance(k, str):
                raise TypeError(f"{where}: dict key {k!r} is not a string; use str keys")
            out[k] = to_jsonable(v, f"{where}[{k!r}]")
        return out
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v, f"{where}[{i}]") for i, v in enumerate(obj)]
    raise TypeError(f"{where}: {type(obj).__name__} value {obj!r:.60} has no JSON form; "
                    "return lists, floats, ints, strings or numpy arrays")


def _pid_alive(pid):
    """True unless process ``pid`` certainly does not exist (so a live writer is never disturbed)."""
    if pid <= 0:
        return False
    if pid == os.getpid() or os.name == "nt":   # Windows: os.kill would terminate it
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError, OverflowError):
        return True     # exists but belongs to someone else, or cannot tell: keep its file
    return True


def remove_stale_temporaries(path):
    """Delete ``.NAME.tmpPID`` files of target ``path`` left by writers that no longer run.

    A process killed inside :func:`atomic_path` (SIGKILL, power loss) cannot remove its
    temporary file; the next atomic write of the same target removes it, provided process PID
    is not alive (a concurrent writer's file is left alone). Returns the removed paths.
    """
    path = pathlib.Path(path)
    prefix = f".{path.name}.tmp"
    removed = []
    try:
        candidates = list(path.parent.glob(f"{glob_escape(prefix)}*"))
    except OSError:
        return removed
    for f in candidates:
        tail = f.name[len(prefix):]
        if not tail.isdigit() or _pid_alive(int(tail)):
            continue
        try:
            f.unlink()
            removed.append(f)
        except OSError:
            pass
    return removed


@contextmanager
def atomic_path(path):
    """Yield a temporary path next to ``path``; on success move it onto ``path`` atomically.

    ``os.replace`` within one directory is atomic on POSIX and Windows, so readers see either
    the old file or the complete new one. On an exception the temporary file is removed; the
    temporaries of this target left by killed writers (whose PID is gone) are removed first
    (:func:`remove_stale_temporaries`).
    """
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_text(path, text):
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    path = pathlib.Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def _npz_path(path):
    path = pathlib.Path(path)
    return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")


def _read_path(what, path):
    """The file a loader reads: ``path`` as given when it exists, else ``path + ".npz"`` when
    that exists (the writers append the suffix), else ``path`` itself (reported missing).

    A directory, or an HDF5 file given to the checkpoint loader, is one ValueError that says
    what it is and names the file to give instead (issue 17: ``--restart DIR`` and
    ``--restart final.h5`` were reported as a missing ``DIR.npz`` / ``final.h5.npz``)."""
    path = pathlib.Path(path)
    if path.is_dir():
        hint = ""
        if what == "load_checkpoint":
            cand = path / "checkpoint.npz"
            hint = (f"; did you mean {cand}?" if cand.is_file() else
                    "; give the checkpoint file itself (meshless run writes OUT/checkpoint.npz)")
        else:
            found = sorted(path.glob("final.*")) + sorted(path.glob("snapshot_*"))
            hint = (f"; give a snapshot file in it, e.g. {found[0]}" if found else
                    "; give a snapshot file (.npz or .h5)")
        raise ValueError(f"{what}: {path} is a directory, not a file{hint}")
    if not path.exists():
        alt = path.with_name(path.name + ".npz")
        if path.suffix != ".npz" and alt.exists():
            return alt
    if what == "load_checkpoint" and path.is_file() and _is_h5(path):
        raise ValueError(f"load_checkpoint: {path} is an HDF5 file (a snapshot written with "
                         "--format h5), not a checkpoint; restart from the checkpoint.npz that "
                         "meshless run writes with --checkpoint-every")
    return path


def _write_npz(path, entries, compress):
    path = _npz_path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:  # file object: numpy appends no suffix
            (np.savez_compressed if compress else np.savez)(f, **entries)
    return path


def save_snapshot(path, arrays, meta=None, compress=False, format=None):
    """Write named arrays and a metadata dict to one ``.npz`` (or HDF5) file (atomic).

    Parameters
    ----------
    path : str or pathlib.Path
        Target file; ``.npz`` is appended when missing (``.h5`` for ``format="h5"``).
    arrays : dict of str -> array_like
        The arrays (e.g. ``x, v, m, u, rho, p``). The key ``"meta"`` is reserved.
    meta : dict, optional
        JSON-able metadata (time, scheme, kernel, parameters ...); numpy values are converted
        with :func:`to_jsonable`. Stored as a JSON string under the key ``"meta"``.
    compress : bool
        Use ``numpy.savez_compressed`` (gzip datasets in HDF5).
    format : {"npz", "h5"}, optional
        Default: ``"h5"`` when ``path`` ends in ``.h5`` / ``.hdf5``, else ``"npz"``. HDF5 needs
        the optional extra ``h5`` (h5py): one dataset per array and the JSON metadata in the
        file attribute ``meta``, readable by any HDF5 tool.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    ValueError
        If ``arrays`` uses the reserved key ``"meta"`` or holds object arrays, or for an unknown
        ``format``.
    ImportError
        ``format="h5"`` without h5py (the message names the extra).
    """
    fmt = _snapshot_format(path, format)
    if _META_KEY in arrays:
        raise ValueError(f"save_snapshot: the array name {_META_KEY!r} is reserved for the "
                         "metadata; rename that array")
    entries = {}
    for k, a in arrays.items():
        a = np.asarray(a)
        if a.dtype.hasobject:
            raise ValueError(f"save_snapshot: array {k!r} has object dtype; store numbers "
                             "or strings only")
        entries[k] = a
    meta_text = json.dumps(to_jsonable(meta or {}, "meta"), sort_keys=True)
    if fmt == "h5":
        return _write_h5(path, entries, meta_text, compress)
    entries[_META_KEY] = np.array(meta_text)
    return _write_npz(path, entries, compress)


_H5_SUFFIXES = (".h5", ".hdf5")
_H5_MAGIC = b"\x89HDF\r\n\x1a\n"


def _snapshot_format(path, format):
    if format is None:
        return "h5" if pathlib.Path(path).suffix.lower() in _H5_SUFFIXES else "npz"
    if format not in ("npz", "h5"):
        raise ValueError(f"snapshot format {format!r}: choose 'npz' or 'h5'")
    return format


def _h5py():
    try:
        import h5py
    except ImportError as exc:
        raise ImportError("HDF5 snapshots need h5py, which is not installed: pip install "
                          "'meshless[h5]' (or h5py), or write .npz snapshots (--format npz)") from exc
    return h5py


def _h5_path(path):
    path = pathlib.Path(path)
    return path if path.suffix.lower() in _H5_SUFFIXES else path.with_name(path.name + ".h5")


def _write_h5(path, entries, meta_text, compress):
    h5py = _h5py()
    path = _h5_path(path)
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs[_META_KEY] = meta_text
            f.attrs["format"] = "meshless-snapshot-1"
            for k, a in entries.items():
                text = a.dtype.kind == "U"
                if text:            # HDF5 has no UCS-4 strings: store UTF-8 bytes
                    a = np.char.encode(a, "utf-8")
                d = f.create_dataset(k, data=a, compression="gzip" if compress and a.ndim else None)
                if text:
                    d.attrs["utf8"] = True
    return path


def _is_h5(path):
    path = pathlib.Path(path)
    if path.suffix.lower() in _H5_SUFFIXES:
        return True
    try:
        with open(path, "rb") as f:
            return f.read(8) == _H5_MAGIC
    except OSError:
        return False


def _read_h5(path):
    h5py = _h5py()
    with h5py.File(path, "r") as f:
        arrays = {}
        for k in f.keys():
            a = np.asarray(f[k][()])
            arrays[k] = np.char.decode(a, "utf-8") if f[k].attrs.get("utf8", False) else a
        meta = json.loads(f.attrs.get(_META_KEY, "{}"))
    return arrays, meta


class _NotOurs(ValueError):
    """A readable file that is not what the loader expects (its message says so); not re-wrapped."""


def _unreadable(what, path, exc):
    """The one error for a file that cannot be read back: names the file, says why, and the fix."""
    if isinstance(exc, FileNotFoundError):
        detail = "no such file"
    elif isinstance(exc, IsADirectoryError):
        detail = "it is a directory"
    elif "pickle" in str(exc).lower():   # numpy's advice to load it unsafely would mislead
        detail = "not an .npz archive: numpy read its first bytes as a pickle, which it refuses"
    else:
        detail = f"{type(exc).__name__}: {str(exc)[:200]}"
    fix = ("restart from an earlier checkpoint, or run again without --restart"
           if what == "load_checkpoint" else "write it again")
    return ValueError(f"{what}: {path} is missing, truncated or corrupt ({detail}); {fix}")


def load_snapshot(path):
    """Read a file written by :func:`save_snapshot` (``.npz``, or HDF5 by suffix or signature).

    Returns
    -------
    arrays : dict of str -> numpy.ndarray
    meta : dict
        The decoded metadata (``{}`` when the file has none).

    Raises
    ------
    ValueError
        One error, naming the file, for a missing, truncated or corrupt file (whatever numpy,
        zipfile, zlib or json raised is in the message and in ``__cause__``).
    """
    path = _read_path("load_snapshot", path)
    h5 = _is_h5(path)
    if h5:
        _h5py()             # a missing h5py is an ImportError naming the extra, not "corrupt"
    try:
        if h5:
            arrays, meta = _read_h5(path)
        else:
            with np.load(path, allow_pickle=False) as f:
                arrays = {k: f[k] for k in f.files if k != _META_KEY}
                meta = json.loads(str(f[_META_KEY][()])) if _META_KEY in f.files else {}
        if not isinstance(meta, dict):
            raise TypeError(f"the meta entry holds a {type(meta).__name__}, not a dict")
    except Exception as exc:   # BadZipFile, EOFError, zlib.error, pickle refusal, JSON, KeyError...
        raise _unreadable("load_snapshot", path, exc) from exc
    return arrays, meta


# ---------------------------------------------------------------- checkpoints
# Every container is wrapped in a one-key dict naming its kind, so user dicts never collide
# with the markers. Arrays and numpy scalars go to the npz entries byte for byte; Python
# floats go through JSON, whose float repr round-trips exactly (including -0.0, nan, inf).

def _encode(obj, entries, where):
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, float)) and not isinstance(obj, np.generic):
        return obj
    if isinstance(obj, (np.ndarray, np.generic)):
        a = np.asarray(obj)
        if a.dtype.hasobject:
            raise ValueError(f"save_checkpoint: {where} has object dtype; checkpoints store "
                             "numeric or string arrays only")
        key = f"a{len(entries):05d}"
        entries[key] = a
        return {"ndarray" if isinstance(obj, np.ndarray) else "npscalar": key}
    if isinstance(obj, np.random.Generator):
        return {"generator": type(obj.bit_generator).__name__,
                "state": _encode(obj.bit_generator.state, entries, f"{where}.state")}
    if isinstance(obj, dict):
        for k in obj:
            if not isinstance(k, str):
                raise ValueError(f"save_checkpoint: {where} has key {k!r}; use str keys")
        return {"dict": {k: _encode(v, entries, f"{where}[{k!r}]") for k, v in obj.items()}}
    if isinstance(obj, (list, tuple)):
        kind = "list" if isinstance(obj, list) else "tuple"
        return {kind: [_encode(v, entries, f"{where}[{i}]") for i, v in enumerate(obj)]}
    raise ValueError(f"save_checkpoint: {where} is a {type(obj).__name__}; checkpoints hold "
                     "arrays, scalars, strings, None, dict/list/tuple of those and "
                     "numpy.random.Generator")


def _decode(node, f):
    if not isinstance(node, dict):
        return node
    if "generator" in node:
        name = node["generator"]
        if name not in _BIT_GENERATORS:
            raise ValueError(f"unknown bit generator {name!r}; expected one of {_BIT_GENERATORS}")
        bg = getattr(np.random, name)()
        bg.state = _decode(node["state"], f)
        return np.random.Generator(bg)
    if len(node) == 1:
        (kind, val), = node.items()
        if kind == "ndarray":
            return f[val]
        if kind == "npscalar":
            return f[val][()]
        if kind == "dict":
            return {k: _decode(v, f) for k, v in val.items()}
        if kind == "list":
            return [_decode(v, f) for v in val]
        if kind == "tuple":
            return tuple(_decode(v, f) for v in val)
    raise ValueError(f"unreadable manifest entry {node!r:.80}")


def save_checkpoint(path, state):
    """Write a run's full state so that :func:`load_checkpoint` restores it bitwise (atomic).

    Parameters
    ----------
    path : str or pathlib.Path
        Target file; ``.npz`` is appended when missing.
    state : dict
        str keys; values are numpy arrays (any shape, dtype and memory order kept byte for
        byte), numpy scalars (dtype kept), Python ``int/float/bool/str/None``,
        ``numpy.random.Generator`` (its ``bit_generator.state`` is stored, so the restored
        generator continues the same stream), and dict/list/tuple nestings of these.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    ValueError
        For a value of another type (the message names its key path) or non-str dict keys.
    """
    if not isinstance(state, dict):
        raise ValueError(f"save_checkpoint: state must be a dict, got {type(state).__name__}")
    entries = {}
    tree = _encode(state, entries, "state")
    manifest = {"format": _CHECKPOINT_FORMAT, "tree": tree}
    entries[_MANIFEST_KEY] = np.array(json.dumps(manifest))
    return _write_npz(path, entries, compress=False)


def load_checkpoint(path):
    """Read a checkpoint written by :func:`save_checkpoint`; returns the state dict.

    Raises
    ------
    ValueError
        If the file is missing, truncated or corrupt (one error naming the file, whatever
        numpy, zipfile, zlib or json raised: BadZipFile, EOFError, a pickle refusal, KeyError,
        FileNotFoundError ...), holds no checkpoint manifest (e.g. a snapshot), has another
        format version, or its manifest does not describe its entries.
    """
    path = _read_path("load_checkpoint", path)
    try:
        with np.load(path, allow_pickle=False) as f:
            if _MANIFEST_KEY not in f.files:
                raise _NotOurs(f"load_checkpoint: {path} has no {_MANIFEST_KEY!r} entry; it is "
                               "not a checkpoint written by meshless.io.save_checkpoint "
                               "(a snapshot, or a truncated or corrupt file)")
            manifest = json.loads(str(f[_MANIFEST_KEY][()]))
            if not isinstance(manifest, dict):
                raise TypeError(f"the manifest is a {type(manifest).__name__}, not a dict")
            if manifest.get("format") != _CHECKPOINT_FORMAT:
                raise _NotOurs(f"load_checkpoint: {path} has format {manifest.get('format')!r}, "
                               f"expected {_CHECKPOINT_FORMAT!r}")
            state = _decode(manifest["tree"], f)
        if not isinstance(state, dict):
            raise TypeError(f"the manifest tree decodes to a {type(state).__name__}, not a dict")
        return state
    except _NotOurs as exc:
        raise ValueError(str(exc)) from None
    except Exception as exc:   # BadZipFile, EOFError, zlib.error, pickle refusal, JSON, KeyError...
        raise _unreadable("load_checkpoint", path, exc) from exc
