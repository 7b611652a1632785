"""Parameter studies: sweeps and Monte Carlo over many simulations, and calibration against measured data.

A study is many runs of one model that differ only in parameter values, so it
is cut into chunks, each one C (or Python) batch call (`simulate_batch`, the
loop over the runs in C): on one machine the chunks go to a pool of processes,
one per core; with a Dask scheduler's address they go to its workers.  A chunk
is described by plain data (the model's source text, its settings, the
parameter rows) and every worker compiles the model itself, so the results
are the same bits wherever they are computed.

`fit` calibrates parameters against a measured trajectory with scipy's
least squares; each Jacobian is one batch of finite-difference runs.
"""

from __future__ import annotations

import asyncio
import functools
import itertools
import math
import os
import re
import socket
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pogc.compiler.overrides import override_lines
from pogc.compiler.pipeline import compile_source
from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.ground.writer import CSV_BOOKS, header_with_units, recognise
from pogc.running.signals import Signal, data_number
from pogc.running.simulation import c_library, parameter_matrix, simulate_batch

METRIC_KINDS = ("final", "max", "min", "mean", "ptp")
DISTRIBUTIONS = ("uniform", "normal", "lognormal")


def _fail(code: str, message: str, hint: str) -> PogError:
    return PogError([Diagnostic(code, message, None, hints=(hint,))])


# ---- designs --------------------------------------------------------------------------------------

def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not math.isfinite(value):
        raise _fail("P502", f"`{text}` in `{what}` is not a finite number", "numbers look like 40, 0.3 or 1e-3")
    return value


def parse_grid(specs: Sequence[str]) -> dict[str, np.ndarray]:
    """`NAME=LO:HI:N` (N values from LO to HI, ends included) or `NAME=V1,V2,...`, for each parameter."""
    grid: dict[str, np.ndarray] = {}
    for spec in specs:
        name, sep, rest = spec.partition("=")
        name = name.strip()
        if not sep or not name:
            raise _fail("P502", f"bad grid `{spec}`", "--grid NAME=LO:HI:N or --grid NAME=V1,V2,...")
        if name in grid:
            raise _fail("P502", f"`{name}` is gridded twice", "give each parameter one --grid")
        if ":" in rest:
            parts = rest.split(":")
            if len(parts) != 3:
                raise _fail("P502", f"bad grid `{spec}`", "--grid NAME=LO:HI:N, e.g. R_t=40:140:11")
            low, high, count = _number(parts[0], spec), _number(parts[1], spec), _number(parts[2], spec)
            if count != int(count) or not 1 <= count <= 1_000_000:
                raise _fail("P502", f"the count `{parts[2]}` in `{spec}` is not a whole number from 1",
                            "--grid R_t=40:140:11")
            grid[name] = np.linspace(low, high, int(count))
        else:
            grid[name] = np.array([_number(v, spec) for v in rest.split(",")], dtype=float)
    return grid


def grid_sets(grid: Mapping[str, np.ndarray]) -> tuple[tuple[str, ...], np.ndarray]:
    """Every combination, the first parameter varying slowest."""
    names = tuple(grid)
    rows = np.array(list(itertools.product(*(grid[n] for n in names))), dtype=float)
    return names, rows.reshape(-1, len(names))


_DISTRIBUTION = re.compile(r"\s*([A-Za-z_][\w.]*)\s*=\s*(\w+)\s*\(([^()]*)\)\s*")


