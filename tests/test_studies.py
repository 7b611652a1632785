"""Sweeps, Monte Carlo and calibration (`pogc sweep`, `pogc fit`): against single runs, across workers and a
Dask cluster bit for bit, and a fit that recovers known parameters from noisy synthetic data."""

import io

import numpy as np
import pytest
from conftest import MODELS, ROOT

import pogc
from pogc.analyses.studies import (
    Metric,
    Study,
    evaluate_metrics,
    grid_sets,
    parse_distributions,
    parse_grid,
    run_study,
    sample_sets,
)
from pogc.front.cli import main

MSD = MODELS / "msd.pog"


def _study(names, metrics, target="c"):
    return Study(MSD.read_text(), str(MSD), (), (), target, 5.0, 1e-3, "rk4", 10, (), tuple(names), tuple(metrics))


METRICS = (Metric("max", "v"), Metric("final", "F_k"), Metric("ptp", "v"), Metric("final", "W_diss"))


def test_a_grid_is_every_combination_the_first_slowest():
    names, rows = grid_sets(parse_grid(["c=0.1:1:4", "k=2,5"]))
    assert names == ("c", "k") and rows.shape == (8, 2)
    assert rows[:2].tolist() == [[0.1, 2.0], [0.1, 5.0]] and rows[-1].tolist() == [1.0, 5.0]


def test_samples_are_reproducible_and_follow_their_distribution():
    distributions = parse_distributions(["k=normal(4,0.4)", "c=uniform(0.1,1)"])
    first, again, other = (sample_sets(4000, distributions, seed)[1] for seed in (1, 1, 2))
    assert np.array_equal(first, again) and not np.array_equal(first, other)
    assert abs(first[:, 0].mean() - 4) < 0.05 and abs(first[:, 0].std() - 0.4) < 0.03
    assert 0.1 <= first[:, 1].min() and first[:, 1].max() <= 1


def test_sweep_metrics_equal_those_of_single_runs():
    names, rows = grid_sets(parse_grid(["c=0.2:0.8:3", "k=2:6:2"]))
    values = run_study(_study(names, METRICS), rows, workers=1)
    for row, result in zip(rows, values):
        run = pogc.simulate(pogc.load(MSD, c=float(row[0]), k=float(row[1])), "c", 5.0, 1e-3, "rk4", every=10)
        expected = evaluate_metrics(run.data[None], run.columns, METRICS)[0]
        assert np.array_equal(result, expected)
    assert np.ptp(values[:, 0]) > 0  # the parameters change the metrics


def test_a_pool_of_processes_gives_the_same_bits_as_one():
    names, rows = sample_sets(24, parse_distributions(["k=normal(4,0.4)", "c=uniform(0.1,1)"]), 5)
    study = _study(names, METRICS)
    assert np.array_equal(run_study(study, rows, workers=1), run_study(study, rows, workers=2))


def test_a_dask_cluster_gives_the_same_bits_as_the_local_run():
    distributed = pytest.importorskip("dask.distributed")
    names, rows = sample_sets(40, parse_distributions(["k=normal(4,0.4)", "c=uniform(0.1,1)"]), 9)
    study = _study(names, METRICS)
    local = run_study(study, rows, workers=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) \
            as cluster:
        remote = run_study(study, rows, scheduler=cluster.scheduler_address)
    assert np.array_equal(local, remote)


