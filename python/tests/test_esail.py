"""The Python package against the CLI and its own promises (run by .ci/run after cargo test).

The CLI binary is $ESAIL_BIN, else target/release/esail or target/debug/esail of this
checkout (cargo test builds the debug one)."""

import _thread
import csv
import math
import os
import signal
import struct
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import esail

ROOT = Path(__file__).resolve().parents[2]

# A short deployment whose tethers split (C: several elements per tether).
SPLITTING = {
    "integrator.t_end_s": 2.0,
    "deployment.element_length_m": 2.0,
    "output.interval_s": 0.1,
    "output.geometry_interval_s": 0.5,
}


def cli() -> Path:
    env = os.environ.get("ESAIL_BIN")
    if env:
        assert Path(env).is_file(), f"ESAIL_BIN={env} does not exist"
        return Path(env)
    for profile in ("release", "debug"):
        p = ROOT / "target" / profile / "esail"
        if p.is_file():
            return p
    pytest.skip("no esail binary built (cargo build) and no ESAIL_BIN")


def read_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {name: np.array([float(r[i]) for r in body]) for i, name in enumerate(header)}


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.view(np.int64).tolist() == b.view(np.int64).tolist()


def assert_same_columns(a: dict, b: dict) -> None:
    assert list(a) == list(b)
    for name in a:
        assert same_bits(np.asarray(a[name], dtype=np.float64), b[name]), name


def test_python_and_cli_give_the_same_timeseries_to_the_bit(tmp_path):
    sets = [f"--set={k}={v}" for k, v in SPLITTING.items()]
    out = tmp_path / "cli"
    subprocess.run([str(cli()), "run", "--case", "C", "--out", str(out), "-q", *sets],
                   check=True, capture_output=True)
    files = read_csv(out / "timeseries.csv")

    mem = esail.run("C", set=SPLITTING)
    assert mem.summary["splits"] > 0, "the case must split"
    assert mem.status == "completed"
    assert_same_columns(files, mem.timeseries)
    assert_same_columns(read_csv(out / "geometry.csv"), mem.geometry)

    on_disk = esail.run("C", set=SPLITTING, out=tmp_path / "py")
    assert_same_columns(files, on_disk.timeseries)
    assert (tmp_path / "py" / "timeseries.csv").read_bytes() == (out / "timeseries.csv").read_bytes()
    assert on_disk.summary["splits"] == mem.summary["splits"]


def test_timeseries_columns_are_the_csv_header_as_float64_arrays():
    r = esail.run("A", set={"integrator.t_end_s": 0.5})
    with_units = [n for n in r.timeseries if n.startswith("alpha_deg_")]
    assert with_units == [f"alpha_deg_{j}" for j in range(1, 5)]
    t = r.timeseries["t_s"]
    assert t.dtype == np.float64 and t[0] == 0.0 and t[-1] == 0.5
    assert all(len(v) == len(t) for v in r.timeseries.values())
    assert r.geometry is None and r.wrap is None


def test_to_pandas_round_trips_the_column_names():
    # pandas is optional (docs/guide/python.md); CI installs it, so there this runs.
    pytest.importorskip("pandas")
    r = esail.run("C", set=SPLITTING)
    df = r.to_pandas()
    assert list(df.columns) == list(r.timeseries)
    assert same_bits(df["alpha_deg_1"].to_numpy(), r.timeseries["alpha_deg_1"])
    g = r.to_pandas("geometry")
    assert list(g.columns) == list(r.geometry)


def test_a_bad_key_raises_case_error_naming_the_field():
    with pytest.raises(esail.CaseError) as e:
        esail.run("A", set={"tether.densty_kgpm3": 1440.0})
    assert e.value.field == "tether.densty_kgpm3"
    assert "did you mean `tether.density_kgpm3`" in str(e.value)
    assert isinstance(e.value, ValueError)

    c = esail.case("A")
    c["tether"]["diameter_mm"] = 1.0
    with pytest.raises(esail.CaseError) as e:
        esail.run(c)
    assert e.value.field == "tether.diameter_mm"

    c = esail.case("A")
    c["tether"]["diameter_m"] = -1.0
    with pytest.raises(esail.CaseError) as e:
        esail.run(c)
    assert e.value.field == "tether.diameter_m"
    assert str(e.value).startswith("tether.diameter_m: ")


def test_a_value_of_the_wrong_type_in_set_raises_case_error_naming_the_key():
    with pytest.raises(esail.CaseError) as e:
        esail.run("A", set={"tether.count": 2.5})
    assert e.value.field == "tether.count"
    with pytest.raises(esail.CaseError) as e:
        esail.run("A", set={"integrator.dt_s": "small"})
    assert e.value.field == "integrator.dt_s"
    assert "expected a number, found string" in str(e.value)
    with pytest.raises(esail.CaseError) as e:
        esail.run("A", set={"integrator.dt_s": object()})
    assert e.value.field == "integrator.dt_s"


