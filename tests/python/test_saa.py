"""The Python package against the saa command: the same arguments give the same documents,
records and traces; bad input raises with the command's message; Python avoiders fly paired
with the built-ins and are held to the contract; Ctrl-C leaves a journal that resumes."""

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import saa
from conftest import read_json, read_lines, run_cli

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)  # the avoiders of avoiders_for_tests.py, importable in a fresh process too
import avoiders_for_tests  # noqa: E402  (registers py_sidestep, py_overspeed, py_latch, py_raises)

# Wall-clock measurements, which differ between any two runs.
TIMING = {"wall_time_s", "solve_time_mean_us", "solve_time_max_us", "solve_time_p50_us", "solve_time_p99_us",
          "threads", "tool_commit"}


def untimed(doc):
    if isinstance(doc, dict):
        return {k: untimed(v) for k, v in doc.items() if k not in TIMING and not k.startswith("solve_time")}
    if isinstance(doc, list):
        return [untimed(v) for v in doc]
    return doc


def same_value(array_value, json_value):
    if json_value is None:
        return isinstance(array_value, float) and math.isnan(array_value) or array_value == ""
    if isinstance(json_value, float) or isinstance(array_value, float):
        return float(array_value) == float(json_value)
    return array_value == json_value


def test_campaign_report_and_records_equal_the_commands(saa_binary, tmp):
    args = ["--encounters", 24, "--avoiders", "none,guidance,vo", "--seed", 7]
    run_cli(saa_binary, "campaign", *args, "--threads", 2, "--out", tmp / "cli.json", "--records", tmp / "cli.jsonl")
    c = saa.campaign(encounters=24, avoiders="none,guidance,vo", seed=7, threads=2, records=tmp / "py.jsonl",
                     progress=False)
    assert untimed(c.report) == untimed(read_json(tmp / "cli.json"))
    lines = read_lines(tmp / "cli.jsonl")
    assert [untimed(r) for r in read_lines(tmp / "py.jsonl")] == [untimed(r) for r in lines]
    # The structured array holds the records file's fields, in its order, with its values.
    assert len(c.records) == len(lines) == 24 * 3
    assert list(c.records.dtype.names) == list(lines[0].keys())
    assert c.records["min_rd_m"].dtype == np.float64 and c.records["interventions"].dtype == np.int64
    assert c.records["collision"].dtype == np.bool_
    for row, line in zip(c.records, lines):
        for name, value in line.items():
            got = row[name].item() if hasattr(row[name], "item") else row[name]
            if name in ("solve_time_mean_us", "solve_time_max_us"):
                continue  # measured
            if name == "solver_statuses":
                assert json.loads(got) == value
            else:
                assert same_value(got, value), (name, got, value)


def test_sweep_report_and_records_equal_the_commands(saa_binary, tmp):
    (tmp / "base.json").write_text(json.dumps({"campaign": {"encounters": 16, "block_size": 8,
                                                            "distribution": {"duration_s": 8.0}}}))
    sweep_file = tmp / "sweep.json"
    sweep_file.write_text(json.dumps({"sweep": {"campaign": "base.json", "avoiders": ["guidance"], "axes": [
        {"pointer": "/zones/ttc_threshold_s", "values": [2, 4]}]}}))
    run_cli(saa_binary, "sweep", sweep_file, "--threads", 2, "--out", tmp / "cli.json", "--records", tmp / "cli.jsonl")
    s = saa.sweep(sweep_file, threads=1, progress=False)
    assert untimed(s.report) == untimed(read_json(tmp / "cli.json"))
    lines = read_lines(tmp / "cli.jsonl")
    assert len(s.records) == len(lines) == 2 * 16 * 2
    assert list(s.records.dtype.names) == list(lines[0].keys())
    assert list(s.records["point"]) == [line["point"] for line in lines]
    for row, line in zip(s.records, lines):
        for name in ("encounter", "avoider", "collision", "min_rd_m", "path_deviation_m", "interventions"):
            got = row[name].item() if hasattr(row[name], "item") else row[name]
            assert same_value(got, line[name]), (name, got, line[name])
    with pytest.raises(saa.ConfigError, match="names no key"):
        saa.sweep({"sweep": {"axes": [{"pointer": "/zones/no_such_key", "values": [1]}]}}, progress=False)


