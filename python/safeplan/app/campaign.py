"""Campaigns: many tasks of a :class:`~safeplan.app.campaign_spec.Campaign`, one results table.

:func:`campaign` runs the tasks on a local Ray instance (``ray.init()`` with the machine's
cores) or an existing Ray cluster (``address=`` or ``RAY_ADDRESS``), on a process pool when Ray
is not installed, or one after the other (``backend="serial"``). Each finished task appends its
rows to ``results.csv`` at once, so an interrupted campaign keeps what it computed, and a
restarted one skips the tasks already in the table (by ``task_id``). A failing task is a row
with its error, never the end of the campaign. At the end come ``summary.csv``, a figure and
``report.md``.

Each task is single-threaded by default (``threads_per_task=1``: the native solver's thread
pool per worker), so that the workers, not the threads inside one solve, share the cores.
"""

from __future__ import annotations

import csv
import math
import multiprocessing
import os
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

from ..exceptions import InvalidParameterError
from .campaign_spec import Campaign, load_campaign
from .campaign_tasks import LEARNING_COLUMNS, ROLLOUT_COLUMNS, run_task

__all__ = ["BACKENDS", "CampaignResult", "campaign", "read_results", "summarize"]

#: Ways to run the tasks; ``"auto"`` is Ray when it is installed, else processes.
BACKENDS = ("auto", "ray", "processes", "serial")
_INTEGERS = ("seed", "start_index", "samples", "episode", "fallbacks")
_BOOLEANS = ("reached", "collided", "exited")
_FLOATS = ("solve_secs", "certified_time", "time_to_goal", "min_clearance", "disturbance_bound",
           "guaranteed_time")


@dataclass(frozen=True)
class CampaignResult:
    """What :func:`campaign` did.

    Attributes
    ----------
    table : pathlib.Path
        ``results.csv``: one row per rollout (or learning episode), with the task's parameters.
    rows : list of dict
        The table's rows of this campaign's tasks, typed (:func:`read_results`).
    summary : list of dict
        One row per scenario, options and adversary (:func:`summarize`).
    tasks, ran, skipped, failed : int
        Tasks in the campaign, run now, found in the table, and with an error row.
    backend : str
        The backend that ran them.
    seconds : float
    """

    table: Path
    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    tasks: int
    ran: int
    skipped: int
    failed: int
    backend: str
    seconds: float


def campaign(
    spec: Campaign | str | PathLike[str],
    out_dir: str | PathLike[str] = "safeplan-campaign",
    *,
    backend: str = "auto",
    address: str | None = None,
    workers: int | None = None,
    threads_per_task: int = 1,
    progress: bool = True,
    figures: bool = True,
) -> CampaignResult:
    """Runs a campaign's tasks and writes ``results.csv``, ``summary.csv`` and a report.

    Parameters
    ----------
    spec : Campaign, str or path-like
        A campaign, or a campaign file (:func:`~safeplan.app.campaign_spec.load_campaign`).
    out_dir : str or path-like, default "safeplan-campaign"
        Created if missing. A ``results.csv`` already there is continued: its tasks are
        skipped.
    backend : {"auto", "ray", "processes", "serial"}, default "auto"
        ``"ray"`` (the extra ``safeplan[ray]``): a local instance with ``workers`` CPUs,
        or the cluster at ``address`` / ``RAY_ADDRESS``; ``"processes"``: a local process
        pool; ``"serial"``: a plain loop in this process (with the solver's own threads).
    address : str, optional
        A Ray cluster's address (default ``RAY_ADDRESS``; neither: a local instance).
    workers : int, optional
        Parallel tasks on this machine (default: its cores).
    threads_per_task : int, default 1
        The native solver's threads in each worker (not for ``"serial"``).
    progress : bool, default True
        A tqdm bar over the tasks.
    figures : bool, default True
        Draw ``summary.png`` and write ``report.md``.

    Returns
    -------
    CampaignResult

    Raises
    ------
    ScenarioError
        A malformed campaign file.
    InvalidParameterError
        An unknown backend, ``"ray"`` without Ray installed, a ``results.csv`` of another
        campaign (other columns) in ``out_dir``, or ``workers`` / ``threads_per_task``
        below 1.
    """
    began = time.monotonic()
    c = spec if isinstance(spec, Campaign) else load_campaign(spec)
    if backend not in BACKENDS:
        raise InvalidParameterError(f"backend must be one of {BACKENDS}, got {backend!r}")
    for name, value in (("workers", workers), ("threads_per_task", threads_per_task)):
        if value is not None and int(value) < 1:
            raise InvalidParameterError(f"{name} must be at least 1, got {value}")
    if backend == "auto":
        backend = "ray" if _has_ray() else "processes"
    if backend == "ray" and not _has_ray():
        raise InvalidParameterError("backend 'ray' needs Ray: pip install 'safeplan[ray]'")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = out / "results.csv"
    columns = table_columns(c)
    done = _done_tasks(table, columns)
    tasks = c.tasks()
    todo = [t for t in tasks if t["task_id"] not in done]

    from tqdm.auto import tqdm  # type: ignore[import-untyped]

    bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), unit="task", desc="campaign",
               disable=not progress or None, leave=False)
    new = not table.exists()
    with table.open("a", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="raise")
        if new:
            writer.writeheader()
        try:
            for rows in _execute(todo, backend, address, workers, threads_per_task):
                writer.writerows({k: _cell(row.get(k)) for k in columns} for row in rows)
                f.flush()
                bar.update()
        finally:
            bar.close()
    ids = {t["task_id"] for t in tasks}
    rows = [r for r in read_results(table) if r["task_id"] in ids]
    summary = summarize(rows, c)
    _write_csv(out / "summary.csv", summary)
    result = CampaignResult(
        table=table, rows=rows, summary=summary, tasks=len(tasks), ran=len(todo),
        skipped=len(tasks) - len(todo), failed=len({r["task_id"] for r in rows if r["error"]}),
        backend=backend, seconds=time.monotonic() - began)
    if figures:
        _report(out, c, result)
    return result


