"""Durable campaign results: ``DIR/results.parquet`` (a dataset of part files) and ``DIR/manifest.json``.

* **Parts.** Finished runs are appended in chunks, each chunk one Parquet file
  ``results.parquet/part-NNNNNN-<pid>.parquet`` written under a hidden temporary name and
  renamed (atomic on POSIX), so a kill at any moment leaves complete parts only; a hidden
  ``.part-*.tmp`` left by a kill is ignored by readers (pyarrow skips dot-files) and removed by
  the next ``--resume``. ``pandas.read_parquet(DIR / "results.parquet")`` reads the whole
  dataset; :func:`read_results` also de-duplicates by ``run_id`` (a run finished twice, which a
  kill between writing a part and stopping cannot cause but a hand-copied part could).
* **Manifest.** The spec text, its SHA-256, the number of runs, the package versions, the start
  time and the manifest's ``format`` (:data:`MANIFEST_FORMAT`), written atomically before the
  first run. ``--resume`` refuses a DIR whose manifest holds another spec or another format;
  :func:`read_manifest` checks one for ``shipgnc summarize``.
* **Lock.** ``DIR/.lock`` held with an exclusive, non-blocking ``fcntl.flock`` for the whole
  campaign: a second campaign into the same DIR is refused at once (the lock dies with its
  process, so a killed campaign never leaves DIR locked).
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
import time
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from shipgnc.core.params import short_repr
from shipgnc.core.result import atomic_write, atomic_write_text, read_text_file

RESULTS = "results.parquet"
MANIFEST = "manifest.json"
#: the manifest layout this version writes and reads (a manifest without the key is format 1,
#: the layout written before the key was added)
MANIFEST_FORMAT = 1


def _foreign_format(manifest: dict) -> bool:
    """True when ``manifest`` (a JSON object) is of another layout than :data:`MANIFEST_FORMAT`."""
    fmt = manifest.get("format", 1)
    return isinstance(fmt, bool) or fmt != MANIFEST_FORMAT


class StoreError(ValueError):
    """A campaign directory that cannot be used as asked (in use, another spec, not empty)."""


def spec_hash(text: str) -> str:
    """SHA-256 (hex) of a spec's text."""
    return hashlib.sha256(text.encode()).hexdigest()


def _column(values: list):
    """One column of plain values as an array Parquet stores with a single type."""
    present = [v for v in values if v is not None]
    if present and all(isinstance(v, (bool, np.bool_)) for v in present):
        return np.array([bool(v) if v is not None else False for v in values])
    if all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in present) \
            and len(present) == len(values) and present:
        return np.array(values, dtype=np.int64)
    if all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
           for v in present):
        return np.array([np.nan if v is None else float(v) for v in values], dtype=float)
    return np.array([None if v is None else (v if isinstance(v, str) else json.dumps(v, default=repr))
                     for v in values], dtype=object)


def rows_frame(rows: Sequence[dict]):
    """A DataFrame of result rows with one plain type a column (floats, bools or strings)."""
    import pandas as pd
    keys: dict[str, None] = {}   # ordered set: first appearance order
    for row in rows:
        keys.update(dict.fromkeys(row))
    return pd.DataFrame({k: _column([row.get(k) for row in rows]) for k in keys})