def parse_distributions(specs: Sequence[str]) -> dict[str, tuple[str, float, float]]:
    """`NAME=uniform(LO,HI)`, `NAME=normal(MEAN,SD)` or `NAME=lognormal(MEDIAN,SIGMA)`."""
    found: dict[str, tuple[str, float, float]] = {}
    for spec in specs:
        match = _DISTRIBUTION.fullmatch(spec)
        if match is None or match.group(2) not in DISTRIBUTIONS:
            raise _fail("P502", f"bad distribution `{spec}`",
                        "--dist NAME=uniform(LO,HI), NAME=normal(MEAN,SD) or NAME=lognormal(MEDIAN,SIGMA)")
        args = [a for a in match.group(3).split(",") if a.strip()]
        if len(args) != 2:
            raise _fail("P502", f"`{spec}` takes two numbers", "for example --dist R_t=uniform(40,140)")
        a, b = (_number(x, spec) for x in args)
        if (match.group(2) == "uniform" and b <= a) or (match.group(2) != "uniform" and b < 0):
            raise _fail("P502", f"`{spec}` is empty or has a negative spread", "uniform(LO,HI) with LO < HI")
        found[match.group(1)] = (match.group(2), a, b)
    return found


def sample_sets(count: int, distributions: Mapping[str, tuple[str, float, float]], seed: int
                ) -> tuple[tuple[str, ...], np.ndarray]:
    """`count` draws of every parameter, from numpy's PCG64 seeded with `seed` (the same on every machine)."""
    generator = np.random.default_rng(seed)
    names = tuple(distributions)
    columns = []
    for name in names:
        kind, a, b = distributions[name]
        if kind == "uniform":
            columns.append(generator.uniform(a, b, count))
        elif kind == "normal":
            columns.append(generator.normal(a, b, count))
        else:
            columns.append(a * np.exp(generator.normal(0.0, b, count)))
    return names, np.column_stack(columns) if columns else np.zeros((count, 0))


# ---- metrics --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Metric:
    kind: str  # one of METRIC_KINDS
    column: str

    @property
    def name(self) -> str:
        return f"{self.kind}:{self.column}"


def parse_metrics(specs: Sequence[str], columns: Sequence[str]) -> tuple[Metric, ...]:
    """`KIND:COLUMN` (final, max, min, mean, ptp of a column of the trajectory)."""
    found = []
    for spec in specs:
        kind, sep, column = spec.partition(":")
        if not sep or kind not in METRIC_KINDS:
            raise _fail("P502", f"bad metric `{spec}`", "a metric is KIND:COLUMN with KIND one of "
                        + ", ".join(METRIC_KINDS) + ", e.g. final:speed or max:Q_throttle")
        if column not in columns:
            raise _fail("P503", f"the trajectory has no column `{column}` (in `{spec}`)",
                        "its columns are " + ", ".join(columns[1:]))
        found.append(Metric(kind, column))
    return tuple(found)


def default_metrics(columns: Sequence[str]) -> tuple[Metric, ...]:
    """The final value of every state and named output, and the energy books' totals."""
    chosen = [c for c in columns[1:] if c not in CSV_BOOKS and not c.startswith("y_")]
    return tuple(Metric("final", c) for c in chosen) + (Metric("final", "W_in"), Metric("final", "W_diss"))


def evaluate_metrics(data: np.ndarray, columns: Sequence[str], metrics: Sequence[Metric]) -> np.ndarray:
    """data[run, row, column] -> metrics[run, metric]."""
    index = {name: k for k, name in enumerate(columns)}
    reducers: dict[str, Callable[[np.ndarray], np.ndarray]] = {
        "final": lambda v: v[:, -1], "max": lambda v: v.max(axis=1), "min": lambda v: v.min(axis=1),
        "mean": lambda v: v.mean(axis=1), "ptp": lambda v: np.ptp(v, axis=1)}
    return np.column_stack([reducers[m.kind](data[:, :, index[m.column]]) for m in metrics]) if metrics else \
        np.zeros((data.shape[0], 0))


# ---- running ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Study:
    """Everything a worker needs to run a chunk: plain data only."""

    source: str
    file: str
    settings: tuple[tuple[str, object], ...]  # --set values, exact (Fractions)
    search_path: tuple[str, ...]
    target: str
    t_end: float
    dt: float
    method: str
    every: int
    signals: tuple[tuple[str, tuple[float, ...], tuple[float, ...]], ...]
    names: tuple[str, ...]  # the parameters the rows give
    metrics: tuple[Metric, ...]
    root: str | None = None  # --root: where the model's relative imports may lead
    run_bytes: int = 0  # what the rows of one run take: a chunk holds as many runs as CHUNK_MEMORY allows


