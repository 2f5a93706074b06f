"""The result table of a campaign folder: Parquet files (pyarrow) written as runs finish.

Layout of a folder::

    spec.json              the spec's name, fingerprint and columns (written first)
    rows/part-*.parquet    one file per batch of runs that finished together (one run, unless
                           runs finish faster than a file is written), written to a hidden
                           temporary name and renamed, so a file is whole or absent whatever
                           is killed when
    rows/merged-*.parquet  parts merged at the end of a campaign (or when one resumes)
    results.parquet        the deduplicated table sorted by row index, rewritten at the end

A run's row is final once its part is renamed into place: a driver killed later loses no
finished row, and a re-run skips every ``run_id`` already present. Merging writes the merged
file before deleting its parts, so a kill in between leaves duplicates, which reading removes
(the latest ``finished_at`` of a run_id wins).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any, Optional, Sequence

from ..errors import ProprioSafeError
from ..jsonio import write_json
from .deps import require
from .runs import BOOKKEEPING, METRICS
from .spec import CampaignSpec

_PA_TYPES = {"bool": "bool_", "int": "int64", "float": "float64", "str": "string"}


class FolderError(ProprioSafeError, ValueError):
    """A folder that holds another spec's results or no campaign at all."""


def columns_of(spec: CampaignSpec) -> list[tuple[str, str]]:
    """(name, kind) of every column: identity, spec (axes), metrics, bookkeeping."""
    return [("run_id", "str"), ("index", "int"), *((a.key, a.kind) for a in spec.axes),
            *METRICS, *BOOKKEEPING]


def _schema(columns: Sequence[Sequence[str]]) -> Any:
    pa = require("pyarrow", "the campaign result table")
    return pa.schema([(name, getattr(pa, _PA_TYPES[kind])()) for name, kind in columns])


def _dedupe(table: Any) -> Any:
    """One row per run_id (the latest finished_at), sorted by index."""
    import numpy as np

    if table.num_rows == 0:
        return table
    t = table.sort_by([("run_id", "ascending"), ("finished_at", "descending")])
    ids = np.asarray(t.column("run_id").to_pylist(), dtype=object)
    first = np.ones(len(ids), dtype=bool)
    first[1:] = ids[1:] != ids[:-1]
    return t.filter(first).sort_by("index")


class ResultStore:
    """The Parquet table of one campaign folder."""

    def __init__(self, folder: os.PathLike[str] | str,
                 columns: Sequence[Sequence[str]]) -> None:
        self.folder = Path(folder)
        self.rows_dir = self.folder / "rows"
        self.columns = [tuple(c) for c in columns]
        self.schema = _schema(self.columns)

    # ---- opening ----------------------------------------------------------------------------
    @classmethod
    def create(cls, folder: os.PathLike[str] | str, spec: CampaignSpec) -> ResultStore:
        """Opens ``folder`` for ``spec``: creates it, or checks that it holds the same spec
        (same fingerprint) and merges any parts left by an interrupted campaign."""
        folder = Path(folder)
        meta_path = folder / "spec.json"
        meta = {"name": spec.name, "experiment": spec.experiment, "source": spec.source,
                "fingerprint": spec.fingerprint, "axes": [a.key for a in spec.axes],
                "columns": columns_of(spec)}
        if meta_path.is_file():
            old = json.loads(meta_path.read_text())
            if old.get("fingerprint") != spec.fingerprint:
                raise FolderError(
                    f"{folder}: holds the results of another spec ({old.get('source')!r}, "
                    f"campaign {old.get('name')!r}): use another --out, or the same spec"
                )
        else:
            (folder / "rows").mkdir(parents=True, exist_ok=True)
            tmp = folder / ".spec.json.tmp"
            write_json(tmp, meta)
            os.replace(tmp, meta_path)
        store = cls(folder, meta["columns"])
        store.rows_dir.mkdir(exist_ok=True)
        return store

    @classmethod
    def open(cls, folder: os.PathLike[str] | str) -> ResultStore:
        """Opens an existing campaign folder for reading."""
        meta_path = Path(folder) / "spec.json"
        if not meta_path.is_file():
            raise FolderError(f"{folder}: not a campaign folder (no spec.json)")
        return cls(folder, json.loads(meta_path.read_text())["columns"])

    def meta(self) -> dict[str, Any]:
        """The folder's spec.json."""
        return json.loads((self.folder / "spec.json").read_text())

    # ---- writing ----------------------------------------------------------------------------
    def append(self, rows: Sequence[dict[str, Any]]) -> Path:
        """Writes finished runs' rows as one Parquet part (atomically)."""
        pa = require("pyarrow", "the campaign result table")
        pq = require("pyarrow.parquet", "the campaign result table")
        full = [{name: row.get(name) for name, _ in self.columns} for row in rows]
        table = pa.Table.from_pylist(full, schema=self.schema)
        first = rows[0]
        name = (f"part-{int(first['index']):07d}-{first['run_id']}-{len(rows)}-"
                f"{time.time_ns()}.parquet")
        tmp = self.rows_dir / f".{name}.tmp"
        pq.write_table(table, tmp)
        path = self.rows_dir / name
        os.replace(tmp, path)
        return path

    def _files(self) -> list[Path]:
        return sorted(p for p in self.rows_dir.glob("*.parquet") if not p.name.startswith("."))

    def compact(self) -> Optional[Path]:
        """Merges the parts into one file and rewrites ``results.parquet``; returns its path
        (None when there are no rows yet)."""
        pq = require("pyarrow.parquet", "the campaign result table")
        files = self._files()
        if not files:
            return None
        table = self.read(files)
        if len(files) > 1:
            merged = self.rows_dir / f"merged-{time.time_ns()}.parquet"
            tmp = self.rows_dir / f".{merged.name}.tmp"
            pq.write_table(table, tmp)
            os.replace(tmp, merged)
            for f in files:
                f.unlink()
        out = self.folder / "results.parquet"
        tmp = self.folder / ".results.parquet.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, out)
        return out

    # ---- reading ----------------------------------------------------------------------------
    def read(self, files: Optional[Sequence[Path]] = None) -> Any:
        """The table: one row per run_id (the latest), sorted by row index."""
        pa = require("pyarrow", "the campaign result table")
        pq = require("pyarrow.parquet", "the campaign result table")
        files = self._files() if files is None else files
        if not files:
            return self.schema.empty_table()
        tables = [pq.read_table(f, schema=self.schema) for f in files]
        return _dedupe(pa.concat_tables(tables))

    def finished(self) -> dict[str, str]:
        """run_id -> status of every run with a row."""
        t = self.read()
        return dict(zip(t.column("run_id").to_pylist(), t.column("status").to_pylist()))