def test_a_bad_config_raises_the_commands_error_with_its_parts(saa_binary, tmp):
    bad = tmp / "bad.json"
    bad.write_text(json.dumps({"campaign": {"encounters": 10, "sed": 3}}))
    cli = run_cli(saa_binary, "campaign", bad, "--out", tmp / "r.json", check=False)
    assert cli.returncode == 2
    with pytest.raises(saa.ConfigError) as e:
        saa.campaign(bad, progress=False)
    assert cli.stderr == f"saa: config error: {e.value}\n"
    assert e.value.file == str(bad) and e.value.pointer == "/campaign/sed"
    assert e.value.rule.startswith('unknown key; did you mean "seed"?')
    assert not (tmp / "r.json").exists()
    # A value its rule forbids, from a dict: the pointer and the rule.
    with pytest.raises(saa.ConfigError) as e:
        saa.load_scenario({"sim": {"dt_s": -1}})
    assert e.value.pointer == "/sim/dt_s" and e.value.file == "config (a dict)" and "must be" in e.value.rule
    assert isinstance(e.value, saa.InputError) and isinstance(e.value, ValueError)
    with pytest.raises(saa.ConfigError, match="is not an avoider"):
        saa.load_campaign(avoiders="none,nosuch")
    with pytest.raises(TypeError):
        saa.campaign(42)


def same_records(a, b):
    """Every field but the measured solve times equal, NaN equal to NaN."""
    assert a.dtype == b.dtype and len(a) == len(b)
    for name in a.dtype.names:
        if name.startswith("solve_time"):
            continue
        assert np.array_equal(a[name], b[name], equal_nan=a.dtype[name].kind == "f"), name
    return True


def test_sample_equals_saa_sample(saa_binary, tmp):
    cli = json.loads(run_cli(saa_binary, "sample", "--encounter", 11).stdout)
    s = saa.sample(None, 11)
    assert s.config == cli
    assert s.x == cli["encounter_model"]["x"] and s.log_p == cli["encounter_model"]["log_p"]


def test_replay_equals_saa_replay(saa_binary, tmp):
    scenario = tmp / "enc.json"
    scenario.write_text(json.dumps(saa.sample(None, 5).config))
    run_cli(saa_binary, "replay", scenario, "--avoider", "guidance", "--json", tmp / "r.json", "--trace", tmp / "t.csv")
    r = saa.replay(scenario, avoider="guidance")
    assert untimed(r.summary) == untimed(read_json(tmp / "r.json"))
    events = read_json(tmp / "r.json")["events"]
    assert len(r.events) == len(events) > 0
    for row, e in zip(r.events, events):
        assert row["t_s"] == e["t_s"] and row["type"] == e["type"] and row["mode"] == e["mode"]
        assert row["object"] == e.get("object", 0) and row["zone"] == e.get("zone", "")
    # The trace: the CSV's columns and rows, the numbers at full precision (the CSV has 9 digits).
    header, *rows = (tmp / "t.csv").read_text().splitlines()
    assert list(r.trace.dtype.names) == header.split(",") and len(r.trace) == len(rows)
    for row, line in zip(r.trace[::97], rows[::97]):
        for name, cell in zip(header.split(","), line.split(",")):
            v = row[name]
            if r.trace.dtype[name].kind == "U":
                assert v == cell
            elif r.trace.dtype[name].kind == "b":
                assert v == (cell == "1")
            elif cell == "":
                assert (np.isnan(v) if r.trace.dtype[name].kind == "f" else v == -1), name
            else:
                assert float(f"{v:.9g}" if name != "t_s" else f"{v:.6f}") == float(cell), (name, v, cell)


def test_estimate_equals_saa_estimate(saa_binary, tmp):
    run_cli(saa_binary, "estimate", "--avoider", "none", "--method", "ce", "--ce-samples", 100, "--max-runs", 400,
            "--threads", 2, "--out", tmp / "e.json")
    py = saa.estimate(None, "none", method="ce", ce_samples=100, max_runs=400, threads=2)
    assert untimed(py) == untimed(read_json(tmp / "e.json"))
    with pytest.raises(saa.ConfigError, match="--kill 300: must be less than --particles 200"):
        saa.estimate(None, "none", method="ams", kill=300)
    # The mixture's options reach it: its report, components included, is the command's.
    run_cli(saa_binary, "estimate", "--avoider", "none", "--method", "mixture", "--mixture-samples", 60,
            "--defensive", 0.3, "--max-runs", 300, "--threads", 2, "--out", tmp / "m.json")
    py = saa.estimate(None, "none", method="mixture", mixture_samples=60, defensive=0.3, max_runs=300, threads=2)
    assert untimed(py) == untimed(read_json(tmp / "m.json"))
    assert py["components"][0] == {**py["components"][0], "mode": "prior", "weight": 0.3}
    with pytest.raises(saa.ConfigError, match="--defensive 0.000000: must be in"):
        saa.estimate(None, "none", method="mixture", defensive=0.0)


