"""Sweeps on a Dask cluster, as a hostile or failing cluster would have them (#24 item 5).

A scheduler that answers garbage, never answers, or announces a frame of 2^62 bytes is a P505 within the
connection timeout; a TLS cluster is reached with its certificate files and refused without them; a worker
killed mid-sweep has its chunks run again (the table equals the local one bit for bit), and when Dask
gives up on it the error names the runs that are missing; a cluster without workers says that it is waited
for and stops after the connection timeout; a result that is not the chunk's table is refused.
"""

from __future__ import annotations

import os
import signal
import socket
import struct
import threading

import numpy as np
import pytest
from conftest import MODELS

import pogc
from pogc.analyses.studies import Cluster, Metric, Study, _checked_result, parse_distributions, run_study, sample_sets
from pogc.front.cli import main

distributed = pytest.importorskip("dask.distributed")

MSD = MODELS / "msd.pog"
METRICS = (Metric("max", "v"), Metric("final", "W_diss"))


def _study(t_end: float = 5.0) -> Study:
    return Study(MSD.read_text(), str(MSD), (), (), "c", t_end, 1e-3, "rk4", 10, (), ("k", "c"), METRICS)


def _rows(count: int) -> np.ndarray:
    return sample_sets(count, parse_distributions(["k=normal(4,0.4)", "c=uniform(0.1,1)"]), 3)[1]


class _FakeScheduler:
    """A TCP server that accepts one connection after another and answers each with `reply` (or nothing)."""

    def __init__(self, reply: bytes | None):
        self.socket = socket.socket()
        self.socket.bind(("127.0.0.1", 0))
        self.socket.listen(8)
        self.reply = reply
        self.address = f"tcp://127.0.0.1:{self.socket.getsockname()[1]}"
        self.connections: list[socket.socket] = []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        while True:
            try:
                connection, _ = self.socket.accept()
            except OSError:
                return
            self.connections.append(connection)  # kept open: a silent peer holds the line
            if self.reply is not None:
                try:
                    connection.sendall(self.reply)
                except OSError:
                    pass

    def close(self) -> None:
        self.socket.close()
        for connection in self.connections:
            connection.close()


@pytest.mark.parametrize("reply", [
    b"HTTP/1.1 200 OK\r\n\r\nhello" * 3,                      # garbage
    None,                                                       # silence
    struct.pack("Q", 2**62) + b"\0" * 64,                       # a frame no memory holds
    struct.pack("Q", 24) + struct.pack("QQ", 1, 2**40) + b"\0" * 8,  # a header announcing a 1 TB buffer
], ids=["garbage", "silence", "huge-frame", "huge-buffer"])
def test_a_peer_that_is_no_scheduler_is_an_error_within_the_timeout(reply):
    fake = _FakeScheduler(reply)
    try:
        with pytest.raises(pogc.PogError) as raised:
            run_study(_study(), _rows(4), scheduler=Cluster(fake.address, connect_timeout=3))
    finally:
        fake.close()
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.code == "P505" and fake.address in diagnostic.message


def test_a_cluster_without_workers_says_it_waits_and_stops_at_the_connection_timeout(capsys):
    """#49 item 11: it used to wait silently until the chunk timeout (600 s by default)."""
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        with pytest.raises(pogc.PogError) as raised:
            run_study(_study(), _rows(12), workers=2,
                      scheduler=Cluster(cluster.scheduler_address, connect_timeout=2, chunk_timeout=600))
    message = raised.value.diagnostics[0].message
    assert raised.value.diagnostics[0].code == "P505" and "has no worker after 2 s" in message
    assert "has no worker yet; waiting up to 2 s" in capsys.readouterr().err


def test_a_refused_address_is_not_said_to_have_been_waited_for():
    free = socket.socket()
    free.bind(("127.0.0.1", 0))
    port = free.getsockname()[1]
    free.close()  # nothing listens there: the connection is refused at once
    with pytest.raises(pogc.PogError) as raised:
        run_study(_study(), _rows(4), scheduler=Cluster(f"tcp://127.0.0.1:{port}", connect_timeout=20))
    message = raised.value.diagnostics[0].message
    assert raised.value.diagnostics[0].code == "P505" and f"127.0.0.1:{port}" in message
    assert "within" not in message


def _worker_pids(cluster) -> list[int]:
    with distributed.Client(cluster, set_as_default=False) as client:
        return sorted(client.run(os.getpid).values())