@functools.lru_cache(maxsize=4)
def _compiled(source: str, file: str, settings: tuple[tuple[str, object], ...], search_path: tuple[str, ...],
              root: str | None = None):
    return compile_source(source, file, dict(settings), search_path=search_path, root=root)


def run_chunk(study: Study, rows: np.ndarray) -> np.ndarray:
    """The metrics of some runs of the study (one batch call), rows (runs, len(names)).  The C simulator
    takes them while each run streams (`Library.run_metrics`: no rows kept, so a run of 10^7 steps costs no
    more memory than one of ten); the Python simulator's runs are kept whole and reduced after."""
    model = _compiled(study.source, study.file, study.settings, study.search_path, study.root)
    params = [dict(zip(study.names, (float(v) for v in row))) for row in rows]
    signals = {name: Signal(times, values) for name, times, values in study.signals}
    if study.target == "c":
        library = c_library(model)
        matrix = parameter_matrix(model, params)
        return library.run_metrics(study.t_end, study.dt, study.method, matrix,
                                   [METRIC_KINDS.index(m.kind) for m in study.metrics],
                                   [library.columns.index(m.column) for m in study.metrics], [signals], study.every)
    batch = simulate_batch(model, study.target, study.t_end, study.dt, study.method, params, [signals], study.every)
    return evaluate_metrics(batch.data, batch.columns, study.metrics)


# The trajectories one chunk holds at once, before its metrics are taken (per worker process).
CHUNK_MEMORY = 256_000_000


