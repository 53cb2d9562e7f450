"""The report's CSV files: written atomically, read back with numbers parsed (the figures and
report.md are drawn from these files alone)."""

import csv
from pathlib import Path

from fx.files import atomic


def write_csv(path: Path, rows: list[dict], fields=None) -> None:
    fields = fields or list(dict.fromkeys(k for row in rows for k in row))
    with atomic(path) as tmp, open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row.get(k, "") for k in fields})


def read_csv(path: Path) -> list[dict]:
    """Rows with numbers parsed (ints, floats, inf), other values as strings."""

    def parse(value):
        for kind in (int, float):
            try:
                return kind(value)
            except ValueError:
                pass
        return {"True": True, "False": False}.get(value, value)

    with open(path, newline="") as f:
        return [{k: parse(v) for k, v in row.items()} for row in csv.DictReader(f)]