def test_the_cli_writes_csv_and_parquet_and_refuses_a_file_it_did_not_write(tmp_path, capsys):
    table = tmp_path / "sweep.csv"
    assert main(["sweep", str(MSD), "--t-end", "2", "--dt", "1e-3", "--grid", "c=0.2:0.8:3",
                 "--metric", "max:v", "-o", str(table), "--workers", "1"]) == 0
    lines = table.read_text().splitlines()
    assert lines[0] == "run,c [N*s/m],max:v [m/s]" and len(lines) == 4  # the header first, units in it
    assert main(["sweep", str(MSD), "--t-end", "2", "--dt", "1e-3", "--grid", "c=0.2:0.8:3",
                 "--metric", "max:v", "-o", str(table), "--workers", "1"]) == 0  # its own: replaced
    pyarrow = pytest.importorskip("pyarrow.parquet")
    parquet = tmp_path / "mc.parquet"
    assert main(["sweep", str(MSD), "--t-end", "2", "--dt", "1e-3", "--samples", "6", "--dist",
                 "k=normal(4,0.4)", "--seed", "3", "-o", str(parquet), "--workers", "1"]) == 0
    read = pyarrow.read_table(parquet)
    assert read.num_rows == 6 and "final:v" in read.column_names
    assert read.schema.field("final:v").metadata == {b"unit": b"m/s"}  # the unit beside the plain name
    assert read.schema.field("k").metadata == {b"unit": b"N/m"}
    foreign = tmp_path / "mine.csv"
    foreign.write_text("my data\n")
    capsys.readouterr()
    assert main(["sweep", str(MSD), "--t-end", "2", "--dt", "1e-3", "--grid", "c=0.2,0.3", "-o", str(foreign)]) == 2
    assert foreign.read_text() == "my data\n" and "Traceback" not in capsys.readouterr().err
    assert main(["sweep", str(MSD), "--t-end", "2", "--dt", "1e-3", "--grid", "nope=1:2:2"]) == 2
    assert main(["sweep", str(MSD), "--t-end", "2", "--dt", "1e-3"]) == 2  # neither grid nor samples


def _measured(tmp_path, true, sigma=0.01, seed=3):
    model = pogc.load(MSD, **true)
    run = pogc.simulate(model, "c", 5.0, 1e-3, "rk4", every=20)
    rng = np.random.default_rng(seed)
    columns = ["v", "F_k"]
    noisy = {c: run.column(c) + rng.normal(0, sigma * np.ptp(run.column(c)), len(run.data)) for c in columns}
    path = tmp_path / "measured.csv"
    buffer = io.StringIO()
    buffer.write("t," + ",".join(columns) + "\n")
    for k, t in enumerate(run.column("t")):
        buffer.write(",".join([repr(float(t))] + [repr(float(noisy[c][k])) for c in columns]) + "\n")
    path.write_text(buffer.getvalue())
    return path


def test_fit_recovers_known_parameters_within_their_intervals(tmp_path, capsys):
    true = {"c": 0.55, "k": 3.2}
    data = _measured(tmp_path, true)
    fitted = tmp_path / "fitted.pog"
    assert main(["fit", str(MSD), "--data", str(data), "--params", "c,k", "--dt", "1e-3", "-o", str(fitted)]) == 0
    out = capsys.readouterr().out
    assert "95 % interval" in out
    lines = [line for line in fitted.read_text().splitlines() if not line.startswith("#")]
    estimates = {}
    for line in lines:
        name, rest = line.split("=", 1)
        value, interval = rest.split("#")
        low, high = (float(x) for x in interval.strip(" []").split(","))
        estimates[name.strip()] = float(value)
        assert low < true[name.strip()] < high, line  # the truth inside its 95 % interval
        assert high - low < 0.05 * true[name.strip()]  # and the interval a narrow one
    # the override file is what --set-file reads: the model with it has the fitted values, exactly
    import json
    from fractions import Fraction

    capsys.readouterr()
    assert main(["derive", str(MSD), "--set-file", str(fitted), "--format", "json"]) == 0
    params = json.loads(capsys.readouterr().out)["params"]
    for name, value in estimates.items():
        assert float(Fraction(params[name]["default"])) == value