def table_columns(c: Campaign) -> list[str]:
    """The columns of a campaign's ``results.csv``."""
    results = ROLLOUT_COLUMNS if c.task == "rollouts" else LEARNING_COLUMNS
    return ["task_id", "scenario", "seed", *c.option_names, *results]


def _has_ray() -> bool:
    try:
        import ray  # type: ignore[import-not-found]  # noqa: F401
    except ImportError:
        return False
    return True


def _done_tasks(table: Path, columns: list[str]) -> set[str]:
    if not table.exists():
        return set()
    with table.open(newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames != columns:
            raise InvalidParameterError(
                f"{table} holds the results of another campaign (its columns are "
                f"{reader.fieldnames}, this campaign's {columns}): choose another out_dir")
        return {row["task_id"] for row in reader}


def _cell(value: Any) -> Any:
    return "" if value is None else value


def _execute(tasks: list[dict[str, Any]], backend: str, address: str | None, workers: int | None,
             threads: int) -> Iterator[list[dict[str, Any]]]:
    """The rows of each task, as the tasks finish."""
    if not tasks:
        return
    if backend == "serial":
        for task in tasks:
            yield run_task(task)
    elif backend == "processes":
        context = multiprocessing.get_context("spawn")  # no fork of a process with threads
        with ProcessPoolExecutor(max_workers=workers or os.cpu_count(), mp_context=context,
                                 initializer=_limit_threads, initargs=(threads,)) as pool:
            futures = {pool.submit(run_task, t): t for t in tasks}
            try:
                for future in as_completed(futures):
                    yield _rows_of(future.result, futures[future])
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise
    else:
        yield from _execute_on_ray(tasks, address, workers, threads)


def _execute_on_ray(tasks: list[dict[str, Any]], address: str | None, workers: int | None,
                    threads: int) -> Iterator[list[dict[str, Any]]]:
    import ray

    own = not ray.is_initialized()
    if own:
        options: dict[str, Any] = {
            "include_dashboard": False, "log_to_driver": False,
            "runtime_env": {"env_vars": {"RAYON_NUM_THREADS": str(threads)}},
        }
        address = address or os.environ.get("RAY_ADDRESS")
        if address:
            ray.init(address=address, **options)
        else:
            ray.init(num_cpus=workers or os.cpu_count(), **options)
    remote = ray.remote(num_cpus=1, max_retries=0)(run_task)
    pending = {remote.remote(t): t for t in tasks}
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                task = pending.pop(ref)
                yield _rows_of(lambda r=ref: ray.get(r), task)
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if own:
            ray.shutdown()


def _limit_threads(threads: int) -> None:
    """A worker's initializer: the native thread pool's size, read when it first starts."""
    os.environ["RAYON_NUM_THREADS"] = str(threads)


def _rows_of(get: Any, task: dict[str, Any]) -> list[dict[str, Any]]:
    """A finished task's rows, or one error row when its worker died."""
    try:
        return list(get())
    except Exception as err:
        return [{"task_id": task["task_id"], "scenario": task["scenario"], "seed": task["seed"],
                 **task["options"], "error": f"the worker failed: {type(err).__name__}: {err}"}]


def read_results(path: str | PathLike[str]) -> list[dict[str, Any]]:
    """The rows of a ``results.csv``, typed: integers, booleans and floats (``None`` where a
    cell is empty, e.g. the results of an error row); option values as numbers where they
    read as numbers."""
    with Path(path).open(newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        return [{k: _typed(k, v) for k, v in row.items()} for row in reader]


def _typed(key: str, text: str) -> Any:
    if key in ("task_id", "scenario", "error", "adversary", "start", "guarantee", "sets"):
        return text
    if text == "":
        return None
    if key in _BOOLEANS:
        return text == "True"
    if key in _INTEGERS:
        return int(text)
    if key in _FLOATS:
        return float(text)
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return {"True": True, "False": False}.get(text, text)


def summarize(rows: list[dict[str, Any]], c: Campaign) -> list[dict[str, Any]]:
    """One row per scenario, options (and adversary, for rollouts; episode, for learning).

    Rollouts: ``runs``, ``errors``, ``reached``, ``collisions``, ``exits``, ``failures``
    (collided, exited or not reached), ``over_time`` (flown time above the certified time),
    ``max_time_ratio`` (flown / certified) and ``mean_time``. Learning: ``runs``, ``errors``,
    ``collisions``, ``exits``, ``failed_claims`` (flown above the guaranteed time),
    ``mean_time`` and ``mean_guaranteed_time``.
    """
    inner = "adversary" if c.task == "rollouts" else "episode"
    keys = ["scenario", *c.option_names, inner]
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(tuple(row.get(k) for k in keys), []).append(row)
    out = []
    for key, members in groups.items():
        ok = [r for r in members if not r["error"]]
        times = [r["time_to_goal"] for r in ok if r["reached"]]
        entry = {**dict(zip(keys, key)), "runs": len(members), "errors": len(members) - len(ok),
                 "collisions": sum(r["collided"] for r in ok),
                 "exits": sum(r["exited"] for r in ok),
                 "mean_time": sum(times) / len(times) if times else math.nan}
        if c.task == "rollouts":
            ratios = [r["time_to_goal"] / r["certified_time"] for r in ok
                      if r["reached"] and r["certified_time"] > 0]
            entry.update(
                reached=sum(r["reached"] for r in ok),
                failures=sum(r["collided"] or r["exited"] or not r["reached"] for r in ok),
                over_time=sum(r["reached"] and r["time_to_goal"] > r["certified_time"] for r in ok),
                max_time_ratio=max(ratios) if ratios else math.nan)
        else:
            guaranteed = [r["guaranteed_time"] for r in ok if math.isfinite(r["guaranteed_time"])]
            entry.update(
                failed_claims=sum(r["time_to_goal"] > r["guaranteed_time"] for r in ok),
                mean_guaranteed_time=(sum(guaranteed) / len(guaranteed) if guaranteed
                                      else math.nan))
        out.append(entry)
    return out


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        if rows:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)


def _report(out: Path, c: Campaign, result: CampaignResult) -> None:
    from ..plotting import plot_campaign

    fig = plot_campaign(result.summary, task=c.task)
    fig.savefig(out / "summary.png", dpi=120, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    lines = [f"# Campaign `{c.source}`", "",
             f"{result.tasks} tasks ({c.task}; {result.ran} run now on {result.backend}, "
             f"{result.skipped} found in the table, {result.failed} with an error), "
             f"{len(result.rows)} rows in `{result.table.name}`; {result.seconds:.1f} s.", "",
             "![summary](summary.png)", ""]
    if result.summary:
        head = list(result.summary[0])
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(_text(r[k]) for k in head) + " |" for r in result.summary]
    (out / "report.md").write_text("\n".join(lines) + "\n", encoding="utf-8")


def _text(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)