def test_a_worker_killed_mid_sweep_has_its_chunks_run_again():
    rows = _rows(32)
    study = _study()
    local = run_study(study, rows, workers=1)
    killed: list[int] = []
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) \
            as cluster:
        pids = _worker_pids(cluster)

        def kill_one(done: int, total: int) -> None:
            if not killed:  # after the first chunk: the other worker is mid-chunk, or holds chunks queued
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])

        remote = run_study(study, rows, workers=4, scheduler=cluster.scheduler_address, progress=kill_one)
    assert killed and np.array_equal(local, remote) and remote.shape == (32, 2)


def test_when_dask_gives_up_on_a_chunk_the_error_names_its_runs():
    import dask

    rows = _rows(24)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) \
            as cluster:
        pids = _worker_pids(cluster)

        def kill_all(done: int, total: int) -> None:  # whatever was running then dies with its worker
            for pid in pids:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass

        with pytest.raises(pogc.PogError) as raised:
            run_study(_study(t_end=20.0), rows, workers=3, scheduler=cluster.scheduler_address, progress=kill_all)
    message = raised.value.diagnostics[0].message
    assert raised.value.diagnostics[0].code == "P505" and "died" in message and "runs " in message


def test_a_tls_cluster_is_reached_with_its_certificates_and_refused_without(tmp_path):
    pytest.importorskip("cryptography")
    from distributed.security import Security

    security = Security.temporary()
    files = {}
    for name, contents in (("ca", security.tls_ca_file), ("cert", security.tls_client_cert),
                           ("key", security.tls_client_key)):
        files[name] = tmp_path / f"{name}.pem"
        files[name].write_text(contents)
    rows = _rows(6)
    study = _study()
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, protocol="tls",
                                  security=security, dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tls://")
        remote = run_study(study, rows, scheduler=Cluster(address, str(files["ca"]), str(files["cert"]),
                                                          str(files["key"])))
        with pytest.raises(pogc.PogError) as raised:
            run_study(study, rows, scheduler=Cluster(address, connect_timeout=3))  # no certificate: refused
    assert np.array_equal(remote, run_study(study, rows, workers=1))
    assert raised.value.diagnostics[0].code == "P505"


@pytest.mark.parametrize("value", [
    np.zeros((3, 1)), np.zeros((3, 2), dtype=np.float32), [[0.0, 0.0]] * 3, "pwned", None,
], ids=["shape", "dtype", "list", "text", "none"])
def test_a_result_that_is_not_the_chunks_table_is_refused(value):
    with pytest.raises(pogc.PogError) as raised:
        _checked_result(value, np.zeros((3, 2)), _study(), "tcp://x:1")
    assert raised.value.diagnostics[0].code == "P505" and "not their 3 x 2 table" in raised.value.diagnostics[0].message
    assert _checked_result(np.ones((3, 2)), np.zeros((3, 2)), _study(), "tcp://x:1").sum() == 6


@pytest.mark.parametrize(("options", "says"), [
    (["--tls-ca", "ca.pem"], "give --scheduler tls://"),
    (["--chunk-timeout", "-1"], "--chunk-timeout"),
    (["--connect-timeout", "nan"], "--connect-timeout"),
])
def test_the_cluster_options_are_checked_before_anything_runs(options, says, capsys):
    assert main(["sweep", str(MSD), "--t-end", "1", "--dt", "1e-3", "--grid", "c=0.2,0.4", *options]) == 2
    assert says in capsys.readouterr().err


def test_the_chunks_follow_the_clusters_threads_not_this_machines_cores():
    """400 runs on 4 or 64 workers were 8 chunks (#27 item 5): `workers or os.cpu_count()`, the client's
    cores.  Now about four chunks per worker thread of the cluster."""
    from pogc.analyses.studies import chunks

    rows = _rows(40)
    calls: list[int] = []
    with distributed.LocalCluster(n_workers=2, threads_per_worker=3, processes=True, dashboard_address=None) \
            as cluster:
        remote = run_study(_study(), rows, scheduler=cluster.scheduler_address,
                           progress=lambda done, total: calls.append(done))
    assert len(calls) == len(chunks(rows, 6)) == 20 and calls[-1] == 40  # 6 threads, not 2 cores (8 chunks)
    assert np.array_equal(remote, run_study(_study(), rows, workers=1))
