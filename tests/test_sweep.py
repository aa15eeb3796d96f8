"""Sweeps and the results store: specs and their keys, atomic and exactly-once storage, resume,
failures, interrupts, the tidy table and its CSV, and real Dask clusters (a LocalCluster of two
worker processes, a worker killed mid-sweep; the Slurm job script)."""

import argparse
import hashlib
import io
import json
import logging
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import deltamix
from deltamix import System, theory
from deltamix.engines.results import SimulationResult, TimeSeries
from deltamix.sweeps import (
    DaskExecutor,
    LocalProcessExecutor,
    ResultsStore,
    RunSpec,
    SpecError,
    SweepInterrupted,
    add_executor_arguments,
    execute,
    executor_for,
    executor_options,
    executor_from_arguments,
    parquet_available,
    read_csv,
    run_sweep,
    slurm_cluster,
)


def _importable(name):
    try:
        __import__(name)
    except ImportError:
        return False
    return True


HAVE_DSMC = _importable("deltamix.engines.dsmc")
HAVE_MD = _importable("deltamix.engines.md")
needs_simulation = pytest.mark.skipif(not (HAVE_DSMC or HAVE_MD),
                                      reason="needs deltamix.dsmc or deltamix.md: real runs of seconds to kill a worker in")


def case_one(alpha=0.7, phi=0.0):
    """The paper's Case I: m1/m2 = 1/2, σ1 = 2σ2, x1 = ½, common α and Δ."""
    return System([0.5, 1.0], [2.0, 1.0], [0.5, 0.5], dim=2, phi=phi, alpha=alpha, delta=1.0)


def theory_specs(alphas=(0.4, 0.5, 0.6, 0.7, 0.8, 0.9)):
    return [RunSpec(case_one(alpha), "theory") for alpha in alphas]


def file_states(run_dir):
    """(name, mtime_ns, bytes) of every file of a run directory."""
    return sorted((p.name, p.stat().st_mtime_ns, p.read_bytes()) for p in run_dir.iterdir())


# -- RunSpec -------------------------------------------------------------------------------------


def test_spec_key_is_the_documented_hash_and_equal_specs_share_it():
    system = case_one()
    spec = RunSpec(system, "dsmc", {"particles": 1000, "collisions_per_particle": 50}, seed=3)
    same = RunSpec(system.to_dict(), "dsmc", {"collisions_per_particle": 50.0, "particles": 1000.0}, seed=3)
    assert spec == same and hash(spec) == hash(same) and spec.key() == same.key()
    text = json.dumps({"spec": spec.to_dict(), "version": deltamix.__version__}, sort_keys=True, separators=(",", ":"))
    assert spec.key() == "dsmc-" + hashlib.sha256(text.encode()).hexdigest()[:24]
    # every field of the spec, and the version, changes the key
    others = [
        spec.replace(seed=4),
        spec.replace(method="md"),
        spec.replace(parameters={"particles": 1001, "collisions_per_particle": 50}),
        spec.replace(system=system.replace(alpha=0.71)),
    ]
    assert len({spec.key()} | {other.key() for other in others}) == 5
    assert spec.key(version="0.0.0") != spec.key()


def test_spec_key_is_stable_across_processes_and_pickles():
    import pickle

    spec = RunSpec(case_one(), "theory")
    assert pickle.loads(pickle.dumps(spec)) == spec
    code = ("from deltamix.sweeps import RunSpec; from deltamix import System;"
            "print(RunSpec(System([0.5, 1.0], [2.0, 1.0], [0.5, 0.5], alpha=0.7, delta=1.0), 'theory').key())")
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env={**os.environ, "PYTHONHASHSEED": "12345"})
    assert other.stdout.strip() == spec.key()


@pytest.mark.parametrize("arguments, field", [
    (dict(method="lattice"), "method"),
    (dict(method="dsmc", parameters={"collisions_per_particle": 10}), "parameters.particles"),
    (dict(method="dsmc", parameters={"particles": 0, "collisions_per_particle": 10}), "parameters.particles"),
    (dict(method="md", parameters={"particles": 10.5, "collisions_per_particle": 10}), "parameters.particles"),
    (dict(method="dsmc", parameters={"particles": 100, "collisions_per_particle": -1}), "parameters.collisions_per_particle"),
    (dict(method="md", parameters={"particles": 100, "collisions_per_particle": 1, "snapshots": "../x.gsd"}),
     "parameters.snapshots"),
    (dict(method="theory", seed=-1), "seed"),
    (dict(method="theory", seed=True), "seed"),
    (dict(method="theory", parameters={"approximation": object()}), "parameters"),
])
def test_bad_specs_are_refused_naming_the_field(arguments, field):
    with pytest.raises(SpecError) as error:
        RunSpec(case_one(), **arguments)
    assert error.value.field == field and str(error.value).startswith(field + ":")


