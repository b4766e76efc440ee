"""The Python module against the command line (docs/python.md).

Run by ctest (python.pytest) with PYTHONPATH at the build's package,
FIBREFLOW_COMMAND the built command and FIBREFLOW_SOURCE_DIR the checkout.
What the command writes is the reference: the same case run from Python
must write the same bytes (wall-clock fields aside) and return them as
arrays and tables.
"""

import json
import os
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import fibreflow

SOURCE = Path(os.environ.get("FIBREFLOW_SOURCE_DIR", Path(__file__).resolve().parents[2]))
COMMAND = os.environ.get("FIBREFLOW_COMMAND", "fibreflow")
DATA = SOURCE / "tests" / "data"


def cli(*args, check=True):
    return subprocess.run([COMMAND, *map(str, args)], capture_output=True, text=True, check=check)


def without_clock(summary: dict) -> dict:
    """summary.json less what depends on the wall clock or the folder, and
    the flow's description, which says whether the field was solved or read
    from the cache the first of the two runs wrote."""
    drop = {"wall_time_s", "integration_wall_time_s", "started", "finished", "output_folder",
            "threads", "host"}
    out = {}
    for key, value in summary.items():
        if key in drop or key.endswith("wall_time_s") or key.endswith("_utc"):
            continue
        if key == "flow" and isinstance(value, str):  # the description, not the [flow] table
            continue
        out[key] = without_clock(value) if isinstance(value, dict) else value
    return out


def test_run_writes_and_returns_what_the_command_writes(tmp_path):
    case_file = SOURCE / "examples" / "slot" / "kraft_straight.toml"
    cli("run", case_file, "-o", tmp_path / "cli", "--quiet")
    result = fibreflow.run(fibreflow.load(case_file), tmp_path / "py")
    for name in ("time_series.csv", "shapes.csv"):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    # The arrays are the run's own, kept in memory as it wrote its rows, and
    # the command's CSV value for value (round-trip decimal), dtypes too.
    for name, arrays in (("time_series.csv", result.time_series), ("shapes.csv", result.shapes)):
        reference = pd.read_csv(tmp_path / "cli" / name, float_precision="round_trip")
        assert list(arrays) == list(reference.columns), name
        for column in reference.columns:
            expected = reference[column].to_numpy()
            assert arrays[column].dtype == expected.dtype, (name, column)
            assert np.array_equal(arrays[column], expected), (name, column)
    cli_summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert without_clock(result.summary) == without_clock(cli_summary)
    assert result.report["status"] == "completed"
    assert result.report["contact_outcome"] == cli_summary.get("contact", {}).get(
        "outcome", result.report["contact_outcome"])
    t, x, y = result.shape_at(0)
    assert t == 0.0 and len(x) == len(y) > 2


def test_a_case_from_a_dict_runs_as_its_file(tmp_path):
    case_file = SOURCE / "examples" / "slot" / "kraft_straight.toml"
    from_file = fibreflow.run(case_file, tmp_path / "file")
    tables = fibreflow.load(case_file).tables
    from_dict = fibreflow.run(fibreflow.from_dict(tables, case_file), tmp_path / "dict")
    assert (tmp_path / "file" / "time_series.csv").read_bytes() == (
        tmp_path / "dict" / "time_series.csv").read_bytes()
    assert from_dict.summary["status"] == from_file.summary["status"]


def test_with_changes_a_key_and_leaves_the_case_alone():
    case = fibreflow.load(SOURCE / "examples" / "slot" / "kraft_straight.toml")
    longer = case.with_(fibre={"length": 2.4e-3}, contact={"rule": "continued"})
    assert longer.check()["fibre"]["length"] == pytest.approx(2.4e-3)
    assert longer.check()["contact"]["rule"] == "continued"
    assert case.check()["fibre"]["length"] == pytest.approx(case.tables["fibre"]["length"])
    assert longer.tables["fibre"]["diameter"] == case.tables["fibre"]["diameter"]
    # None removes a key: its default comes back.
    assert "modes" in case.tables["fibre"]
    assert longer.with_(fibre={"modes": None}).check()["fibre"]["modes"] >= 0


