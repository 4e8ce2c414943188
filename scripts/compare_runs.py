"""Two runs' tables compared row for row, read by pyarrow (independent of the polars that wrote them):
variants, metrics, effort and spectra must have the same columns and the same values (NaN equal to
NaN), and no variant id may be missing or repeated.

    python3 scripts/compare_runs.py REFERENCE_RUN OTHER_RUN
"""

import math
import sys
from pathlib import Path

import pyarrow.parquet as pq

TABLES = ["variants", "metrics", "effort", "spectra"]


def same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def compare(reference: Path, other: Path) -> list[str]:
    problems = []
    for table in TABLES:
        before = len(problems)
        x = pq.read_table(reference / f"{table}.parquet")
        y = pq.read_table(other / f"{table}.parquet")
        if x.column_names != y.column_names:
            problems.append(f"{table}: columns {x.column_names} against {y.column_names}")
            continue
        if x.num_rows != y.num_rows:
            problems.append(f"{table}: {x.num_rows} rows against {y.num_rows}")
            continue
        for name in x.column_names:
            a, b = x.column(name).to_pylist(), y.column(name).to_pylist()
            bad = [i for i, (u, v) in enumerate(zip(a, b)) if not same(u, v)]
            if bad:
                problems.append(f"{table}.{name}: {len(bad)} row(s) differ, first at row {bad[0]}")
        if table == "variants":
            ids = y.column("variant_id").to_pylist()
            if len(set(ids)) != len(ids):
                problems.append(f"variants: {len(ids) - len(set(ids))} repeated variant id(s)")
        if len(problems) == before:
            print(f"{table}: {x.num_rows} rows, {len(x.column_names)} columns: the same")
    return problems


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    problems = compare(Path(sys.argv[1]), Path(sys.argv[2]))
    for p in problems:
        print(p, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