def test_errors_name_pythons_arguments_not_the_clis_flags(tmp_path):
    with pytest.raises(esail.CaseError) as e:
        esail.run("A", set={"tether.count": 10**20})
    assert "too large" in str(e.value) and "string" not in str(e.value)
    with pytest.raises(esail.CaseError) as e:
        esail.run("A", set={"integrator.max_iterations": 2.5})
    assert str(e.value).startswith('set={"integrator.max_iterations": 2.5}: '), str(e.value)
    out = tmp_path / "o"
    sets = {"integrator.t_end_s": 0.01, "output.interval_s": 0.01}
    esail.run("A", set=sets, out=out)
    with pytest.raises(FileExistsError) as e:
        esail.run("A", set=sets, out=out)
    message = str(e.value)
    assert "force=True" in message and "esail.resume(" in message, message
    assert "--" not in message, message
    with pytest.raises(ValueError) as e:
        esail.resume(out, set={"tether.count": 2})
    assert "set=" in str(e.value) and "--set" not in str(e.value), str(e.value)


def test_bad_arguments_raise_type_and_file_not_found_errors(tmp_path):
    for bad in (3, 2.5, None, ["A"]):
        with pytest.raises(TypeError):
            esail.run(bad)
    with pytest.raises(FileNotFoundError):
        esail.run(tmp_path / "missing.toml")
    with pytest.raises(FileNotFoundError):
        esail.run("no-such-case")
    with pytest.raises(FileNotFoundError):
        esail.load(tmp_path / "missing.toml")
    with pytest.raises(FileNotFoundError):
        esail.resume(tmp_path / "no-run")
    with pytest.raises(esail.CaseError):
        esail.case("Z")
    with pytest.raises(ValueError):
        esail.run("A", threads=0)


def test_threads_mean_what_the_clis_threads_mean():
    # 4 x 150 elements: over the size at which the per-tether work goes to the workers.
    sets = {"integrator.t_end_s": 0.002, "output.interval_s": 0.0005,
            "tether.initial_elements": 150}
    one = esail.run("A", set=sets, threads=1)
    two = esail.run("A", set=sets, threads=2)
    for name, column in one.timeseries.items():
        assert np.array_equal(column, two.timeseries[name], equal_nan=True), name
    with pytest.warns(RuntimeWarning, match="threads=1000000 is more than the"):
        many = esail.run("A", set=sets, threads=1_000_000)
    assert np.array_equal(many.timeseries["alpha_deg_1"], one.timeseries["alpha_deg_1"])


def test_cases_case_load_and_dumps_agree(tmp_path):
    names = esail.cases()
    assert list(names) == list("ABCDEFGHIJ") + ["deploy-2km", "deploy-20km", "sail-100x20km", "esail-160m", "esail-tilted", "esail-deploy-2km", "esail-sail-100x20km", "retrieve-160m", "retrieve-160m-constant"]
    assert "thrust" in names["E"]
    e = esail.case("E")
    assert e["thrust"]["force_n"] == 0.005
    path = tmp_path / "e.toml"
    path.write_text(esail.dumps(e))
    assert esail.load(path) == e
    r = esail.run(path, set={"integrator.t_end_s": 0.2})
    assert r.summary["case"] == "E"


def test_a_numerical_failure_raises_simulation_error_with_the_partial_result():
    with pytest.raises(esail.SimulationError) as e:
        esail.run("A", set={"integrator.max_iterations": 1, "integrator.tolerance": 1e-12,
                            "integrator.t_end_s": 1.0})
    r = e.value.result
    assert r.status == "failed"
    assert "Newton did not converge" in str(e.value)
    assert r.timeseries["t_s"][0] == 0.0, "the initial row is kept"


def test_a_run_in_a_thread_does_not_block_another_thread():
    long = {"integrator.t_end_s": 12.0, "deployment.element_length_m": 2.0}
    done = {}

    def background():
        done["long"] = esail.run("C", set=long)

    t = threading.Thread(target=background)
    t.start()
    time.sleep(0.2)
    short = esail.run("A", set={"integrator.t_end_s": 0.2})
    still_running = t.is_alive()
    t.join()
    assert short.status == "completed" and done["long"].status == "completed"
    assert still_running, "the short run had to wait for the long one (GIL held?)"


@pytest.mark.parametrize("threads", [None, 2])
def test_ctrl_c_raises_keyboard_interrupt_and_leaves_a_resumable_run_directory(tmp_path, threads):
    # A shell starts a background job with SIGINT ignored; Python then installs no handler and
    # interrupt_main does nothing. Install Python's own, as the interactive interpreter has it.
    # The run steps on a pool worker either way, and Python sees signals on its main thread
    # only: the wait for the run must look for them.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _ctrl_c_check(tmp_path, threads)
    finally:
        signal.signal(signal.SIGINT, previous)


def _ctrl_c_check(tmp_path, threads):
    out = tmp_path / "run"
    # Far longer than the 0.5 s before the signal on any build (a release build runs 12 s
    # of this case in about 0.45 s); the resume below then ends shortly after the stop.
    t_end = 600.0
    sets = {"integrator.t_end_s": t_end, "deployment.element_length_m": 2.0}
    timer = threading.Timer(0.5, _thread.interrupt_main)
    timer.start()
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        esail.run("C", set=sets, out=out, threads=threads)
        time.sleep(30)  # the run ended before the signal: fail below, not here
    assert time.monotonic() - started < 5.0, "Ctrl-C took too long"
    import json
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert summary["t_final_s"] < t_end
    assert (out / "checkpoint").is_file()
    # Two output rows (0.5 s apart) past the stop.
    end = (math.floor(summary["t_final_s"] / 0.5) + 2) * 0.5
    r = esail.resume(out, set={"integrator.t_end_s": end})
    assert r.status == "completed"
    t = r.timeseries["t_s"]
    assert t[-1] == end and np.all(np.diff(t) > 0)