def test_falsify_equals_saa_falsify(saa_binary, tmp):
    run_cli(saa_binary, "falsify", "--avoider", "guidance", "--budget", 24, "--starts", 2, "--threads", 2,
            "--out", tmp / "f.json")
    py = saa.falsify(avoider="guidance", budget=24, starts=2, threads=2)
    assert untimed(py) == untimed(read_json(tmp / "f.json"))
    with pytest.raises(saa.ConfigError, match="one of them"):
        saa.falsify(avoider="guidance", differential="none,guidance")


def test_python_avoider_flies_paired_with_the_builtins_for_any_thread_count():
    one = saa.campaign(encounters=12, avoiders="none,guidance,py_sidestep", threads=1, progress=False)
    two = saa.campaign(encounters=12, avoiders="none,guidance,py_sidestep", threads=2, progress=False)
    assert untimed(one.report["avoiders"]) == untimed(two.report["avoiders"])
    assert same_records(one.records, two.records)
    mine = one.records[one.records["avoider"] == "py_sidestep"]
    alone = one.records[one.records["avoider"] == "none"]
    assert mine["solves"].sum() > 0  # it was called
    assert np.array_equal(mine["encounter"], alone["encounter"])  # on the same encounters
    assert mine["collision"].sum() < alone["collision"].sum()  # and it avoids


def test_an_exception_in_a_python_avoider_is_an_error_record():
    c = saa.campaign(encounters=6, avoiders="none,py_raises", threads=2, progress=False)
    mine = c.records[c.records["avoider"] == "py_raises"]
    called = mine["outcome"] == "error"
    assert called.any()
    assert all("py_raises.command() raised ZeroDivisionError" in r for r in mine["reason"][called])
    assert c.report["avoiders"]["py_raises"]["failed_runs"] == called.sum()


def test_the_contract_check_passes_a_good_python_avoider_and_catches_broken_ones():
    good = saa.check_avoider("py_sidestep", cases=200)
    assert good["passed"], [p for p in good["properties"] if not p["pass"]]
    det = next(p for p in good["properties"] if p["property"] == "deterministic")
    assert "fresh process" in det["detail"]  # the class is importable: a second Python process ran
    verdicts = {}
    for name in ("py_overspeed", "py_latch", "py_raises"):
        check = saa.check_avoider(name, cases=200)
        assert not check["passed"]
        verdicts[name] = {p["property"] for p in check["properties"] if not p["pass"]}
    assert "bounded" in verdicts["py_overspeed"]
    assert "reset" in verdicts["py_latch"]
    assert "no_exceptions" in verdicts["py_raises"]
    # The shrunk counterexample is a saa.avoider_case, as the command writes it.
    check = saa.check_avoider("py_overspeed", cases=200)
    case = next(p for p in check["properties"] if p["property"] == "bounded")["counterexample"]
    assert case["schema"] == "saa.avoider_case"


def test_check_avoider_equals_saa_check_avoider(saa_binary, plugin_dir, tmp):
    plugin = os.path.join(plugin_dir, "libfaults.so")
    saa.load_plugin(plugin)
    for name in ("vo", "fault_side_latch"):
        cli = run_cli(saa_binary, "check-avoider", name, "--plugin", plugin, "--cases", 100, "--seed", 3,
                      "--json", tmp / f"{name}.json", "--case-dir", tmp, check=False)
        want = read_json(tmp / f"{name}.json")
        got = saa.check_avoider(name, cases=100, seed=3)
        assert cli.returncode == (0 if got["passed"] else 1)
        assert {k: v for k, v in got.items() if k != "properties"} == {k: v for k, v in want.items() if k != "properties"}
        for g, w in zip(got["properties"], want["properties"]):
            assert {k: g[k] for k in ("property", "claim", "pass", "detail", "cases", "sequences")} == \
                {k: w[k] for k in ("property", "claim", "pass", "detail", "cases", "sequences")}
            if w["counterexample"]:  # the case the command wrote, the package returns
                assert g["counterexample"] == read_json(w["counterexample"])
            else:
                assert g["counterexample"] is None


