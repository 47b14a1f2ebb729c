"""What a rebuild writes into `mlflow.db`, and what a paper-scale rebuild would add: prints JSON.

    PYTHONPATH=. python benchmarks/mlflow_store.py before=/path/to/mlflow.db after=/other/mlflow.db

Each labelled store (opened read-only) is measured: its size, the bytes and rows of every table
(SQLite's dbstat), its runs (the Nh searches, their child runs, the rest), and the metric rows
per search run and per trained network. With a store labelled `after` (a smoke-scale rebuild of
this code), the paper-scale size of that code's store is extrapolated from rows, not guessed:

- metric rows per output at paper scale = the smoke rows per search run with the champion's
  curve at its paper length (min(Ne, CURVE_POINTS) points; no row per network any more, so the
  Nh grid, the repeats and the retrains do not enter);
- bytes per metric row = the metric tables' bytes over their rows, the largest of the stores
  given (an upper bound: a small store pays more per row in page overhead);
- everything else (runs, params, tags, datasets, registry) is taken as the smoke store has it:
  the same outputs and report runs at either scale.
"""

from __future__ import annotations

import json
import sqlite3
import sys
from pathlib import Path

from vehicle_assets.orchestration.scale import profile
from vehicle_assets.orchestration.tracked_training import CURVE_POINTS

METRIC_TABLES = ("metrics", "latest_metrics", "logged_model_metrics")
"""The tables that grow with every logged metric value (with their indexes)."""


def _connect(path: Path) -> sqlite3.Connection:
    return sqlite3.connect(f"file:{path}?mode=ro&immutable=1", uri=True)


def _table_bytes(db: sqlite3.Connection) -> dict[str, int]:
    """Bytes of each table with its indexes (dbstat pages attributed to their table)."""
    indexes = dict(db.execute("SELECT name, tbl_name FROM sqlite_master WHERE type = 'index'"))
    sizes: dict[str, int] = {}
    for name, size in db.execute("SELECT name, SUM(pgsize) FROM dbstat GROUP BY name"):
        table = indexes.get(name, name)
        sizes[table] = sizes.get(table, 0) + int(size)
    return dict(sorted(sizes.items(), key=lambda item: -item[1]))


def _rows(db: sqlite3.Connection, table: str) -> int:
    try:
        return int(db.execute(f'SELECT COUNT(*) FROM "{table}"').fetchone()[0])
    except sqlite3.OperationalError:
        return 0


def measure(path: Path) -> dict:
    """Size, table bytes and rows, runs and metric rows per search and per network of a store."""
    db = _connect(path)
    tables = [r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
    searches = [
        r[0]
        for r in db.execute("SELECT run_uuid FROM tags WHERE key = 'kind' AND value = 'nh_search'")
    ]
    children = dict(
        db.execute("SELECT run_uuid, value FROM tags WHERE key = 'mlflow.parentRunId'").fetchall()
    )
    metric_rows = dict(db.execute("SELECT run_uuid, COUNT(*) FROM metrics GROUP BY run_uuid"))
    per_search = {s: metric_rows.get(s, 0) for s in searches}
    for child, parent in children.items():
        if parent in per_search:
            per_search[parent] += metric_rows.get(child, 0)
    child_rows = [metric_rows.get(c, 0) for c in children]
    table_bytes = _table_bytes(db)
    metric_bytes = sum(table_bytes.get(t, 0) for t in METRIC_TABLES)
    metric_count = _rows(db, "metrics")
    result = {
        "path": str(path),
        "size_bytes": path.stat().st_size,
        "size_mb": round(path.stat().st_size / 1e6, 2),
        "runs": _rows(db, "runs"),
        "search_runs": len(searches),
        "child_runs": len(children),
        "other_runs": _rows(db, "runs") - len(searches) - len(children),
        "metric_rows": metric_count,
        "metric_rows_per_search_run_mean": (
            round(sum(per_search.values()) / len(per_search), 1) if per_search else 0
        ),
        "metric_rows_per_child_run_mean": (
            round(sum(child_rows) / len(child_rows), 1) if child_rows else 0
        ),
        "metric_tables_bytes": metric_bytes,
        "bytes_per_metric_row": round(metric_bytes / metric_count, 1) if metric_count else None,
        "other_bytes": sum(table_bytes.values()) - metric_bytes,
        "table_bytes": {k: v for k, v in table_bytes.items() if v >= 40_960},
        "table_rows": {t: _rows(db, t) for t in tables if _rows(db, t) >= 100},
    }
    db.close()
    return result


def extrapolate_paper(after: dict, reference: dict, after_curve_points: int) -> dict:
    """The paper-scale store of the code that wrote `after` (a smoke store), from its rows."""
    paper = profile("paper")
    paper_curve = min(paper.epochs, CURVE_POINTS)
    rows_per_search = after["metric_rows_per_search_run_mean"] - after_curve_points + paper_curve
    searches = after["search_runs"]
    other_runs_rows = after["metric_rows"] - searches * after["metric_rows_per_search_run_mean"]
    rows = searches * rows_per_search + max(0.0, other_runs_rows)
    per_row = reference["bytes_per_metric_row"]
    size = after["other_bytes"] + rows * per_row
    return {
        "paper_epochs": paper.epochs,
        "champion_curve_points_smoke": after_curve_points,
        "champion_curve_points_paper": paper_curve,
        "metric_rows_per_search_run": rows_per_search,
        "metric_rows": int(rows),
        "bytes_per_metric_row": per_row,
        "bytes_per_metric_row_from": reference["path"],
        "non_metric_bytes_from_smoke": after["other_bytes"],
        "size_mb": round(size / 1e6, 2),
    }


def _champion_curve_points(path: Path) -> int:
    """The longest champion curve of a search run in the store (0 where there is none)."""
    db = _connect(path)
    found = db.execute(
        "SELECT MAX(n) FROM (SELECT COUNT(*) AS n FROM metrics "
        "WHERE key = 'champion_train_mse_scaled' GROUP BY run_uuid)"
    ).fetchone()[0]
    db.close()
    return int(found or 0)


def main(arguments: list[str]) -> dict:
    stores = {}
    for argument in arguments:
        label, _, path = argument.partition("=")
        if not path or not Path(path).is_file():
            raise SystemExit(f"expected label=/path/to/mlflow.db, got {argument!r}")
        stores[label] = measure(Path(path))
    report: dict = {"stores": stores}
    if "after" in stores:
        measured = [s for s in stores.values() if s["bytes_per_metric_row"]]
        reference = max(measured, key=lambda s: s["bytes_per_metric_row"])
        points = _champion_curve_points(Path(stores["after"]["path"]))
        report["paper_after_extrapolated"] = extrapolate_paper(stores["after"], reference, points)
    return report


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:]), indent=1))
