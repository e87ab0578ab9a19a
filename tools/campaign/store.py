"""A campaign's record of finished runs: one SQLite row per run, committed as it arrives.

SQLite in WAL mode keeps every committed row through Ctrl-C, SIGTERM or `kill -9` of the
command (a single Parquet file would have no footer and could not be read); runs.parquet is
built from it, whole, at the end and whenever the command stops. The store also keeps the
spec's text and the archive's digest, so that a second command on the same folder flies only
the missing runs of the same campaign and refuses another.
"""

import json
import os
import sqlite3
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from fwmav.tools.campaign import CampaignError


class StoreError(CampaignError):
    """The folder holds another campaign, or a store that cannot be read; the message says which."""


class Store:
    def __init__(self, path: Path, spec_text: str, digest: str):
        """Open or create the store at `path` for the campaign of `spec_text` over the archive
        with sha256 `digest`."""
        self.path = Path(path)
        try:
            self.db = sqlite3.connect(self.path)
        except sqlite3.Error as error:
            raise StoreError(f"{self.path}: cannot open it as a campaign store ({error})") from None
        try:
            self._open(spec_text, digest)
        except BaseException:
            self.db.close()  # else its -wal and -shm files stay beside it
            raise

    def _open(self, spec_text, digest):
        try:
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=NORMAL")  # WAL: a committed row survives the process
            self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            self.db.execute("CREATE TABLE IF NOT EXISTS runs (id INTEGER PRIMARY KEY, row TEXT NOT NULL)")
            self.db.commit()
            meta = dict(self.db.execute("SELECT key, value FROM meta"))
            self.rows()  # every row read once: a damaged store is named now, not mid-campaign
            if not meta or not self.done():  # a store without runs takes the campaign it is given
                self.db.executemany(
                    "INSERT OR REPLACE INTO meta VALUES (?, ?)", [("spec", spec_text), ("archive", digest)]
                )
                self.db.commit()
                return
        except sqlite3.DatabaseError as error:
            raise StoreError(f"{self.path}: not a campaign store that can be read ({error})") from None
        if meta.get("spec") != spec_text:
            raise StoreError(
                f"{self.path.parent}: holds the runs of another spec (not this one as written); "
                f"give another --out, or the spec it was started with"
            )
        if meta.get("archive") != digest:
            raise StoreError(
                f"{self.path.parent}: its runs were flown with other FMUs (archive sha256 {meta['archive'][:12]}, "
                f"now {digest[:12]}); give another --out, so that one table holds one build"
            )

    def done(self) -> set[int]:
        """The ids of the runs recorded."""
        return {i for (i,) in self.db.execute("SELECT id FROM runs")}

    def add(self, row: dict):
        """Record a finished run (its dict has an `id`) and commit it."""
        try:
            self.db.execute("INSERT OR REPLACE INTO runs VALUES (?, ?)", (row["id"], json.dumps(row)))
            self.db.commit()
        except sqlite3.Error as error:  # a full disk: the run is not recorded, and flown again
            raise StoreError(f"{self.path}: cannot record run {row['id']} ({error})") from None

    def rows(self) -> list[dict]:
        """Every recorded run, in id order; a StoreError naming the first row that is not a run's."""
        rows = []
        for i, text in self.db.execute("SELECT id, row FROM runs ORDER BY id"):
            try:
                row = json.loads(text)
            except (TypeError, ValueError) as error:
                raise StoreError(f"{self.path}: run {i}: its row is not JSON ({error})") from None
            if not isinstance(row, dict) or row.get("id") != i:
                raise StoreError(f"{self.path}: run {i}: its row is not that run's")
            rows.append(row)
        return rows

    def export(self, path: Path) -> pa.Table:
        """Write runs.parquet (beside, then renamed: a reader never sees half a file); return the table."""
        rows = self.rows()
        columns = dict.fromkeys(key for row in rows for key in row) or {"id": None}  # a failed run has fewer
        table = pa.table({key: [row.get(key) for row in rows] for key in columns})
        partial = Path(path).with_name(Path(path).name + ".partial")
        pq.write_table(table, partial)
        os.replace(partial, path)
        return table

    def close(self):
        self.db.close()
