"""Parameter sweeps: a grid of scenario fields times Monte-Carlo seeds, run in parallel.

Each job is one mission: the scenario with its ``--set`` overrides, one grid point and one seed.
Jobs run on a local process pool (``concurrent.futures``) or, as optional extras, on a Dask or
Ray cluster given by its address. A failed mission is a row with ``status = failed`` and the
error, not the end of the sweep. Results: one table (CSV, or Parquet when pyarrow is there) and
one summary figure per swept parameter (metric against value, mean and spread over seeds).
"""

from __future__ import annotations

import itertools
import math
import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import yaml

from encircle.errors import SweepError

DEFAULT_METRICS = (
    "vehicles.*.cross_track_error_m.p95",
    "vehicles.*.boundary_offset_error_m.p95",
    "coordination.convergence_time_s",
    "coordination.messages_sent",
    "encircling.laps",
)


@dataclass(frozen=True)
class Job:
    index: int
    scenario: str
    overrides: tuple[str, ...]
    params: tuple[tuple[str, object], ...]
    seed: int
    duration_s: float | None


def parse_param(text: str) -> tuple[str, list]:
    """``path.to.field=v1,v2,...`` -> (path, [values]); values are YAML (``[0.1,0]`` stays one)."""
    if "=" not in text:
        raise SweepError(f"--param {text!r}: expected path.to.field=v1,v2,...")
    key, raw = text.split("=", 1)
    values, depth, cur = [], 0, ""
    for ch in raw:  # split on commas outside brackets
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        if ch == "," and depth == 0:
            values.append(cur)
            cur = ""
        else:
            cur += ch
    values.append(cur)
    parsed = []
    for v in values:
        if not v.strip():
            raise SweepError(f"--param {key}: an empty value in {raw!r}")
        try:
            parsed.append(yaml.safe_load(v))
        except yaml.YAMLError:
            raise SweepError(f"--param {key}: {v!r} is not valid YAML") from None
    return key.strip(), parsed


def _yaml_value(value) -> str:
    """A value written back as one line of YAML (what ``--set`` reads)."""
    text = yaml.safe_dump(value, default_flow_style=True).strip()
    return text.removesuffix("...").strip()


def make_jobs(
    scenario: str,
    params: Sequence[str],
    seeds: int,
    overrides: Sequence[str] = (),
    duration_s: float | None = None,
    first_seed: int = 0,
) -> list[Job]:
    grid = [parse_param(p) for p in params]
    keys = [k for k, _ in grid]
    jobs: list[Job] = []
    for combo in itertools.product(*[vals for _, vals in grid]) if grid else [()]:
        for seed in range(first_seed, first_seed + seeds):
            sets = tuple(overrides) + tuple(
                f"{k}={_yaml_value(v)}" for k, v in zip(keys, combo, strict=True)
            )
            jobs.append(
                Job(
                    len(jobs),
                    scenario,
                    sets,
                    tuple(zip(keys, combo, strict=True)),
                    seed,
                    duration_s,
                )
            )
    return jobs


def run_job(job: Job) -> dict:
    """Run one mission; never raises: a failure is a row."""
    from encircle.analysis.metrics import mission_metrics
    from encircle.analysis.report import flatten
    from encircle.config.loading import load_scenario
    from encircle.sim.engine import Simulation

    row: dict = {"job": job.index, "seed": job.seed}
    row.update(
        {f"param.{k}": (v if isinstance(v, int | float | str) else str(v)) for k, v in job.params}
    )
    start = time.perf_counter()
    try:
        sc = load_scenario(
            job.scenario, list(job.overrides), seed=job.seed, duration_s=job.duration_s
        )
        metrics = mission_metrics(Simulation(sc).run(), time.perf_counter() - start)
        row.update(
            {
                k: v
                for k, v in flatten(metrics).items()
                if isinstance(v, int | float | bool | str | type(None))
                and not k.startswith("coordination.links")
            }
        )
        row["status"] = "ok"
        row["error"] = ""
    except Exception as exc:  # a failed mission is recorded, not fatal
        row["status"] = "failed"
        row["error"] = f"{type(exc).__name__}: {exc}".splitlines()[0][:300]
    row["wall_time_s"] = time.perf_counter() - start
    return row