class ResultStore:
    """The results of one campaign in ``directory`` (see the module docstring).

    Parameters
    ----------
    directory : path
        The campaign directory (created if missing).
    spec_text : str
        The spec the campaign runs (its hash goes into the manifest).
    resume : bool
        Continue the campaign already in ``directory`` (same spec); without it a directory that
        already holds results is refused, and with it a directory without a manifest.
    run_ids : iterable of str, optional
        The spec's runs: a stored run of another (a foreign part) is refused when resuming.
    """

    def __init__(self, directory, spec_text: str, *, resume: bool = False, n_runs: int = 0,
                 versions: dict | None = None, run_ids: Iterable[str] | None = None):
        self.dir = Path(directory)
        self.parts = self.dir / RESULTS
        self.spec_text, self.hash = spec_text, spec_hash(spec_text)
        self.resume, self.n_runs, self.versions = resume, int(n_runs), dict(versions or {})
        self.run_ids = None if run_ids is None else frozenset(run_ids)
        self._lock = None
        self._seq = 0
        self._finished: dict[str, Path] = {}

    # --- opening and closing --------------------------------------------------------------
    def open(self) -> "ResultStore":
        """Take the lock, check the directory against the spec, write the manifest."""
        if self.dir.exists() and not self.dir.is_dir():
            raise StoreError(f"--out: {self.dir} exists and is not a directory")
        if self.dir.is_symlink() and not self.dir.exists():
            raise StoreError(f"--out: {self.dir} is a symbolic link to a missing target")
        # what this call creates is removed again if the directory is refused (nothing left behind)
        created = [p for p in (self.dir, *self.dir.parents) if not os.path.lexists(p)]
        lock_path = self.dir / ".lock"
        new_lock = not os.path.lexists(lock_path)
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            lock = open(lock_path, "a+")
        except OSError as exc:
            self._remove_created(created, None)
            raise StoreError(f"--out: {self.dir} cannot be created or written "
                             f"({exc.strerror or type(exc).__name__})") from None
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.seek(0)
            holder = lock.read().strip() or "?"
            lock.close()
            raise StoreError(f"--out: {self.dir} is in use by another campaign (pid {holder}); "
                             "wait for it or choose another directory") from None
        except OSError as exc:   # a file system without locks
            lock.close()
            self._remove_created(created, lock_path if new_lock else None)
            raise StoreError(f"--out: {self.dir} cannot be locked ({exc.strerror or type(exc).__name__})") from None
        lock.seek(0)
        lock.truncate()
        lock.write(str(os.getpid()))
        lock.flush()
        self._lock = lock
        try:
            self._check_and_write_manifest()
        except (StoreError, OSError) as exc:   # refused: the directory as it was
            self.close()
            self._remove_created(created, lock_path if new_lock else None)
            if isinstance(exc, StoreError):
                raise
            raise StoreError(f"--out: {self.dir} cannot be written ({exc.strerror or type(exc).__name__})") from None
        except BaseException:
            self.close()
            raise
        return self

    @staticmethod
    def _remove_created(created: list, lock_path) -> None:
        """Undo a refused open: the lock file and the directories this call created (if empty)."""
        if lock_path is not None:
            try:
                lock_path.unlink()
            except OSError:
                pass
        for path in created:   # deepest first
            try:
                path.rmdir()
            except OSError:
                break

    def _check_and_write_manifest(self) -> None:
        manifest = self.dir / MANIFEST
        has_parts = self.parts.is_dir() and any(self.parts.glob("part-*.parquet"))
        if manifest.is_file():
            try:
                old = json.loads(manifest.read_text(encoding="utf-8"))
            except (OSError, ValueError, RecursionError) as exc:   # not "another spec": not a manifest at all
                raise StoreError(f"--out: {manifest} is not a readable campaign manifest "
                                 f"({type(exc).__name__}); choose another directory") from None
            if not isinstance(old, dict):
                raise StoreError(f"--out: {manifest} is not a campaign manifest (a JSON object); "
                                 "choose another directory")
            if _foreign_format(old):
                raise StoreError(f"--out: {manifest}: format {short_repr(old.get('format'))} is not a manifest "
                                 f"format this shipgnc reads ({MANIFEST_FORMAT}); choose another directory")
            if not self.resume:
                raise StoreError(f"--out: {self.dir} already holds a campaign; add --resume to continue it "
                                 "or choose another directory")
            try:   # the checks of `shipgnc summarize` (runs a count, spec_sha256 its spec's ...)
                read_manifest(self.dir)
            except StoreError as exc:
                raise StoreError(f"--resume: {exc}") from None
            if old.get("spec_sha256") != self.hash:
                raise StoreError(f"--resume: {self.dir} holds a campaign of another spec "
                                 f"(sha256 {str(old.get('spec_sha256'))[:12]}..., this spec {self.hash[:12]}...)")
        elif has_parts:
            raise StoreError(f"--out: {self.dir} holds results without a manifest; choose another directory")
        elif self.resume:
            raise StoreError(f"--resume: {self.dir} holds no campaign ({MANIFEST} missing): nothing to resume; "
                             "leave out --resume to start one")
        if os.path.lexists(self.parts) and not self.parts.is_dir():
            raise StoreError(f"--out: {self.parts} exists and is not a directory; choose another directory")
        # every part checked (name, readable, columns, run_ids of this spec) before anything changes
        existing = sorted(self.parts.glob("part-*.parquet")) if self.parts.is_dir() else []
        seqs, self._finished = [], {}
        for part in existing:
            match = _PART_NAME.fullmatch(part.name)
            if match is None:
                raise StoreError(f"--resume: {part}: not a part name a campaign writes "
                                 "(part-NNNNNN-PID.parquet); move it away")
            seqs.append(int(match.group(1)))
            for rid in _part_run_ids(part):
                self._finished.setdefault(rid, part)
        if self.run_ids is not None:
            foreign = [rid for rid in self._finished if rid not in self.run_ids]
            if foreign:
                raise StoreError(f"--resume: {self._finished[foreign[0]]}: holds {len(foreign)} run_id not of this "
                                 f"spec (e.g. {foreign[0]!r}); parts of another campaign are mixed in")
        self.parts.mkdir(exist_ok=True)
        for stale in self.parts.glob(".part-*"):  # a part being written when a campaign was killed
            stale.unlink(missing_ok=True)
        self._seq = 1 + max(seqs or [0])
        if not manifest.is_file():
            atomic_write_text(manifest, json.dumps({
                "format": MANIFEST_FORMAT, "spec": self.spec_text, "spec_sha256": self.hash, "runs": self.n_runs,
                "versions": self.versions, "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "results": RESULTS}, indent=2) + "\n")

    def close(self) -> None:
        """Release the lock."""
        if self._lock is not None:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()
            self._lock = None

    def __enter__(self):
        return self.open()

    def __exit__(self, *exc):
        self.close()

    # --- reading and writing ----------------------------------------------------------------
    def finished_ids(self) -> set[str]:
        """``run_id`` of every run stored when the store was opened (each part checked then)."""
        return set(self._finished)

    def append(self, rows: Sequence[dict]) -> Path | None:
        """Write ``rows`` as one new part (atomically); returns its path."""
        if not rows:
            return None
        import pyarrow as pa
        import pyarrow.parquet as pq
        table = pa.Table.from_pandas(rows_frame(rows), preserve_index=False)
        path = self.parts / f"part-{self._seq:06d}-{os.getpid()}.parquet"
        self._seq += 1
        atomic_write(path, lambda tmp: pq.write_table(table, tmp))
        return path


#: columns every results part has (a row of campaign_runner: its run_id and its outcome)
PART_COLUMNS = ("run_id", "status")
#: the name of a part :meth:`ResultStore.append` writes: sequence number and writer's pid
_PART_NAME = re.compile(r"part-(\d{6,})-(\d+)\.parquet")


def _part_run_ids(part: Path) -> list:
    """The run_id column of one part; a StoreError naming the part unless it is a readable
    Parquet file with the :data:`PART_COLUMNS`."""
    import pyarrow.parquet as pq
    if not part.is_file():
        raise StoreError(f"--resume: {part}: not a file (a results part is one Parquet file)")
    try:
        names = pq.read_schema(part).names
        missing = [c for c in PART_COLUMNS if c not in names]
        if missing:
            raise StoreError(f"--resume: {part}: not a campaign results part (no column {', '.join(missing)})")
        return pq.read_table(part, columns=["run_id"]).column("run_id").to_pylist()
    except StoreError:
        raise
    except Exception as exc:   # pyarrow's ArrowInvalid, OSError ...: damaged or not Parquet
        raise StoreError(f"--resume: {part}: not a readable Parquet part ({type(exc).__name__}); "
                         "move it away") from None


def read_results(directory, columns: Iterable[str] | None = None):
    """The rows of the campaign in ``directory`` as one DataFrame, one row a ``run_id``.

    Parameters
    ----------
    directory : path
        A campaign directory (with ``results.parquet``) or the ``results.parquet`` folder.
    columns : iterable of str, optional
        Read only these columns.
    """
    import pandas as pd
    import pyarrow.parquet as pq
    root = Path(directory)
    parts_dir = root / RESULTS if (root / RESULTS).is_dir() else root
    parts = sorted(parts_dir.glob("part-*.parquet"))
    if not parts:
        raise ValueError(f"{directory}: no campaign results (expected {RESULTS}/part-*.parquet)")
    frames = []
    for p in parts:
        part = pq.read_table(p, columns=list(columns) if columns else None).to_pandas()
        # every part a campaign writes has a run_id and boolean outcomes; anything else is not one
        missing = [c for c in PART_COLUMNS if (columns is None or c in columns) and c not in part]
        if missing:
            raise ValueError(f"{p}: not a campaign results part (no column {', '.join(missing)})")
        for c in ("success", "arrived", "collided"):
            if c in part and part[c].dtype != bool and not part[c].dropna().map(type).eq(bool).all():
                raise ValueError(f"{p}: column {c} holds {part[c].dtype} values; a campaign writes true/false")
        frames.append(part)
    frame = pd.concat(frames, ignore_index=True, sort=False)
    if "run_id" in frame:
        frame = frame.drop_duplicates("run_id", keep="first").reset_index(drop=True)
    if frame.empty:
        raise ValueError(f"{directory}: the campaign results hold no runs")
    return frame


def _campaign_root(directory) -> Path:
    """The campaign directory of ``directory`` (itself, or the parent of a results.parquet folder)."""
    root = Path(directory)
    return root.parent if root.name == RESULTS and not (root / RESULTS).is_dir() else root


def read_manifest(directory) -> dict | None:
    """The checked manifest of the campaign in ``directory``, or None if it has none.

    A manifest that is there but cannot be trusted is a :class:`StoreError` naming the file and
    the field: unreadable, not a JSON object, another ``format`` than :data:`MANIFEST_FORMAT`,
    ``spec`` not text, ``spec_sha256`` not the SHA-256 of ``spec`` (edited or damaged), ``runs``
    not a count, ``results`` naming another folder than ``results.parquet``.
    """
    path = _campaign_root(directory) / MANIFEST
    if not os.path.lexists(path):
        return None
    try:
        data = json.loads(read_text_file(path, "campaign manifest"))
    except FileNotFoundError as exc:   # a folder, a dangling link, a device under that name
        raise StoreError(str(exc)) from None
    except RecursionError:
        raise StoreError(f"{path}: not a campaign manifest (JSON nested too deeply)") from None
    except json.JSONDecodeError as exc:
        raise StoreError(f"{path}: not a campaign manifest (invalid JSON: {exc.msg} at line {exc.lineno})") from None
    if not isinstance(data, dict):
        raise StoreError(f"{path}: not a campaign manifest (a JSON object), got a JSON {type(data).__name__}")
    if _foreign_format(data):
        raise StoreError(f"{path}: format: {short_repr(data.get('format', 1))} is not a manifest format this "
                         f"shipgnc reads ({MANIFEST_FORMAT})")
    spec = data.get("spec")
    if not isinstance(spec, str):
        raise StoreError(f"{path}: spec: expected the campaign's spec text, got {short_repr(spec)}")
    if "spec_sha256" not in data:
        raise StoreError(f"{path}: spec_sha256: missing (the SHA-256 of its spec)")
    if data.get("spec_sha256") != spec_hash(spec):
        raise StoreError(f"{path}: spec_sha256: {short_repr(data.get('spec_sha256'))} is not the SHA-256 of "
                         f"its spec ({spec_hash(spec)[:12]}...); the manifest was edited or damaged")
    runs = data.get("runs")
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 0:
        raise StoreError(f"{path}: runs: expected the number of runs (an integer >= 0), got {short_repr(runs)}")
    if data.get("results", RESULTS) != RESULTS:
        raise StoreError(f"{path}: results: {short_repr(data.get('results'))} is not {RESULTS!r}")
    return data


def manifest_notes(directory, manifest: dict | None, frame) -> list[str]:
    """One-line warnings about ``frame`` (the :func:`read_results` of ``directory``) against its
    manifest: none, or an unfinished campaign. More distinct runs than the manifest's ``runs``
    (parts of another campaign mixed in) is a :class:`StoreError`. ``runs = 0`` (a store opened
    without a count) checks nothing."""
    path = _campaign_root(directory) / MANIFEST
    if manifest is None:
        return [f"{path} is missing: the results are summarised without a spec to check them against "
                "(a results directory copied without its manifest?)"]
    n, runs = len(frame), manifest["runs"]
    if runs and n > runs:
        raise StoreError(f"{path}: runs: the campaign has {runs} runs but {RESULTS} holds {n} distinct run_id; "
                         "parts of another campaign are mixed in")
    if runs and n < runs:
        return [f"{n} of the campaign's {runs} runs are in {_campaign_root(directory)} (unfinished: "
                "shipgnc campaign SPEC --out DIR --resume continues it)"]
    return []
