"""Writing result tables (``--csv FILE``): CSV, or Parquet when the name ends in
``.parquet``; atomically, like every artifact (:func:`highfidelity.params.atomic_open`).
pandas is imported only when a table is written."""
from __future__ import annotations

from pathlib import Path

from .params import ParameterError, atomic_open, output_file

__all__ = ["check_table_path", "write_table"]


def check_table_path(flag: str, path: str | Path) -> Path:
    """``--csv FILE``: a ``.csv`` or ``.parquet`` file in an existing directory (checked
    before any work)."""
    p = Path(path)
    if p.suffix.lower() not in (".csv", ".parquet"):
        raise ParameterError(f"{flag} {path}: the file name must end in .csv or .parquet")
    return output_file(p, flag)


def write_table(df, path: str | Path) -> Path:
    """Write ``df`` as CSV, or Parquet when ``path`` ends in ``.parquet`` (atomically)."""
    p = Path(path)
    if p.suffix.lower() == ".parquet":
        with atomic_open(p, "wb") as f:
            df.to_parquet(f, index=False)
    else:
        with atomic_open(p, "w") as f:
            df.to_csv(f, index=False, lineterminator="\n")
    return p