def test_bad_system_in_a_spec_is_refused_by_the_system_validation():
    data = case_one().to_dict()
    data["collisions"]["alpha"] = 1.5
    with pytest.raises(deltamix.SystemError, match="collisions.alpha"):
        RunSpec(data, "theory")


def test_execute_theory_is_exactly_deltamix_theory():
    spec = RunSpec(case_one(0.6, phi=0.1), "theory")
    expected = theory.steady_state(case_one(0.6, phi=0.1))
    result = execute(spec)
    assert result["T_star"] == expected.T_star
    assert result["gamma"] == [float(g) for g in expected.gamma]
    assert result["T_ratio"] == expected.T_ratio
    json.dumps(result, allow_nan=False)


# -- the store -----------------------------------------------------------------------------------


def test_store_save_load_and_refusal_of_a_foreign_directory(tmp_path):
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("not a store")
    with pytest.raises(ValueError, match="not a deltamix results store"):
        ResultsStore(tmp_path / "other")
    with pytest.raises(FileNotFoundError):
        ResultsStore(tmp_path / "missing", create=False)

    store = ResultsStore(tmp_path / "store")
    spec = theory_specs([0.7])[0]
    assert not store.has(spec) and len(store) == 0
    assert store.save(spec, theory.steady_state(spec.to_system()))
    assert store.has(spec) and spec in store and store.keys() == [spec.key()]
    run = store.load_run(spec)
    assert run.spec == spec and run.result == execute(spec)
    assert {"spec.json", "result.json", "metadata.json"} <= set(run.files)
    assert run.metadata["version"] == deltamix.__version__ and run.metadata["key"] == spec.key()
    before = file_states(run.path)
    assert not store.save(spec, {"T_star": -1.0})  # a stored run is never overwritten
    assert file_states(run.path) == before
    assert store.remove(spec) and not store.has(spec)


def test_two_writers_of_one_run_store_it_exactly_once(tmp_path):
    store = ResultsStore(tmp_path / "store")
    spec = theory_specs([0.7])[0]
    with store.writing(spec) as first, store.writing(spec) as second:
        assert first.path != second.path and first.path.parent == store.path / "_tmp"
        assert not store.has(spec)  # being written is not stored
        assert first.commit({"T_star": 1.0})
        assert not second.commit({"T_star": 2.0})
    assert store.load(spec)["T_star"] == 1.0
    assert store.keys() == [spec.key()] and store.temporaries() == []


def test_a_crashed_writer_leaves_a_temporary_directory_that_is_ignored_and_cleaned(tmp_path):
    store = ResultsStore(tmp_path / "store")
    spec = theory_specs([0.7])[0]
    # A writer that dies mid-run: a real process that opens the run and is killed before commit.
    code = (f"import os, signal; from deltamix.sweeps import ResultsStore, RunSpec; import json;"
            f"store = ResultsStore({str(store.path)!r}); spec = RunSpec.from_dict(json.loads({spec.canonical_json()!r}));"
            f"context = store.writing(spec); pending = context.__enter__(); (pending.path / 'series.json').write_text('[1, 2');"
            f"os.kill(os.getpid(), signal.SIGKILL)")
    crashed = subprocess.run([sys.executable, "-c", code])
    assert crashed.returncode == -signal.SIGKILL
    leftovers = store.temporaries()
    assert len(leftovers) == 1 and leftovers[0].name.startswith(spec.key() + ".")
    assert not store.has(spec) and store.keys() == [] and len(store.table()) == 0
    # one of our own (a live writer) is not touched by the cleaning
    with store.writing(spec) as live:
        assert store.remove_stale_temporaries() == leftovers
        assert store.temporaries() == [live.path]
    report = run_sweep([spec], store, progress=False, workers=1)
    assert report.ok and store.has(spec) and store.temporaries() == []