def _leave_signals_to_the_parent() -> None:
    """A pool worker's signals: a terminal's Ctrl-C reaches the whole process group, and is the
    parent's to handle; SIGTERM and SIGHUP end a worker at once (it holds nothing to clean up:
    its row is the parent's). A forked worker would otherwise inherit the parent's handler,
    turn the signal into an exception inside a mission, and go on to the next job."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)


def _run_local(jobs, workers, done):
    rows = []
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_leave_signals_to_the_parent)
    try:
        futures = [pool.submit(run_job, j) for j in jobs]
        for fut in as_completed(futures):
            rows.append(fut.result())
            done()
    except BaseException:
        # a signal or an error: the queued missions are dropped and the running ones ended
        # (leaving the pool's block would wait for every queued mission to run)
        pool.shutdown(wait=False, cancel_futures=True)
        for child in set(multiprocessing.active_children()) - before:
            child.terminate()
            child.join(timeout=5)
        raise
    pool.shutdown()
    return rows


def _run_dask(jobs, address, done, workers=None):
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise SweepError(
            "--backend dask needs the dask extra: pip install 'encircle[dask]'"
        ) from None
    cluster = None
    if address is None:
        cluster = LocalCluster(
            n_workers=workers or 2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",  # the default today, said explicitly: nothing beyond loopback
            dashboard_address=None,
        )
        client = Client(cluster)
    else:
        client = Client(address)
    try:
        futures = client.map(run_job, jobs, pure=False)
        rows = []
        for fut in dask_completed(futures):
            rows.append(fut.result())
            done()
        return rows
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


#: Ray picks the machine's interface address for a local instance (and turns an explicit
#: 127.0.0.1 into it); with this set before ray is imported it keeps every server on loopback
_RAY_LOOPBACK_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"


def _run_ray(jobs, address, done, workers=None):
    started = address is None
    if started:
        os.environ.setdefault(_RAY_LOOPBACK_ENV, "0")
    try:
        import ray
    except ImportError:
        raise SweepError("--backend ray needs the ray extra: pip install 'encircle[ray]'") from None
    if started:
        ctx = ray.init(
            num_cpus=workers or os.cpu_count(),
            include_dashboard=False,
            log_to_driver=False,
            ignore_reinit_error=True,
        )
        node = ctx.address_info.get("node_ip_address")  # type: ignore[attr-defined]
        if node != "127.0.0.1":  # ray was imported before the setting above could take effect
            ray.shutdown()
            raise SweepError(
                f"--backend ray: the local Ray instance took address {node}, not 127.0.0.1; "
                f"set {_RAY_LOOPBACK_ENV}=0 in the environment, or start a cluster "
                "(ray start --head --node-ip-address=127.0.0.1) and pass --address"
            )
    else:
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    try:
        remote = ray.remote(run_job)
        pending = [remote.remote(j) for j in jobs]
        rows = []
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            rows.append(ray.get(ready[0]))
            done()
        return rows
    finally:
        ray.shutdown()


def longest_first(jobs: list[Job]) -> list[Job]:
    """The jobs in the order to start them: the longest time limit first (a job without one
    counts as the longest), ties in index order. A pool that starts a long mission last
    waits for it alone with its other workers idle; longest first is the classic bound on
    that tail (LPT scheduling). Each job's row is the same whatever the order."""
    return sorted(jobs, key=lambda j: (-(j.duration_s or math.inf), j.index))


def run_sweep(
    jobs: list[Job],
    backend: str = "local",
    address: str | None = None,
    workers: int | None = None,
    done: Callable[[], None] = lambda: None,
) -> list[dict]:
    jobs = longest_first(jobs)
    if backend == "local":
        rows = _run_local(jobs, workers, done)
    elif backend == "dask":
        rows = _run_dask(jobs, address, done, workers)
    elif backend == "ray":
        rows = _run_ray(jobs, address, done, workers)
    else:
        raise SweepError(f"--backend {backend!r}: expected local, dask or ray")
    return sorted(rows, key=lambda r: r["job"])


def _finite_cell(value: object) -> object:
    """No NaN or infinity in a table: a non-finite input is written as YAML text (its row is
    ``failed`` with the reason), a non-finite figure as an empty cell."""
    if isinstance(value, float) and not math.isfinite(value):
        return ".nan" if math.isnan(value) else (".inf" if value > 0 else "-.inf")
    return value


def write_table(rows: list[dict], out: Path, fmt: str = "csv", name: str = "sweep.csv") -> Path:
    import csv

    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    rows = [{k: _finite_cell(v) for k, v in r.items()} for r in rows]
    if fmt == "parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise SweepError("--format parquet needs pyarrow: pip install pyarrow") from None
        path = out / Path(name).with_suffix(".parquet").name
        pq.write_table(pa.Table.from_pylist([{k: r.get(k) for k in keys} for r in rows]), path)
        return path
    path = out / name
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)
    return path


def _expand(pattern: str, keys: Sequence[str]) -> list[str]:
    if "*" not in pattern:
        return [pattern] if pattern in keys else []
    head, tail = pattern.split("*", 1)
    return [k for k in keys if k.startswith(head) and k.endswith(tail)]


def plot_summary(
    rows: list[dict], out: Path, metrics: Sequence[str] = DEFAULT_METRICS
) -> list[Path]:
    """One figure per swept parameter: each metric against the value, mean +- std over seeds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    ok = [r for r in rows if r.get("status") == "ok"]
    keys = sorted({k for r in ok for k in r})
    params = [k for k in keys if k.startswith("param.")]
    chosen = [m for pat in metrics for m in _expand(pat, keys)]
    written = []
    for param in params:
        values = sorted({r[param] for r in ok}, key=lambda v: (isinstance(v, str), v))
        if not chosen or not values:
            continue
        fig, axes = plt.subplots(len(chosen), 1, figsize=(7, 2.4 * len(chosen)), squeeze=False)
        numeric = all(isinstance(v, int | float) for v in values)
        xs = values if numeric else list(range(len(values)))
        for ax, metric in zip(axes[:, 0], chosen, strict=True):
            means, stds = [], []
            for v in values:
                got = [r.get(metric) for r in ok if r[param] == v]
                ys = np.array([y for y in got if isinstance(y, int | float) and math.isfinite(y)])
                means.append(ys.mean() if ys.size else np.nan)
                stds.append(ys.std() if ys.size else np.nan)
            ax.errorbar(xs, means, yerr=stds, marker="o", capsize=3)
            ax.set_ylabel(metric, fontsize=7)
            ax.grid(alpha=0.3)
            if not numeric:
                ax.set_xticks(xs, [str(v) for v in values], fontsize=7)
        axes[-1, 0].set_xlabel(param.removeprefix("param."))
        fig.suptitle(f"sweep: {len(ok)} missions (mean +- std over seeds)")
        fig.tight_layout()
        stem = param.removeprefix("param.")
        for ch in ".[]":
            stem = stem.replace(ch, "_")
        path = out / f"sweep_{stem.strip('_')}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written