def test_bad_input_raises_with_the_key_and_the_exit_status(tmp_path):
    case = fibreflow.load(SOURCE / "examples" / "slot" / "kraft_straight.toml")
    with pytest.raises(fibreflow.InputError) as raised:
        fibreflow.run(case.with_(fibre={"length": -1.0}), tmp_path / "out")
    assert raised.value.status == 2
    assert "[fibre] length" in str(raised.value)
    assert isinstance(raised.value, fibreflow.Error)
    # The command refuses the same case with the same status.
    bad = tmp_path / "bad.toml"
    bad.write_text(case.with_(fibre={"length": -1.0}).text)
    assert cli("run", bad, "-o", tmp_path / "cli", check=False).returncode == 2
    # A file's own errors name its line.
    with pytest.raises(fibreflow.InputError, match=r"negative_stiffness.toml:\d+"):
        fibreflow.load(DATA / "negative_stiffness.toml").check()
    with pytest.raises(fibreflow.InputError, match="fibre.length"):
        fibreflow.from_dict({"fibre": {"length": object()}}).check()
    with pytest.raises(fibreflow.InputError, match="TOML syntax"):
        fibreflow.load(DATA / "malformed.toml")
    with pytest.raises(fibreflow.InputError, match="no .population. table"):
        fibreflow.population(case, tmp_path / "pop")


def test_every_bad_input_is_an_input_error_with_its_status(tmp_path):
    # Found by a probe: these raised an InputError without .status, a
    # UnicodeDecodeError, a RuntimeError, a NumericalFailure, or read
    # /dev/zero until memory ran out.
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\x00\xff\xfe[fibre]")
    for path, message in [(tmp_path / "none.toml", "no such file"),
                          (binary, "not UTF-8 text"),
                          (tmp_path, "not a regular file"),
                          (Path("/dev/zero"), "not a regular file")]:
        with pytest.raises(fibreflow.InputError, match=message) as raised:
            fibreflow.load(path)
        assert raised.value.status == 2
    case = fibreflow.load(SOURCE / "examples" / "slot" / "kraft_straight.toml")
    with pytest.raises(fibreflow.InputError, match="fibre.modes: the integer 10{30} is beyond"):
        case.with_(fibre={"modes": 10**30}).check()
    with pytest.raises(fibreflow.InputError, match="a start height of nan m") as raised:
        fibreflow.run(case, tmp_path / "nan", start_height=float("nan"))
    assert raised.value.status == 2
    with pytest.raises(fibreflow.InputError, match="reference= needs start_height="):
        fibreflow.run(case, tmp_path / "ref", reference="lowest")
    assert not (tmp_path / "nan").exists() and not (tmp_path / "ref").exists()


def test_an_existing_folder_is_refused_as_by_the_command(tmp_path):
    case = SOURCE / "examples" / "slot" / "kraft_straight.toml"
    fibreflow.run(case, tmp_path / "out")
    with pytest.raises(fibreflow.OutputError) as raised:
        fibreflow.run(case, tmp_path / "out")
    assert raised.value.status == 4
    fibreflow.run(case, tmp_path / "out", overwrite=True)


def test_a_population_from_python_equals_the_commands(tmp_path):
    case_file = DATA / "population_small.toml"
    case = fibreflow.load(case_file).with_(population={"count": 12})
    result = fibreflow.population(case, tmp_path / "py", threads=2)
    # The command reads the same text, its class table beside it.
    text_file = tmp_path / "cli.toml"
    text_file.write_text(case.text)
    shutil.copy(DATA / "population_lengths.csv", tmp_path)
    cli("population", text_file, "-o", tmp_path / "cli", "--threads", 1, "--quiet")
    assert (tmp_path / "py" / "fibres.csv").read_bytes() == (tmp_path / "cli" /
                                                             "fibres.csv").read_bytes()
    assert (tmp_path / "py" / "passage.csv").read_bytes() == (tmp_path / "cli" /
                                                              "passage.csv").read_bytes()
    reference = pd.read_csv(tmp_path / "cli" / "fibres.csv", float_precision="round_trip")
    pd.testing.assert_frame_equal(result.rows, reference)
    assert len(result.rows) == 12 and result.report["fibres"] == 12
    assert result.summary["status"] == "completed"
    assert 0.0 <= result.report["passage_ratio"]