def _leave_interrupts_to_the_parent() -> None:
    """In a pool's worker: Ctrl-C reaches the whole process group; the parent stops the pool, and the workers
    print no traceback of their own."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def chunks(rows: np.ndarray, workers: int, run_bytes: int = 0, size: int | None = None) -> list[np.ndarray]:
    """About four chunks per worker (for an even load and a progress bar that moves), or chunks of `size`
    runs, in order; no chunk holds more trajectories than CHUNK_MEMORY allows (one run at least)."""
    if len(rows) == 0:
        return []
    size = size or max(1, math.ceil(len(rows) / (4 * max(1, workers))))
    if run_bytes > 0:
        size = max(1, min(size, CHUNK_MEMORY // run_bytes))
    return [rows[k:k + size] for k in range(0, len(rows), size)]


@dataclass(frozen=True)
class Cluster:
    """A Dask scheduler to run a study on, and how far to trust and wait for it.

    A cluster is trusted as Dask trusts it: what its workers return is unpickled in this process, so a
    worker that is not pogc's can run code here (docs/trust.md).  TLS (`tls://` with the certificate
    files, or Dask's own configuration) authenticates the scheduler and encrypts the traffic; the
    timeouts bound the waiting; each chunk's result is checked to be the table pogc computes before
    it is used."""

    address: str
    tls_ca: str | None = None  # the CA that signed the scheduler's certificate (PEM)
    tls_cert: str | None = None  # this client's certificate (PEM), and its key
    tls_key: str | None = None
    connect_timeout: float = 30.0  # seconds to reach the scheduler and hear it answer as one
    chunk_timeout: float = 600.0  # seconds without any chunk finishing before the sweep stops

    def security(self):
        """Dask's Security for the TLS files given; None to use Dask's configuration (`distributed.comm.tls`)."""
        if not (self.tls_ca or self.tls_cert or self.tls_key):
            return None
        from distributed.security import Security

        return Security(tls_ca_file=self.tls_ca, tls_client_cert=self.tls_cert, tls_client_key=self.tls_key,
                        require_encryption=True)


def run_study(study: Study, rows: np.ndarray, workers: int | None = None, scheduler: str | Cluster | None = None,
              progress: Callable[[int, int], None] | None = None, chunk_size: int | None = None) -> np.ndarray:
    """The metrics of every row: here (a process per core; `workers=1` in this process) or on a Dask cluster
    (in chunks for its worker threads, however many cores this machine has).  `chunk_size`: the runs of one
    task (one batch call), instead of about four tasks per worker; memory still bounds it."""
    done = 0

    def advance(count: int) -> None:
        nonlocal done
        done += count
        if progress is not None:
            progress(done, len(rows))

    if scheduler is not None:
        return _run_on_cluster(study, rows, scheduler if isinstance(scheduler, Cluster) else Cluster(scheduler),
                               advance, chunk_size)
    workers = workers or os.cpu_count() or 1
    pieces = chunks(rows, workers, study.run_bytes, chunk_size)
    results: list[np.ndarray | None] = [None] * len(pieces)
    if workers == 1 or len(pieces) <= 1:
        for k, piece in enumerate(pieces):
            results[k] = run_chunk(study, piece)
            advance(len(piece))
    else:
        import concurrent.futures
        import multiprocessing

        context = multiprocessing.get_context("spawn")  # a fresh interpreter: no state forked mid-flight
        with concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                                    initializer=_leave_interrupts_to_the_parent) as pool:
            pending = {pool.submit(run_chunk, study, piece): k for k, piece in enumerate(pieces)}
            for future in concurrent.futures.as_completed(pending):
                k = pending[future]
                results[k] = future.result()
                advance(len(pieces[k]))
    if not pieces:
        return np.zeros((0, len(study.metrics)))
    return np.vstack([r for r in results if r is not None])


def _runs(pieces: list[np.ndarray], chunks_left) -> str:
    """The runs (row numbers of the table) of some chunks, as ranges: `runs 0-9, 20-29`."""
    starts = np.cumsum([0] + [len(piece) for piece in pieces])
    ranges = [f"{starts[k]}-{starts[k + 1] - 1}" if len(pieces[k]) > 1 else f"{starts[k]}" for k in sorted(chunks_left)]
    return "runs " + ", ".join(ranges[:8]) + (f" and {len(ranges) - 8} more chunks" if len(ranges) > 8 else "")


def _connect(cluster: Cluster):
    try:
        from dask.distributed import Client
    except ImportError:
        raise _fail("P502", "`--scheduler` needs Dask's distributed scheduler",
                    "pip install 'dask[distributed]' (or pogc[cluster])") from None
    started = time.monotonic()
    try:
        # Dask's Client waits without a bound for a peer that accepts and never answers: ask first, bounded
        _refused_at_once(cluster)
        asyncio.run(_probe(cluster))
        client = Client(cluster.address, timeout=cluster.connect_timeout, security=cluster.security(),
                        set_as_default=False)
    except (Exception, MemoryError) as error:  # noqa: BLE001 - whatever a peer that is no scheduler makes Dask raise
        why = "no answer" if isinstance(error, TimeoutError) else f"{type(error).__name__}: {str(error)[:300]}"
        waited = time.monotonic() - started
        # a refusal comes at once: "within 30 s" would say it was waited for
        within = f" within {cluster.connect_timeout:g} s" if waited >= 0.9 * cluster.connect_timeout else ""
        raise _fail("P505", f"cannot reach the Dask scheduler `{cluster.address}`{within}: {why}",
                    "give the address it prints, e.g. tcp://10.0.0.5:8786 (tls://... with --tls-ca, --tls-cert "
                    "and --tls-key for a secured one)") from None
    _await_workers(client, cluster)
    return client


def _await_workers(client, cluster: Cluster) -> None:
    """A scheduler with no worker would hold the sweep's chunks for ever: say that it is waited for, and stop
    after the connection timeout."""
    if client.nthreads():
        return
    sys.stderr.write(f"pogc: the Dask scheduler `{cluster.address}` has no worker yet; waiting up to "
                     f"{cluster.connect_timeout:g} s for one (--connect-timeout)\n")
    try:
        client.wait_for_workers(1, timeout=cluster.connect_timeout)
    except (TimeoutError, OSError) as error:
        client.close()
        raise _fail("P505", f"the Dask scheduler `{cluster.address}` has no worker after "
                    f"{cluster.connect_timeout:g} s ({type(error).__name__})",
                    "start one (`dask worker ADDRESS` where pogc is installed), or give a longer "
                    "--connect-timeout") from None


async def _probe(cluster: Cluster) -> None:
    """Connect and ask the scheduler who it is, each step within the connection timeout; a peer that answers
    garbage, nothing, or a frame no memory holds fails here, before a Client is made."""
    from distributed.comm import connect
    from distributed.security import Security

    security = cluster.security() or Security()  # None: Dask's configuration
    comm = await asyncio.wait_for(connect(cluster.address, timeout=cluster.connect_timeout,
                                          **security.get_connection_args("client")), cluster.connect_timeout)
    try:
        await asyncio.wait_for(comm.write({"op": "identity", "reply": True}), cluster.connect_timeout)
        answer = await asyncio.wait_for(comm.read(), cluster.connect_timeout)
    finally:
        comm.abort()
    if not (isinstance(answer, dict) and answer.get("type") == "Scheduler"):
        raise ValueError(f"it answered as {str(answer.get('type') if isinstance(answer, dict) else answer)[:60]!r}, "
                         "not as a Dask scheduler")


def _refused_at_once(cluster: Cluster) -> None:
    """A TCP address nothing listens at is refused at once, and one that does not answer within the connection
    timeout is TimeoutError; Dask's `connect` would retry a refused one for the whole timeout."""
    found = re.fullmatch(r"(?:tcp|tls)://\[?([^\]/]+?)\]?:(\d+)/?", cluster.address)
    if found is None:
        return
    try:
        with socket.create_connection((found.group(1), int(found.group(2))), timeout=cluster.connect_timeout):
            return
    except ConnectionRefusedError:
        raise ConnectionRefusedError("the connection was refused: nothing listens there") from None
    except TimeoutError:
        raise  # the timeout spent here is not spent again by Dask's connect
    except OSError:
        return  # unreachable, unresolved: Dask's own connect says what it finds, within the timeout