def test_a_plugin_loads_and_flies_as_under_the_command(saa_binary, plugin_dir, tmp):
    plugin = os.path.join(plugin_dir, "libbrake_and_turn.so")
    assert "brake_and_turn" in saa.load_plugin(plugin) or "brake_and_turn" in saa.avoiders()
    run_cli(saa_binary, "campaign", "--plugin", plugin, "--encounters", 8, "--avoiders", "none,brake_and_turn",
            "--threads", 2, "--out", tmp / "cli.json")
    py = saa.campaign(encounters=8, avoiders="none,brake_and_turn", threads=2, progress=False)
    assert untimed(py.report) == untimed(read_json(tmp / "cli.json"))


def test_the_gil_is_released_while_a_campaign_flies():
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    time.sleep(0.05)
    before = len(ticks)
    start = time.monotonic()
    saa.campaign(encounters=40, avoiders="none,guidance", threads=1, progress=False)
    end = time.monotonic()
    during = sum(start <= x <= end for x in ticks)
    stop.set()
    t.join()
    assert before > 0
    # Held, the GIL would let the counter run only between Python calls: none while flying.
    assert during > 0.3 * (end - start) / 0.001 * 0.1


CTRL_C = textwrap.dedent("""
    import os, signal, sys
    import saa
    journal, out = sys.argv[1], sys.argv[2]
    def progress(done, total):
        if done >= 50:  # Ctrl-C after the first blocks
            os.kill(os.getpid(), signal.SIGINT)
    try:
        saa.campaign(encounters=200, avoiders="none,guidance", threads=1, journal=journal, progress=progress)
    except KeyboardInterrupt as e:
        print("interrupted:", e)
        sys.exit(130)
    sys.exit(0)
""")


def test_ctrl_c_raises_keyboard_interrupt_and_leaves_a_journal_that_resumes(tmp):
    journal = tmp / "j.jsonl"
    r = subprocess.run([sys.executable, "-c", CTRL_C, str(journal), str(tmp / "r.json")], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
    assert r.returncode == 130, r.stderr
    assert "every finished block is in the journal" in r.stdout
    assert journal.exists() and journal.stat().st_size > 0
    resumed = saa.campaign(encounters=200, avoiders="none,guidance", threads=2, journal=journal, resume=True,
                           progress=False)
    whole = saa.campaign(encounters=200, avoiders="none,guidance", threads=2, progress=False)
    assert untimed(resumed.report["avoiders"]) == untimed(whole.report["avoiders"])
    assert same_records(resumed.records, whole.records)


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_memory_does_not_grow_over_repeated_campaigns_and_replays():
    scenario = saa.sample(None, 3).config
    instances = avoiders_for_tests.Sidestep.live

    def once():
        c = saa.campaign(encounters=30, avoiders="none,py_sidestep", threads=2, progress=False)
        assert len(c.records) == 60
        r = saa.replay(scenario, avoider="guidance")
        assert r.trace.nbytes > 1 << 20  # a trace of 2 MB: one kept per call would show at once

    for _ in range(3):
        once()
    before = rss_bytes()
    for _ in range(15):
        once()
    grown = rss_bytes() - before
    assert grown < 8 << 20, f"resident memory grew by {grown / 2**20:.1f} MiB over 15 campaigns and replays"
    assert instances() == 0  # every run's Python avoider was released


def test_installed_package_imports_from_its_prefix(tmp):
    build = os.environ["SAA_BUILD_DIR"]
    subprocess.run(["cmake", "--install", build, "--prefix", str(tmp / "prefix")], check=True, capture_output=True)
    found = [os.path.join(d, "saa") for d, dirs, _ in os.walk(tmp / "prefix") if "dist-packages" in d and "saa" in dirs]
    assert len(found) == 1
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = os.path.dirname(found[0])
    r = subprocess.run([sys.executable, "-c", "import saa; print(saa.__file__, saa.__version__, saa.avoiders())"],
                       capture_output=True, text=True, env=env, cwd=tmp)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(found[0]) and saa.__version__ in r.stdout


def test_the_worked_example_runs_and_draws_its_figure(tmp):
    example = os.path.join(HERE, "..", "..", "examples", "python", "analysis.py")
    r = subprocess.run([sys.executable, example, str(tmp)], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
    assert r.returncode == 0, r.stderr
    assert (tmp / "min_rd.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "guidance   resolves" in r.stdout and "PASS  bounded" in r.stdout