def test_hfcrit_finds_what_the_command_finds(tmp_path):
    case_file = DATA / "slot_coarse.toml"
    search = fibreflow.hfcrit(case_file, high=1e-3, tolerance=2e-5, scan_points=6,
                              output=tmp_path / "python")
    assert "inertia" in search and len(search["trials"]) > 6
    cli("hfcrit", case_file, "--high", 1e-3, "--tolerance", 2e-5, "--scan", 6,
        "-o", tmp_path / "cli")
    reference = json.loads((tmp_path / "cli" / "hfcrit.json").read_text())
    # One search behind both: the dict is hfcrit.json, and output= writes it.
    assert search == reference
    assert json.loads((tmp_path / "python" / "hfcrit.json").read_text()) == reference
    assert search["status"] == "completed"
    assert search["critical_height_m"] == reference["critical_height_m"]
    assert search["lowest_passing_height_m"] == reference["lowest_passing_height_m"]
    assert [t["outcome"] for t in search["trials"]] == [t["outcome"] for t in reference["trials"]]
    assert search["critical_height_m"] < search["lowest_passing_height_m"]
    assert search["lowest_passing_height_m"] - search["critical_height_m"] <= 2e-5


def test_ctrl_c_interrupts_a_population_and_keeps_what_it_wrote(tmp_path):
    case = fibreflow.load(DATA / "population_small.toml").with_(population={"count": 4000})
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
    started = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            fibreflow.population(case, tmp_path / "pop", threads=2)
    finally:
        timer.cancel()
    assert time.monotonic() - started < 60.0
    summary = json.loads((tmp_path / "pop" / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    # Python's own handler is back: a later Ctrl-C is Python's again.
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_the_thesis_example_gives_the_analytic_deflections(tmp_path, capsys):
    """examples/python/thesis_modes.py (Figure 7.1.3-5): at 3 ms the fibre
    is at its static deflection. One mode gives the one-mode Galerkin value
    2 (8 - 2 pi) F L^4 / (pi^6 EI), within 0.5 % (the arc is nearly
    straight: r = 343.8 mm against L = 3 mm); three modes the exact beam,
    7 F L^4 / (1920 EI), within 0.5 %; no mode, no deflection."""
    import importlib.util
    import math

    spec = importlib.util.spec_from_file_location(
        "thesis_modes", SOURCE / "examples" / "python" / "thesis_modes.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    assert example.main(["thesis_modes", str(tmp_path / "modes.png")]) == 0
    rows = {}
    for line in capsys.readouterr().out.splitlines():
        fields = line.split()
        if len(fields) == 3 and fields[0].isdigit():
            rows[int(fields[0])] = float(fields[1]) * 1e-3
    length = fibreflow.load(example.CASE).check()["fibre"]["length"]
    beam = example.beam_deflection(length)
    one_mode = 2.0 * (8.0 - 2.0 * math.pi) * example.F_MAX * length**4 / (math.pi**6 * example.EI)
    assert rows[0] == 0.0
    assert rows[1] == pytest.approx(one_mode, rel=5e-3)
    assert rows[3] == pytest.approx(beam, rel=5e-3)
    assert (tmp_path / "modes.png").stat().st_size > 1000


def test_a_sweep_from_python_equals_the_commands(tmp_path):
    case_file = DATA / "sweep_small.toml"
    result = fibreflow.sweep(case_file, tmp_path / "py", threads=2)
    cli("sweep", case_file, "-o", tmp_path / "cli", "--threads", 1, "--quiet")
    assert (tmp_path / "py" / "sweep.csv").read_bytes() == (tmp_path / "cli" /
                                                            "sweep.csv").read_bytes()
    assert len(result.rows) == 6 == result.report["points"]
    assert set(result.rows["fibre.arc_angle_deg"]) == {0.0, 15.0, 30.0}
    assert result.passage is None


def test_other_python_threads_run_while_a_population_works(tmp_path):
    """The GIL is released: a Python thread counts while the call works."""
    case = fibreflow.load(DATA / "population_small.toml").with_(population={"count": 200})
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.005)

    counter = threading.Thread(target=count)
    counter.start()
    started = time.monotonic()
    try:
        fibreflow.population(case, tmp_path / "pop", threads=1)
    finally:
        finished = time.monotonic()
        done.set()
        counter.join()
    during = [t for t in ticks if started < t < finished]
    # At 5 ms a tick, a call that held the GIL would leave no tick inside it.
    assert finished - started > 0.1
    assert len(during) >= 0.25 * (finished - started) / 0.005
