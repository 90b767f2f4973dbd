"""A batch's summary: one row per run (scores, gait metrics, status), as a table and as JSON.

``summary.json`` (:func:`write_summary`, atomic) holds every run's summary under ``runs`` in the
spec's order and the counts of ok / failed / skipped / pending runs. It is the batch's report,
not an asset: it also holds the stage times (wall clock, seconds), which the USD files never do.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..files import write_json

__all__ = ["summarize", "write_summary", "format_table", "COLUMNS", "FORMAT"]

FORMAT = "runner_usd.batch.summary"

# columns of the printed table (units in the header)
COLUMNS = ("name", "speed", "beta", "status", "eval", "gamma", "E_r", "cadence", "stride",
           "time")
_UNITS = {"speed": "m/s", "cadence": "steps/min", "stride": "m", "time": "s"}


def _num(v, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, int):
        return str(v)
    return f"{v:.{digits}g}"


def _row(r: dict) -> dict:
    run = r.get("run") or {}
    s = r.get("scores") or {}
    m = r.get("metrics") or {}
    status = r.get("status", "?")
    if status == "ok" and r.get("skipped"):
        status = "ok (done)"
    return {"name": r.get("name", run.get("name", "?")), "speed": _num(run.get("speed"), 3),
            "beta": _num(run.get("beta"), 3), "status": status, "eval": _num(s.get("eval"), 6),
            "gamma": _num(s.get("gamma")), "E_r": _num(s.get("effort")),
            "cadence": _num(m.get("step_frequency"), 4), "stride": _num(m.get("stride_length"), 3),
            "time": _num((r.get("seconds") or {}).get("total"), 3)}


def summarize(results: list[dict], *, spec: str | None = None, out_dir: str | None = None,
              library: str | None = None) -> dict:
    """The summary document of a batch (plain JSON types).

    Parameters
    ----------
    results : list of dict
        Run summaries (from :func:`runner_usd.batch.serial.run_serial` or the farm).
    spec, out_dir, library : str, optional
        The spec file, the batch folder and the library file, recorded as given.
    """
    runs = []
    for r in results:
        runs.append({k: v for k, v in r.items()})
    counts = {"runs": len(runs), "ok": 0, "failed": 0, "pending": 0, "skipped": 0}
    for r in runs:
        st = r.get("status")
        counts[st if st in ("ok", "failed", "pending") else "failed"] += 1
        counts["skipped"] += bool(r.get("skipped"))
    return {"format": FORMAT, "version": 1, "spec": spec, "out": out_dir, "library": library,
            "counts": counts, "runs": runs,
            "columns": {c: _UNITS.get(c, "") for c in COLUMNS}}


def write_summary(path, summary: dict) -> Path:
    """Write ``summary`` as JSON, atomically (no NaN or Infinity)."""
    return write_json(Path(path), summary)


def format_table(results: list[dict]) -> str:
    """The summary table: one line per run, then the reason of every failed run."""
    rows = [_row(r) for r in results]
    head = {c: c + (f" ({_UNITS[c]})" if c in _UNITS else "") for c in COLUMNS}
    widths = {c: max(len(head[c]), *(len(r[c]) for r in rows)) if rows else len(head[c])
              for c in COLUMNS}
    left = {"name", "status"}

    def line(d):
        return "  ".join(d[c].ljust(widths[c]) if c in left else d[c].rjust(widths[c])
                         for c in COLUMNS).rstrip()

    out = [line(head), line({c: "-" * widths[c] for c in COLUMNS})]
    out += [line(r) for r in rows]
    for r in results:
        if r.get("status") not in ("ok", None) and r.get("reason"):
            out.append(f"{r.get('name')}: {r['status']}: {r['reason']}")
    return "\n".join(out)