def test_failures_are_recorded_and_retried(tmp_path):
    store = ResultsStore(tmp_path / "store")
    heating = RunSpec(case_one(1.0), "theory")  # α = 1 with Δ > 0: no steady state
    specs = theory_specs([0.5, 0.9]) + [heating]
    stream = io.StringIO()
    report = run_sweep(specs, store, progress=stream, workers=2)
    assert not report.ok and [f.spec for f in report.failed] == [heating]
    assert "NoSteadyStateError" in report.failed[0].error and "Traceback" in report.failed[0].traceback
    assert heating.key() in stream.getvalue() and "alpha=1" in stream.getvalue()
    assert sorted(store.keys()) == sorted(s.key() for s in specs[:2])
    record = store.failure(heating)
    assert record["spec"] == heating.to_dict() and record["attempts"] == 1
    assert "heats forever" in record["error"]
    again = run_sweep(specs, store, progress=False, workers=1)  # the failure does not block a retry
    assert again.already_stored == 2 and len(again.failed) == 1 and store.failure(heating)["attempts"] == 2
    store.save(heating, {"T_star": None})  # once stored, the failure is gone
    assert store.failure(heating) is None and store.failures() == []


def test_interrupted_sweep_resumes_without_recomputing_stored_runs(tmp_path):
    store = ResultsStore(tmp_path / "store")
    specs = theory_specs(np.linspace(0.3, 0.95, 12))
    first = run_sweep(specs[:6], store, progress=False, workers=2)
    assert first.ok and len(first.stored) == 6
    before = {spec.key(): file_states(store.run_path(spec)) for spec in specs[:6]}
    second = run_sweep(specs + specs[:3], store, progress=False, workers=2)  # duplicates run once
    assert second.ok and second.total == 12 and second.already_stored == 6
    assert sorted(s.key() for s in second.stored) == sorted(s.key() for s in specs[6:])
    assert {key: file_states(store.run_path(key)) for key in before} == before  # untouched
    assert sorted(store.keys()) == sorted(s.key() for s in specs)
    third = run_sweep(specs, store, progress=False)
    assert third.ok and third.already_stored == 12 and third.stored == []


class _InterruptAfter(io.StringIO):
    """A progress stream that sends this process SIGINT (a Ctrl-C) after ``lines`` progress lines."""

    def __init__(self, lines):
        super().__init__()
        self.lines = lines

    def write(self, text):
        written = super().write(text)
        if self.getvalue().count(" runs (") >= self.lines and self.lines:
            self.lines = 0
            os.kill(os.getpid(), signal.SIGINT)
        return written


def test_ctrl_c_cancels_the_pending_runs_and_reports_what_was_stored(tmp_path):
    store = ResultsStore(tmp_path / "store")
    specs = theory_specs(np.linspace(0.3, 0.95, 40))
    with pytest.raises(SweepInterrupted) as interrupted:
        run_sweep(specs, store, progress=_InterruptAfter(2), workers=1)
    report = interrupted.value.report
    assert isinstance(interrupted.value, KeyboardInterrupt) and report.interrupted
    assert len(report.stored) >= 2 and len(report.not_run) >= 1
    assert len(report.stored) + len(report.not_run) == 40 and not report.failed
    assert sorted(store.keys()) == sorted(s.key() for s in report.stored)
    resumed = run_sweep(specs, store, progress=False, workers=2)
    assert resumed.ok and resumed.already_stored == len(report.stored)
    assert sorted(s.key() for s in resumed.stored) == sorted(s.key() for s in report.not_run)
    assert store.temporaries() == []


# -- the table -----------------------------------------------------------------------------------

SYSTEM_COLUMNS = [
    "key", "method", "version", "seed", "dim", "phi", "species", "mass_1", "mass_2", "diameter_1", "diameter_2",
    "fraction_1", "fraction_2", "mass_ratio", "diameter_ratio", "alpha_11", "alpha_12", "alpha_22",
    "delta_11", "delta_12", "delta_22", "chi_11", "chi_12", "chi_22",
]
RESULT_COLUMNS = [
    "T_star", "T_star_err", "gamma_1", "gamma_2", "gamma_1_err", "gamma_2_err", "T_ratio", "T_ratio_err",
    "kurtosis_1", "kurtosis_2", "kurtosis_1_err", "kurtosis_2_err", "temperatures_1", "temperatures_2",
    "temperatures_1_err", "temperatures_2_err", "collisions", "wall_seconds",
]