def _run_on_cluster(study: Study, rows: np.ndarray, cluster: Cluster, advance: Callable[[int], None],
                    chunk_size: int | None = None) -> np.ndarray:
    """About four chunks per worker thread of the cluster, each one task (Dask retries a task whose worker
    died); a chunk that fails, a result that is not the chunk's table, or no chunk finishing for
    `chunk_timeout` seconds stops the sweep with the runs missing."""
    from dask.distributed import wait
    from distributed import KilledWorker

    client = _connect(cluster)
    try:
        threads = sum(client.nthreads().values())  # 400 runs on 64 workers were 8 chunks: the client's cores
        pieces = chunks(rows, max(1, threads), study.run_bytes, chunk_size)
        results: list[np.ndarray | None] = [None] * len(pieces)
        futures = [client.submit(run_chunk, study, piece, pure=False, retries=2) for piece in pieces]
        position = {future.key: k for k, future in enumerate(futures)}
        pending = set(futures)
        while pending:
            try:
                with client.as_current():  # `wait` asks for the current client; this one is not the default
                    finished, pending = wait(pending, timeout=cluster.chunk_timeout, return_when="FIRST_COMPLETED")
            except TimeoutError:
                raise _fail("P505", f"no chunk of the sweep finished on `{cluster.address}` within "
                            f"{cluster.chunk_timeout:g} s; " + _runs(pieces, {position[f.key] for f in pending}) +
                            " were not computed", "check that the cluster has workers running pogc, or give a "
                            "longer --chunk-timeout") from None
            for future in finished:
                k = position[future.key]
                try:
                    value = future.result()
                except KilledWorker:
                    raise _fail("P505", f"the workers of `{cluster.address}` running {_runs(pieces, {k})} died "
                                "(Dask gave up after its retries); the table would be incomplete",
                                "look at the workers' logs (memory?), then run the sweep again") from None
                except PogError:
                    raise
                except Exception as error:  # noqa: BLE001 - a worker's own failure, named with its chunk
                    raise _fail("P505", f"{_runs(pieces, {k})} failed on `{cluster.address}`: "
                                f"{type(error).__name__}: {str(error)[:300]}",
                                "the workers must run the same pogc as this machine") from None
                results[k] = _checked_result(value, pieces[k], study, cluster.address)
                advance(len(pieces[k]))
    finally:
        client.close()
    if not pieces:
        return np.zeros((0, len(study.metrics)))
    return np.vstack([r for r in results if r is not None])