def test_set_file_errors_are_positioned(tmp_path, capsys):
    bad = tmp_path / "bad.pog"
    bad.write_text("# fitted\nc = 0.5\nk 3\n")
    assert main(["derive", str(MSD), "--set-file", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:3:1" in err and "NAME = VALUE" in err and "Traceback" not in err


def test_readme_and_docs_name_the_studies():
    text = (ROOT / "docs" / "studies.md").read_text()
    assert "pogc sweep" in text and "pogc fit" in text and "--scheduler" in text


def test_a_file_name_with_a_newline_cannot_add_an_override(tmp_path, capsys):
    data = _measured(tmp_path, {"c": 0.55, "k": 3.2})
    hostile = tmp_path / "m\nk = 1e9\n.csv"
    hostile.write_text(data.read_text())
    fitted = tmp_path / "fitted.pog"
    assert main(["fit", str(MSD), "--data", str(hostile), "--params", "c", "--dt", "1e-3", "-o", str(fitted)]) == 0
    from pogc.compiler.overrides import read_overrides

    assert set(read_overrides(fitted.read_text(), str(fitted))) == {"c"}


def test_two_sweeps_of_one_model_at_once_share_a_fresh_cache(tmp_path):
    """Two `pogc sweep` processes, each with a pool of two workers, all building the same simulator into one
    empty cache at once (a `BrokenProcessPool` was seen once with workers sharing the user's cache, #25):
    both finish, with the same table."""
    import os
    import subprocess
    import sys

    environment = {**os.environ, "POGC_CACHE_DIR": str(tmp_path / "cache")}
    tables = [tmp_path / f"sweep{k}.csv" for k in range(2)]
    processes = [subprocess.Popen([sys.executable, "-m", "pogc", "sweep", str(MSD), "--t-end", "2", "--dt", "1e-3",
                                   "--grid", "c=0.2:0.8:4", "--grid", "k=2:6:3", "--workers", "2", "-o", str(table)],
                                  env=environment, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for table in tables]
    for process in processes:
        out, err = process.communicate()
        assert process.returncode == 0, out + err
    first, second = (table.read_text(encoding="utf-8") for table in tables)
    assert first.split("\n", 1)[1] == second.split("\n", 1)[1]  # the same rows (the banners name the files)
    assert len(first.splitlines()) > 12


@pytest.mark.parametrize("content, expected", [
    ("t,t\n0,0\n1,1\n2,2\n", "twice"),
    ("t,v,v\n0,0,0\n1,1,1\n2,2,2\n", "twice"),
    ("t\n0\n1\n2\n", "nothing measured"),
    ("t,v\n0,0\n1,١\n2,2\n", "not numbers"),  # an Arabic-Indic digit: float() would take it
    ("t,v\n0,0\n1,1_000\n2,2\n", "not numbers"),
    ("t,v\n0,0\n1,nan\n2,2\n", "not numbers"),
    ("t,v\n0,0\n1,=cmd|' /C calc'!A0\n2,2\n", "not numbers"),  # a formula cell: refused, never written back
    (b"t,v\n0,0\n1,\xff\n2,2\n", "not a text file"),
])
def test_fit_data_files_are_refused_with_a_clear_error(content, expected, tmp_path, capsys):
    """Data files as spreadsheets and hostile hands write them (#24 item 6, #30 items 7-8)."""
    data = tmp_path / "data.csv"
    data.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8"))
    status = main(["fit", str(MSD), "--data", str(data), "--params", "c", "--dt", "1e-3", "-o",
                   str(tmp_path / "fitted.pog")])
    err = capsys.readouterr().err
    assert status == 2 and expected in err and "Traceback" not in err, err
    assert not (tmp_path / "fitted.pog").exists()


def test_a_byte_order_mark_is_not_part_of_the_first_column(tmp_path, capsys):
    """Excel's "CSV UTF-8" opens with a BOM: `\\ufefft` was not `t`."""
    run = pogc.simulate(pogc.load(MSD, c=0.5), "c", 2.0, 1e-3, "rk4", every=100)
    rows = "\n".join(f"{t!r},{v!r}" for t, v in zip(run.column("t").tolist(), run.column("v").tolist()))
    data = tmp_path / "data.csv"
    data.write_bytes(b"\xef\xbb\xbf" + f"t,v\n{rows}\n".encode())
    assert main(["fit", str(MSD), "--data", str(data), "--params", "c", "--dt", "1e-3", "-o",
                 str(tmp_path / "fitted.pog")]) == 0, capsys.readouterr().err
    (line,) = [t for t in (tmp_path / "fitted.pog").read_text().splitlines() if t.startswith("c = ")]
    assert abs(float(line.split("=")[1].split("#")[0]) - 0.5) < 1e-9


def test_a_data_file_past_the_size_limit_is_refused_before_it_is_read_whole(tmp_path, capsys):
    data = tmp_path / "data.csv"
    with open(data, "wb") as stream:
        stream.write(b"t,v\n")
        stream.truncate(10 ** 9)  # sparse: what 10^7 rows of a logger take, without the disk
    status = main(["fit", str(MSD), "--data", str(data), "--params", "c", "--dt", "1e-3"])
    err = capsys.readouterr().err
    assert status == 2 and "error[P612]" in err, err


def test_a_sweep_table_opens_with_its_header_for_every_reader(tmp_path):
    """The `# generated by pogc` line on top became pandas' header (cut at the commas of `normal(4,0.4)`) and
    made pyarrow raise (#27 item 4); pogc now knows its table by the header row, and still refuses a CSV of
    the user's that only looks like one."""
    import csv

    table = tmp_path / "mc.csv"
    assert main(["sweep", str(MSD), "--t-end", "2", "--dt", "1e-3", "--samples", "5", "--dist", "k=normal(4,0.4)",
                 "--metric", "max:v", "-o", str(table), "--workers", "1"]) == 0
    rows = list(csv.reader(table.read_text().splitlines()))
    assert rows[0] == ["run", "k [N/m]", "max:v [m/s]"] and [r[0] for r in rows[1:]] == ["0", "1", "2", "3", "4"]
    pyarrow_csv = pytest.importorskip("pyarrow.csv")
    read = pyarrow_csv.read_csv(table)  # pyarrow's defaults: the first row is the header
    assert read.column_names == ["run", "k [N/m]", "max:v [m/s]"] and read.num_rows == 5  # #49 item 10: units
    assert float(np.ptp(read.column("max:v [m/s]").to_numpy())) > 0  # the stiffness moved the peak speed
    assert main(["sweep", str(MSD), "--t-end", "2", "--dt", "1e-3", "--samples", "5", "--dist", "k=normal(4,0.4)",
                 "--metric", "max:v", "-o", str(table), "--workers", "1"]) == 0  # its own: replaced
    for text in ("run,k,max:v\n7,1,2\n", "run,k\n0,1\n", "run,notes\n0,mine\n"):  # not pogc's rows
        mine = tmp_path / "mine.csv"
        mine.write_text(text)
        assert main(["sweep", str(MSD), "--t-end", "2", "--dt", "1e-3", "--grid", "k=2,4", "-o", str(mine)]) == 2
        assert mine.read_text() == text


def test_a_sweep_table_is_remade_from_its_own_provenance(tmp_path, monkeypatch):
    """The Parquet table records every option that decides it (it recorded the grid, t_end and dt only, not
    --input, --set, --method, --metric, --target, --every): running the recorded command gives it again."""
    import shlex

    pyarrow = pytest.importorskip("pyarrow.parquet")
    monkeypatch.chdir(tmp_path)
    first = tmp_path / "first.parquet"
    assert main(["sweep", str(MODELS / "rlc.pog"), "--t-end", "0.01", "--dt", "1e-4", "--grid", "R=1:3:3",
                 "--metric", "max:i", "--metric", "final:v", "--input", "V=step(0.002, 0, 2)", "--set", "C=0.002",
                 "--method", "midpoint", "--every", "2", "--workers", "1", "-o", str(first)]) == 0
    recorded = pyarrow.read_table(first).schema.metadata[b"generated_by"].decode()
    words = shlex.split(recorded.split(": ", 1)[1])
    assert words[:2] == ["pogc", "sweep"]
    for option in ("--input=V=step(0.002, 0, 2)", "--set=C=0.002", "--method=midpoint", "--every=2",
                   "--metric=max:i", "--metric=final:v", "--target=c"):
        assert option in words, option
    again = tmp_path / "again.parquet"
    assert main([*words[1:], "--workers", "1", "-o", str(again)]) == 0
    a, b = (pyarrow.read_table(path).to_pydict() for path in (first, again))
    assert a == b and len(set(a["max:i"])) == 3  # the same table, whose runs differ


def test_a_fitted_file_records_the_run_it_was_fitted_with(tmp_path):
    data = _measured(tmp_path, {"c": 0.55, "k": 3.2})
    fitted = tmp_path / "fitted.pog"
    assert main(["fit", str(MSD), "--data", str(data), "--params", "c", "--dt", "1e-3", "--method", "midpoint",
                 "--input", "F=0", "-o", str(fitted)]) == 0
    banner = fitted.read_text().splitlines()[0]
    for option in ("--dt=0.001", "--method=midpoint", "--input=F=0", "--params=c", f"--data={data}"):
        assert option in banner, (option, banner)


def test_a_chunk_size_sets_the_runs_of_each_task_and_changes_no_result(capsys):
    """#27 item 5: `--chunk-size` (and `chunk_size=`) instead of about four chunks per worker; the same bits."""
    from pogc.analyses.studies import chunks
    from pogc.front.cli import main

    rows = sample_sets(23, parse_distributions(["k=normal(4,0.4)"]), 1)[1]
    assert [len(c) for c in chunks(rows, 2, size=5)] == [5, 5, 5, 5, 3]
    assert [len(c) for c in chunks(rows, 2, run_bytes=10**8, size=5)] == [2] * 11 + [1]  # memory still bounds it
    study = Study(MSD.read_text(), str(MSD), (), (), "c", 0.5, 1e-3, "rk4", 10, (), ("k",),
                  (Metric("final", "v"), Metric("max", "F_k")))
    calls: list[int] = []
    chunked = run_study(study, rows, workers=1, progress=lambda done, total: calls.append(done), chunk_size=5)
    assert calls == [5, 10, 15, 20, 23]
    assert np.array_equal(chunked, run_study(study, rows, workers=1))
    assert main(["sweep", str(MSD), "--t-end", "0.1", "--dt", "1e-3", "--grid", "k=1:2:3", "--chunk-size", "0"]) == 2
    assert "`--chunk-size 0` is not a positive count" in capsys.readouterr().err


def test_the_c_simulator_takes_the_metrics_while_the_run_streams():
    """Every kind of metric, from `Library.run_metrics`, against the same reduction of the rows `run_batch`
    returns: the same bits for final, max, min and ptp; the mean is a compensated sum, so within a few ulps."""
    from pogc.running.simulation import c_library

    model = pogc.load(MSD)
    library = c_library(model)
    params = np.array([library.defaults() * scale for scale in (1.0, 1.3)])
    metrics = [Metric(kind, column) for kind in ("final", "max", "min", "mean", "ptp") for column in ("v", "F_k")]
    kinds = [("final", "max", "min", "mean", "ptp").index(m.kind) for m in metrics]
    columns = [library.columns.index(m.column) for m in metrics]
    streamed = library.run_metrics(5.0, 1e-3, "rk4", params, kinds, columns, every=7)
    rows = library.run_batch(5.0, 1e-3, "rk4", params, every=7)
    expected = evaluate_metrics(rows, library.columns, metrics)
    means = [k for k, m in enumerate(metrics) if m.kind == "mean"]
    others = [k for k in range(len(metrics)) if k not in means]
    assert np.array_equal(streamed[:, others], expected[:, others])
    np.testing.assert_allclose(streamed[:, means], expected[:, means], rtol=1e-14)
    assert streamed[0, 0] != streamed[1, 0] and np.ptp(streamed[0]) > 0  # something moved, and differs


def test_a_long_sweep_run_keeps_no_rows():
    """10^6 steps of every row would be 100 MB of rows in one array (the 867 MB of a 10^7-step sweep on main
    came from them); the streamed metrics allocate a few numbers.  numpy reports its arrays to tracemalloc."""
    import tracemalloc

    names, rows = grid_sets(parse_grid(["c=0.2,0.4"]))
    study = Study(MSD.read_text(), str(MSD), (), (), "c", 1000.0, 1e-3, "rk4", 1, (), names,
                  (Metric("max", "v"), Metric("mean", "F_k")))
    run_study(study, rows[:1], workers=1)  # the library built and loaded before measuring
    tracemalloc.start()
    try:
        values = run_study(study, rows, workers=1)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert values.shape == (2, 2) and values[0, 0] != values[1, 0]
    assert peak < 5_000_000, peak