def synthetic_simulation(system, seed):
    """A SimulationResult over made-up series (T_i fluctuating about known means), to exercise
    the storage of simulation results without running an engine."""
    rng = np.random.default_rng(seed)
    n = 400
    unit = 0.5 * system.mean_mass * system.delta_scale**2
    temperatures = unit * (np.array([2.0, 1.6]) + 0.05 * rng.standard_normal((n, 2)))
    counts = np.cumsum(rng.integers(0, 50, (n, 2, 2)), axis=0)
    series = TimeSeries(np.arange(n) * 0.1, temperatures, -0.05 + 0.01 * rng.standard_normal((n, 2)), counts,
                        extra={"compressibility_factor": 1.2 + 0.01 * rng.standard_normal(n)})
    return SimulationResult(system, "dsmc", {"particles": 1000, "collisions_per_particle": 10}, seed,
                            deltamix.__version__, series, int(counts[-1].sum()), 1.5,
                            extra={"g_r": rng.random((2, 2, 100)).tolist(), "chi_measured": [[1.1, 1.2], [1.2, 1.3]]})


def test_table_schema_values_and_csv_round_trip(tmp_path):
    store = ResultsStore(tmp_path / "store")
    specs = theory_specs([0.4, 0.7]) + [RunSpec(case_one(0.7, phi=0.1), "theory")]
    assert run_sweep(specs, store, progress=False, workers=2).ok
    simulated_spec = RunSpec(case_one(0.7), "dsmc", {"particles": 1000, "collisions_per_particle": 10}, seed=5)
    simulated = synthetic_simulation(case_one(0.7), seed=5)
    assert store.save(simulated_spec, simulated)

    table = store.table(specs + [simulated_spec])
    assert len(table) == 4 and table.columns[:len(SYSTEM_COLUMNS)] == SYSTEM_COLUMNS
    assert table.columns[len(SYSTEM_COLUMNS):len(SYSTEM_COLUMNS) + 2] == ["particles", "collisions_per_particle"]
    assert table.columns[len(SYSTEM_COLUMNS) + 2:len(SYSTEM_COLUMNS) + 2 + len(RESULT_COLUMNS)] == RESULT_COLUMNS
    assert {"converged", "residual", "scaled_T", "compressibility_factor", "compressibility_factor_err",
            "chi_measured_11", "chi_measured_12", "chi_measured_22"} <= set(table.columns)
    assert "g_r" not in "".join(table.columns)  # large values stay out of the table

    for row, spec in zip(table.rows[:3], specs):
        expected = theory.steady_state(spec.to_system())
        assert row["method"] == "theory" and row["key"] == spec.key()
        assert row["T_star"] == expected.T_star and row["T_ratio"] == expected.T_ratio
        assert [row["gamma_1"], row["gamma_2"]] == [float(g) for g in expected.gamma]
        assert row["mass_ratio"] == 0.5 and row["diameter_ratio"] == 2.0 and row["T_star_err"] is None
        assert [row["chi_11"], row["chi_12"], row["chi_22"]] == [float(c) for c in spec.to_system().chi[np.triu_indices(2)]]
    averages = simulated.averages()
    row = table[3]
    assert row["method"] == "dsmc" and row["particles"] == 1000 and row["collisions"] == simulated.collisions
    assert row["T_star"] == averages["T_star"] and row["T_star_err"] == averages["T_star_err"] > 0
    assert [row["kurtosis_1_err"], row["kurtosis_2_err"]] == averages["kurtosis_err"]
    assert row["wall_seconds"] == 1.5
    assert table.where(method="theory", phi=0.1)["T_star"].tolist() == [table[2]["T_star"]]
    assert np.isnan(table["T_star_err"][:3]).all()

    path = table.to_csv(tmp_path / "runs.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header == table.columns
    back = read_csv(path)
    assert back.columns == table.columns and back.rows == table.rows  # full precision, None ↔ empty
    # the full simulation comes back from its files
    loaded = store.load_simulation(simulated_spec)
    assert loaded.averages() == averages and loaded.extra["g_r"] == simulated.extra["g_r"]
    assert store.load_run(simulated_spec).result["outputs"] == {"series": "series.json", "g_r": "large_outputs.json"}


def test_parquet_is_skipped_cleanly_without_pyarrow(tmp_path):
    if parquet_available():
        pytest.skip("pyarrow is installed (see the round-trip test)")
    store = ResultsStore(tmp_path / "store")
    store.save(theory_specs([0.7])[0], theory.steady_state(case_one()))
    written = store.table().export(tmp_path / "runs")
    assert written == [tmp_path / "runs.csv"] and not (tmp_path / "runs.parquet").exists()
    with pytest.raises(RuntimeError, match="pyarrow"):
        store.table().to_parquet(tmp_path / "runs.parquet")


def test_parquet_round_trip(tmp_path):
    pyarrow_parquet = pytest.importorskip("pyarrow.parquet")
    store = ResultsStore(tmp_path / "store")
    store.save(theory_specs([0.7])[0], theory.steady_state(case_one()))
    table = store.table()
    written = table.export(tmp_path / "runs")
    assert pyarrow_parquet.read_table(written[1]).to_pylist() == table.rows


# -- Dask ----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=logging.CRITICAL) as local:
        yield local


def test_sweep_through_a_dask_scheduler(cluster, tmp_path):
    store = ResultsStore(tmp_path / "store")
    specs = theory_specs(np.linspace(0.3, 0.95, 10))
    with executor_for(scheduler=cluster.scheduler_address) as executor:
        assert isinstance(executor, DaskExecutor)
        worker_pids = set(executor.client.run(os.getpid).values())
        report = run_sweep(specs, store, executor, progress=False)
    assert report.ok and len(report.stored) == 10 and report.already_stored == 0
    assert len(worker_pids) == 2 and {store.load_run(spec).metadata["pid"] for spec in specs} <= worker_pids
    for spec in specs:
        assert store.load(spec) == execute(spec)


def _kill_first_worker_in_flight(store, pids, killed, deadline=60.0, in_run=0.3):
    """Waits until a worker process — one of ``pids``, or with None any process but this one —
    is writing a run in ``store`` (its temporary directory exists), lets it run ``in_run``
    seconds, kills it with SIGKILL and records whether the run was still in flight (its
    temporary directory not yet renamed)."""
    stop = time.monotonic() + deadline
    while time.monotonic() < stop:
        for path in store.temporaries():
            writer = store.temporary_writer(path)
            if writer is not None and (writer[2] in pids if pids is not None else writer[2] != os.getpid()):
                time.sleep(in_run)
                os.kill(writer[2], signal.SIGKILL)
                killed.update(key=writer[0], pid=writer[2], in_flight=path.exists())
                return
        time.sleep(0.01)


def slow_specs(count):
    """Real simulation runs of one to a few seconds each (DSMC if it is there — 4·10⁷ collisions,
    ≈ 2 s at the engine's 2·10⁷ collisions/s —, else MD of the Case I mixture at φ = 0.1), long
    enough that a worker killed 0.3 s into one is surely still running it, and the pair
    collisions a complete run does."""
    if HAVE_DSMC:
        parameters = {"particles": 20000, "collisions_per_particle": 4000}
        specs = [RunSpec(case_one(0.7), "dsmc", parameters, seed=seed) for seed in range(count)]
    else:
        parameters = {"particles": 1000, "collisions_per_particle": 300}
        specs = [RunSpec(case_one(0.7, phi=0.1), "md", parameters, seed=seed) for seed in range(count)]
    return specs, parameters["particles"] * parameters["collisions_per_particle"] // 2


@needs_simulation
def test_worker_killed_mid_sweep_loses_nothing_and_stores_every_run_once(cluster, tmp_path):
    import distributed

    store = ResultsStore(tmp_path / "store")
    specs, collisions = slow_specs(6)
    with distributed.Client(cluster) as client:
        pids = set(client.run(os.getpid).values())
        killed = {}
        killer = threading.Thread(target=_kill_first_worker_in_flight, args=(store, pids, killed))
        killer.start()
        report = run_sweep(specs, store, DaskExecutor(client), progress=False)
        killer.join()
    assert killed.get("in_flight"), "the worker was not killed while running"
    assert report.ok and len(report.stored) == 6 and not report.failed
    assert sorted(store.keys()) == sorted(spec.key() for spec in specs)  # each run once
    assert store.temporaries() == [] and report.removed_temporaries >= 1
    rerun = store.load_run(killed["key"])
    assert rerun.metadata["pid"] != killed["pid"]  # the lost run was redone by another worker
    assert rerun.result["collisions"] == collisions and not rerun.result["interrupted"]  # complete


@needs_simulation
def test_local_worker_killed_mid_sweep_is_restarted(tmp_path):
    store = ResultsStore(tmp_path / "store")
    specs, collisions = slow_specs(4)
    executor = LocalProcessExecutor(2)
    try:
        killed = {}
        killer = threading.Thread(target=_kill_first_worker_in_flight, args=(store, None, killed))
        killer.start()
        report = run_sweep(specs, store, executor, progress=False)
        killer.join()
    finally:
        executor.shutdown()
    assert killed.get("in_flight") and report.restarts == 1
    assert report.ok and sorted(store.keys()) == sorted(spec.key() for spec in specs)
    assert store.temporaries() == []
    assert all(store.load(spec)["collisions"] == collisions for spec in specs)


# -- Slurm and the command line ------------------------------------------------------------------


def parse(arguments):
    parser = add_executor_arguments(argparse.ArgumentParser(prog="deltamix reproduce"))
    return parser, parser.parse_args(arguments)


def test_slurm_options_map_onto_the_job_script():
    pytest.importorskip("dask_jobqueue")
    _, args = parse(["--slurm", "--slurm-queue", "short", "--slurm-cores", "4", "--slurm-memory", "8GB",
                     "--slurm-walltime", "02:30:00", "--slurm-jobs", "3"])
    options = executor_options(args)
    assert options == {"slurm": {"queue": "short", "cores": 4, "memory": "8GB", "walltime": "02:30:00", "jobs": 3}}
    slurm = dict(options["slurm"])
    jobs = slurm.pop("jobs")
    with slurm_cluster(**slurm, scheduler_options={"dashboard_address": ":0"}) as cluster:
        script = cluster.job_script()
    lines = script.splitlines()
    for directive in ("#SBATCH -p short", "#SBATCH --cpus-per-task=4", "#SBATCH --mem=8G", "#SBATCH -t 02:30:00",
                      "#SBATCH -J deltamix"):
        assert directive in lines, script
    command = lines[-1]
    assert command.startswith(sys.executable + " -m distributed.cli.dask_worker")
    assert "--nworkers 4" in command and "--nthreads 1" in command  # one single-threaded run per core
    assert jobs == 3
    _, defaults = parse(["--slurm"])
    assert executor_options(defaults) == {"slurm": {"queue": None, "cores": 1, "memory": "4GB",
                                                    "walltime": "01:00:00", "jobs": 1}}


def test_executor_options_local_and_scheduler():
    assert executor_options(parse([])[1]) == {"workers": None}
    assert executor_options(parse(["--workers", "3"])[1]) == {"workers": 3}
    assert executor_options(parse(["--scheduler", "tcp://10.0.0.1:8786"])[1]) == {"scheduler": "tcp://10.0.0.1:8786"}
    with executor_for(workers=1) as executor:
        assert isinstance(executor, LocalProcessExecutor) and executor.submit(os.getpid).result() != os.getpid()


@pytest.mark.parametrize("arguments, message", [
    (["--workers", "0"], "argument --workers: must be a positive integer, got '0'"),
    (["--slurm", "--slurm-cores", "two"], "argument --slurm-cores: must be a positive integer, got 'two'"),
    (["--slurm", "--slurm-memory", "lots"], "argument --slurm-memory: must be a memory size"),
    (["--slurm", "--slurm-walltime", "1h"], "argument --slurm-walltime: must be a Slurm time limit"),
    (["--slurm-queue", "short"], "--slurm-queue: needs --slurm"),
    (["--slurm", "--scheduler", "tcp://x:1"], "--scheduler and --slurm: give one of them, not both"),
    (["--workers", "2", "--scheduler", "tcp://x:1"], "--workers: applies to local runs only"),
])
def test_bad_executor_options_exit_2_with_one_line(arguments, message, capsys):
    parser = add_executor_arguments(argparse.ArgumentParser(prog="deltamix reproduce"))
    with pytest.raises(SystemExit) as exit_:
        executor_from_arguments(parser.parse_args(arguments), parser)
    assert exit_.value.code == 2
    out, err = capsys.readouterr()
    assert out == "" and message in err.splitlines()[-1]