def _checked_result(value, piece: np.ndarray, study: Study, address: str) -> np.ndarray:
    """What a worker returned, used only if it is the chunk's table: float64, one row per run, one column per
    metric.  (It was unpickled already: this catches a wrong or stale worker, not a hostile one.)"""
    shape = (len(piece), len(study.metrics))
    if isinstance(value, np.ndarray) and value.dtype == np.float64 and value.shape == shape:
        return value
    found = f"{type(value).__name__}" + (f" {value.dtype} {value.shape}" if isinstance(value, np.ndarray) else "")
    raise _fail("P505", f"`{address}` returned {found} for {len(piece)} runs, not their {shape[0]} x {shape[1]} "
                "table of metrics", "the workers must run the same pogc as this machine")


# ---- tables -----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Sweep:
    """A sweep's result: the parameter values of each run (`rows`, one column per name) and its metrics."""

    names: tuple[str, ...]
    rows: np.ndarray
    metrics: tuple[Metric, ...]
    values: np.ndarray  # (runs, len(metrics))
    units: Mapping[str, str] = field(default_factory=dict)  # each parameter's and each metric's column's unit

    def csv(self) -> str:
        return table_csv(self.names, self.rows, self.metrics, self.values, self.units)

    def parquet(self, banner: str) -> bytes:
        return table_parquet(self.names, self.rows, self.metrics, self.values, banner, self.units)


def table_csv(names: Sequence[str], rows: np.ndarray, metrics: Sequence[Metric], values: np.ndarray,
              units: Mapping[str, str] | None = None) -> str:
    """The header row first, as every CSV reader's defaults expect (pandas, pyarrow, a spreadsheet): pogc knows
    its own table by that header (`run`, the parameters, `KIND:COLUMN` metrics), not by a banner line.  Each
    column names its unit as the simulate CSV's do: `k [N/m]`, `max:v [m/s]`."""
    known = dict(units or {})
    header = header_with_units(["run", *names, *(m.name for m in metrics)],
                               ["", *(known.get(n, "") for n in names), *(known.get(m.column, "") for m in metrics)])
    lines = [header]
    for k, (row, result) in enumerate(zip(rows, values)):
        lines.append(",".join([str(k), *(repr(float(v)) for v in row), *(repr(float(v)) for v in result)]))
    return "\n".join(lines) + "\n"


PARQUET_KEY = b"generated_by"


def table_parquet(names: Sequence[str], rows: np.ndarray, metrics: Sequence[Metric], values: np.ndarray,
                  banner: str, units: Mapping[str, str] | None = None) -> bytes:
    """The table as Parquet: the columns named as the CSV's without their units, each unit in its field's
    metadata (`unit`)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise _fail("P502", "writing Parquet needs pyarrow", "pip install pyarrow, or write a .csv table") from None
    import io

    columns = {"run": pa.array(np.arange(len(rows)), type=pa.int64())}
    columns.update({name: pa.array(rows[:, k], type=pa.float64()) for k, name in enumerate(names)})
    columns.update({m.name: pa.array(values[:, k], type=pa.float64()) for k, m in enumerate(metrics)})
    known = dict(units or {})
    of = {**{n: known.get(n, "") for n in names}, **{m.name: known.get(m.column, "") for m in metrics}}
    table = pa.table(columns)
    schema = pa.schema([field.with_metadata({b"unit": of[field.name].encode("utf-8")}) if of.get(field.name)
                        else field for field in table.schema], metadata={PARQUET_KEY: banner.encode("utf-8")})
    table = table.cast(schema)
    buffer = io.BytesIO()
    pq.write_table(table, buffer, compression="zstd")
    return buffer.getvalue()


_SWEEP_HEADER = re.compile(r"run(,[A-Za-z_][\w.]*( \[[^\],]*\])?)*(,(?:" + "|".join(METRIC_KINDS)
                           + r"):[^,:\s]+( \[[^\],]*\])?)+")


@recognise
def _sweep_table(path: Path, data: bytes) -> bool:  # a sweep's CSV: its header row says what it is
    lines = data[:1 << 16].decode("utf-8", "replace").split("\n", 2)
    header = lines[0].rstrip("\r")
    return path.suffix.lower() == ".csv" and _SWEEP_HEADER.fullmatch(header) is not None and (
        len(lines) < 2 or not lines[1] or lines[1].startswith("0,"))


@recognise
def _parquet(path: Path, data: bytes) -> bool:  # a sweep's table: its schema metadata (at its end) holds the banner
    return data.startswith(b"PAR1") and is_pogc_parquet(path)


def is_pogc_parquet(source: bytes | Path) -> bool:
    """A Parquet file (its bytes, or its path) pogc wrote: its schema metadata carries pogc's banner."""
    try:
        import io

        import pyarrow.parquet as pq

        metadata = pq.read_schema(io.BytesIO(source) if isinstance(source, bytes) else str(source)).metadata or {}
    except Exception:  # noqa: BLE001 - any unreadable file is not pogc's
        return False
    return metadata.get(PARQUET_KEY, b"").startswith(b"generated by pogc")


# ---- calibration ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class FitResult:
    names: tuple[str, ...]
    estimates: np.ndarray
    lower: np.ndarray  # the 95 % confidence interval (linearised, Student's t)
    upper: np.ndarray
    standard_errors: np.ndarray
    residual_rms: float  # of the residuals, each column scaled by its measured range
    points: int  # residuals (measured values) used
    evaluations: int  # batch calls: one per residual, one per Jacobian
    message: str


def read_measured(text: str, path: str, columns: Sequence[str]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A measured CSV: a header with `t` first and columns named as the trajectory's; `#` lines are comments."""
    lines = [line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    if len(lines) < 3:
        raise _fail("P501", f"`{path}` holds fewer than two rows of data", "a header `t,NAME,...` and rows")
    header = [h.strip() for h in lines[0].split(",")]
    if header[0] != "t":
        raise _fail("P502", f"the first column of `{path}` is `{header[0]}`, not `t`", "a header `t,NAME,...`")
    if len(header) < 2:
        raise _fail("P502", f"`{path}` has a `t` column and nothing measured", "a header `t,NAME,...`")
    twice = next((h for k, h in enumerate(header) if h in header[:k]), None)
    if twice is not None:
        raise _fail("P502", f"`{path}` has the column `{twice}` twice", "name each column once")
    unknown = [h for h in header[1:] if h not in columns]
    if unknown:
        raise _fail("P503", f"`{path}` has a column `{unknown[0]}` the trajectory has not",
                    "name the columns as the trajectory's: " + ", ".join(columns[1:]))
    rows = []
    for number, line in enumerate(lines[1:], 2):
        try:
            values = [data_number(v) for v in line.split(",")]
        except ValueError:
            raise _fail("P502", f"row {number} of `{path}` is not numbers: `{line[:60]}`",
                        "finite numbers in ASCII digits only, such as `0.25` or `4.5e-4`") from None
        if len(values) != len(header) or not all(math.isfinite(v) for v in values):
            raise _fail("P502", f"row {number} of `{path}` has {len(values)} finite values, not {len(header)}",
                        "every row gives every column")
        rows.append(values)
    data = np.array(rows)
    if np.any(np.diff(data[:, 0]) <= 0) or data[0, 0] < 0:
        raise _fail("P502", f"the times of `{path}` do not increase from 0 or later", "sort the rows by t")
    return data[:, 0], {name: data[:, k] for k, name in enumerate(header) if k}


def fit(study: Study, start: np.ndarray, bounds: tuple[np.ndarray, np.ndarray], times: np.ndarray,
        measured: Mapping[str, np.ndarray]) -> FitResult:
    """Least squares of (simulated - measured) / range over every measured column, from `start`.

    Each residual evaluation is one batch call; each Jacobian is one batch of the point and its
    finite-difference neighbours (a relative step of 1e-7), so its cost is one simulation per parameter
    in the batch axis.
    """
    from scipy.optimize import least_squares
    from scipy.stats import t as student

    model = _compiled(study.source, study.file, study.settings, study.search_path, study.root)
    signals = {name: Signal(ts, vs) for name, ts, vs in study.signals}
    columns = list(measured)
    scales = np.array([np.ptp(measured[c]) or 1.0 for c in columns])
    wanted = np.concatenate([measured[c] / s for c, s in zip(columns, scales)])
    calls = 0

    def residuals_of(points: np.ndarray) -> np.ndarray:
        nonlocal calls
        calls += 1
        params = [dict(zip(study.names, (float(v) for v in point))) for point in points]
        batch = simulate_batch(model, study.target, study.t_end, study.dt, study.method, params, [signals],
                               study.every)
        grid = batch.data[0, :, batch.columns.index("t")]
        found = []
        for run in batch.data:
            simulated = [np.interp(times, grid, run[:, batch.columns.index(c)]) / s for c, s in zip(columns, scales)]
            found.append(np.concatenate(simulated) - wanted)
        return np.array(found)

    def steps(point: np.ndarray) -> np.ndarray:
        return 1e-7 * np.maximum(np.abs(point), 1e-12)

    def function(point: np.ndarray) -> np.ndarray:
        return residuals_of(point[None, :])[0]

    def jacobian(point: np.ndarray) -> np.ndarray:
        h = steps(point)
        low, high = bounds
        h = np.where(point + h > high, -h, h)  # step inward at an upper bound
        shifted = point[None, :] + np.diag(h)
        found = residuals_of(np.vstack([point[None, :], shifted]))
        return ((found[1:] - found[0]) / h[:, None]).T

    with np.errstate(all="ignore"):
        solution = least_squares(function, start, jac=jacobian, bounds=bounds, x_scale="jac", method="trf",
                                 xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200)
    J = jacobian(solution.x)
    points, count = len(wanted), len(start)
    freedom = max(points - count, 1)
    variance = float(solution.fun @ solution.fun) / freedom
    try:
        covariance = variance * np.linalg.inv(J.T @ J)
        errors = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    except np.linalg.LinAlgError:
        errors = np.full(count, np.inf)
    half = student.ppf(0.975, freedom) * errors
    return FitResult(study.names, solution.x, solution.x - half, solution.x + half, errors,
                     math.sqrt(float(solution.fun @ solution.fun) / points), points, calls, solution.message)


def override_file(result: FitResult, banner: str) -> str:
    """The estimates as the `NAME = VALUE` lines `--set-file` reads, with their intervals as comments."""
    return override_lines(result.names, result.estimates, result.lower, result.upper, banner,
                          f"least squares over {result.points} measured values; residual rms "
                          f"{result.residual_rms:.3g} of each column's range; 95 % confidence intervals (linearised)")
