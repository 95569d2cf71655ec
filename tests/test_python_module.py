"""`import demcal`: every function on small cases, checked against the
program (DEMCAL_BINARY) for the same inputs. Run by ctest (python_module)."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import demcal

BINARY = os.environ["DEMCAL_BINARY"]

# Small: ~210 particles, 3% strain, a fraction of a second per run.
SMALL = dict(scale=5, strain=0.03, no_plots=True, quiet=True)


def cli(*args, cwd=None):
    r = subprocess.run([BINARY, *map(str, args)], capture_output=True, text=True, cwd=cwd)
    assert r.returncode == 0, r.stderr
    return r


def json_without_times(path):
    """A summary with what differs between any two runs (times, rates,
    folders) left out."""
    drop = ("wall_time", "particle_steps_per_s", "_s_per", "seconds", "out_dir", "elapsed",
            "from_cache")

    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items() if not any(d in k for d in drop)}
        if isinstance(v, list):
            return [clean(x) for x in v]
        return v

    return clean(json.loads(Path(path).read_text()))


def test_triaxial_is_the_programs_curve_bit_for_bit(tmp_path):
    cli("triaxial", "--sigma3", 100, "--scale", 5, "--strain", 0.03, "--seed", 2, "--no-plots",
        "--quiet", "--out", tmp_path / "cli")
    run = demcal.triaxial(sigma3=100, seed=2, out=tmp_path / "py", **SMALL)
    assert (tmp_path / "py" / "curve.csv").read_bytes() == (tmp_path / "cli" / "curve.csv").read_bytes()
    assert json_without_times(run.out / "summary.json") == json_without_times(
        tmp_path / "cli" / "summary.json")
    curve, summary = run  # unpacks
    from_file = pd.read_csv(tmp_path / "cli" / "curve.csv")
    assert np.array_equal(curve["deviator_stress_kPa"].to_numpy(),
                          from_file["deviator_stress_kPa"].to_numpy())
    assert summary["peak_deviator_kPa"] == pytest.approx(curve["deviator_stress_kPa"].max(), rel=1e-6)
    assert curve["axial_strain"].iloc[-1] == pytest.approx(0.03, rel=1e-3)


def test_params_and_effects_as_dicts_are_the_files_the_program_reads(tmp_path):
    params = {"clay": {"friction": 0.42, "effective_modulus": "12 MPa"}}
    (tmp_path / "p.toml").write_text(demcal.to_toml(params))
    assert "[clay]" in (tmp_path / "p.toml").read_text()
    cli("triaxial", "--params", tmp_path / "p.toml", "--effect", "rolling_resistance:friction=0.2",
        "--sigma3", 50, "--scale", 5, "--strain", 0.03, "--no-plots", "--quiet", "--out",
        tmp_path / "cli")
    run = demcal.triaxial(params, sigma3=50, effects={"rolling_resistance": {"friction": 0.2}},
                          out=tmp_path / "py", **SMALL)
    assert (run.out / "curve.csv").read_bytes() == (tmp_path / "cli" / "curve.csv").read_bytes()
    # ... and they change the result (the options are not ignored).
    plain = demcal.triaxial(sigma3=50, out=tmp_path / "plain", **SMALL)
    assert plain.summary["peak_deviator_kPa"] != run.summary["peak_deviator_kPa"]


def test_tensile_is_the_programs(tmp_path):
    cli("tensile", "--ribs", 1, "--apertures", 3, "--no-plots", "--quiet", "--out", tmp_path / "cli")
    run = demcal.tensile(ribs=1, apertures=3, no_plots=True, quiet=True, out=tmp_path / "py")
    assert (run.out / "tensile.csv").read_bytes() == (tmp_path / "cli" / "tensile.csv").read_bytes()
    assert run.summary["ultimate_tension_kN_per_m"] == pytest.approx(50, abs=1.5)
    assert run.curve["tension_kN_per_m"].max() == pytest.approx(
        run.summary["ultimate_tension_kN_per_m"], rel=1e-6)


def test_load_lab_reads_what_the_program_reads(tmp_path):
    seed = demcal.load_lab()
    assert len(seed.tests) == 12
    assert sorted({t.sigma3_kPa for t in seed.tests}) == [50, 100, 200]
    assert sorted({t.layers for t in seed.tests}) == [0, 1, 2, 3]
    frame = seed.frame()
    assert list(frame.columns[:4]) == ["sigma3_kPa", "layers", "axial_strain", "deviator_stress_kPa"]
    # A rig's export with its own headers, in percent: mapped and converted.
    (tmp_path / "rig.csv").write_text(
        "Axial strain (%),Deviator (kPa)\n0,0\n1,40\n2,65\n5,90\n10,100\n")
    lab = demcal.load_lab(tmp_path / "rig.csv", sigma3=100,
                          columns="axial_strain=Axial strain (%),deviator_stress_kPa=Deviator (kPa)",
                          quiet=True)
    t = lab.find(100, 0)
    assert t.curve["axial_strain"].tolist() == pytest.approx([0, 0.01, 0.02, 0.05, 0.10])
    assert t.curve["deviator_stress_kPa"].tolist() == [0, 40, 65, 90, 100]
    # The program reads the same file with the same options to the same curve.
    cli("analyze-lab", "--lab", tmp_path / "rig.csv", "--sigma3", 100, "--columns",
        "axial_strain=Axial strain (%),deviator_stress_kPa=Deviator (kPa)", "--no-plots", "--out",
        tmp_path / "an")
    fitted = pd.read_csv(tmp_path / "an" / "duncan_chang_tests.csv").iloc[0]
    assert (fitted["sigma3_kPa"], fitted["layers"]) == (100, 0)
    assert fitted["q_f_kPa"] == t.curve["deviator_stress_kPa"].max()
    # Bad input: the loader's message, as a Python exception.
    (tmp_path / "bad.csv").write_text("sigma3_kPa,layers,axial_strain\n100,0,0.01\n")
    with pytest.raises(ValueError, match="deviator_stress_kPa"):
        demcal.load_lab(tmp_path / "bad.csv", quiet=True)


def test_parameters_and_effects_are_the_programs_tables():
    p = demcal.parameters()
    row = p.set_index("name").loc["clay.friction"]
    assert row["unit"] == "-" and row["lower"] < row["default"] < row["upper"]
    assert {"clay.effective_modulus", "interface.grid_soil_friction"} <= set(p["name"])
    e = demcal.effects()
    listed = json.loads(cli("effects", "--json").stdout)
    assert sorted(set(e["effect"])) == sorted(x["name"] for x in listed)
    for x in listed:
        for q in x["parameters"]:
            r = e[(e["effect"] == x["name"]) & (e["parameter"] == q["name"])].iloc[0]
            assert (r["unit"], r["lower"], r["upper"], r["neutral"]) == (
                q["unit"], q["lower"], q["upper"], q["neutral"])


def test_bad_input_is_a_clear_python_error(tmp_path):
    with pytest.raises(TypeError, match="no option 'sigma_3'.*sigma3"):
        demcal.triaxial(sigma_3=100, **SMALL)
    with pytest.raises(TypeError, match="switch"):
        demcal.triaxial(no_plots="yes", scale=5)
    with pytest.raises(demcal.DemcalError, match="--scale"):
        demcal.triaxial(scale="coarse", quiet=True)
    with pytest.raises(ValueError, match="friction"):
        demcal.triaxial({"clay": {"friction": -1}}, **SMALL)
    with pytest.raises(ValueError, match="frictoin"):
        demcal.triaxial({"clay": {"frictoin": 0.3}}, **SMALL)
    with pytest.raises(ValueError, match="not_an_effect"):
        demcal.triaxial(effects=["not_an_effect:x=1"], **SMALL)
    with pytest.raises(TypeError, match="file path or a dict"):
        demcal.triaxial(params=3, **SMALL)


def test_the_gil_is_released_while_dem_runs(tmp_path):
    done = threading.Event()
    ticks = 0

    def work():
        demcal.triaxial(sigma3=100, scale=4, strain=0.05, threads=1, no_plots=True, quiet=True,
                        out=tmp_path / "r")
        done.set()

    th = threading.Thread(target=work)
    start = time.perf_counter()
    th.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.005)
    th.join()
    elapsed = time.perf_counter() - start
    # With the GIL held by the run, this thread would not tick until the end.
    assert elapsed > 0.2
    assert ticks >= 0.5 * elapsed / 0.006


CAMPAIGN = {
    "campaign": {"name": "python_test"},
    "test": {"kind": "triaxial", "sigma3_kPa": 100, "layers": 0, "scale": 5, "strain": 0.03},
    "design": {"method": "lhs", "runs": 6, "seed": 3},
    "parameter": [
        {"name": "clay.friction", "lower": 0.2, "upper": 0.6},
        {"name": "clay.effective_modulus", "distribution": "log-uniform", "lower": "5 MPa",
         "upper": "20 MPa"},
    ],
    "outputs": {"list": ["peak_deviator_kPa", "e50_MPa"]},
    "replicates": {"seeds": [1]},
    "run": {"threads": 1},
}


def test_campaign_is_the_programs(tmp_path):
    py = demcal.campaign(CAMPAIGN, out=tmp_path / "py", quiet=True, no_report=True)
    cli("campaign", py.out / "campaign.toml", "--quiet", "--no-report", "--out", tmp_path / "cli")
    assert (py.out / "results.csv").read_bytes() == (tmp_path / "cli" / "results.csv").read_bytes()
    assert len(py.tables["results"]) == 6 and py.summary["failed"] == 0
    assert py.tables["results"]["peak_deviator_kPa"].nunique() == 6


def test_ctrl_c_stops_the_runs_and_keeps_the_journal(tmp_path):
    """A campaign in a Python process is sent SIGINT (Ctrl-C) once its
    journal holds a run: KeyboardInterrupt within seconds, the journal
    intact, and resume=True ends with the uninterrupted table."""
    spec = dict(CAMPAIGN, test=dict(CAMPAIGN["test"], scale=3.5, strain=0.06),
                design=dict(CAMPAIGN["design"], runs=8))
    script = textwrap.dedent(f"""
        import signal, sys, demcal
        signal.signal(signal.SIGINT, signal.default_int_handler)  # as an interactive session
        try:
            demcal.campaign({spec!r}, out={str(tmp_path / 'cut')!r}, workers=1, quiet=True,
                            no_report=True, resume=len(sys.argv) > 1)
            print("finished")
        except KeyboardInterrupt as e:
            print("KeyboardInterrupt:", e)
    """)
    env = dict(os.environ)
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=env)
    journal = tmp_path / "cut" / "journal.csv"
    deadline = time.time() + 120
    while time.time() < deadline and p.poll() is None:
        if journal.exists() and len(journal.read_text().splitlines()) >= 3:  # header, hash, a run
            break
        time.sleep(0.05)
    assert p.poll() is None, "the campaign ended before it could be interrupted"
    sent = time.time()
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=60)
    assert "KeyboardInterrupt" in out and "resume=True" in out
    assert time.time() - sent < 10
    lines = journal.read_text().splitlines()
    assert 3 <= len(lines) < 2 + 8, "the stop came after every run"
    assert all(line.count(",") == lines[2].count(",") for line in lines[2:])  # none torn
    r = subprocess.run([sys.executable, "-c", script, "resume"], capture_output=True, text=True,
                       env=env, timeout=300)
    assert "finished" in r.stdout, r.stderr
    demcal.campaign(spec, out=tmp_path / "whole", workers=1, quiet=True, no_report=True)
    assert (tmp_path / "cut" / "results.csv").read_bytes() == (
        tmp_path / "whole" / "results.csv").read_bytes()


CONFIG = {
    "calibration": {"scale": 5, "strain": 0.03, "packing_seeds": [1], "robustness_seeds": [],
                    "stages": ["clay", "validation"]},
    "stages": {"clay": {"free": ["clay.friction", "clay.effective_modulus"], "global": "none",
                        "local": "ceres", "ceres_iterations": 2, "derivative_step": 0.03}},
}


def test_calibrate_and_diagnose_are_the_programs(tmp_path):
    lab_csv = tmp_path / "lab.csv"
    demcal.command("synthetic-lab", sigma3=[50, 200], layers=0, seeds=101, scale=5, strain=0.03,
                   effect="rolling_resistance:friction=0.3", noise=0.5, quiet=True,
                   out=lab_csv)
    lab = demcal.load_lab(lab_csv, quiet=True)
    assert len(lab.tests) == 2
    cal = demcal.calibrate(lab, config=CONFIG, out=tmp_path / "cal", quiet=True, no_plots=True)
    (tmp_path / "cal.toml").write_text(demcal.to_toml(CONFIG))
    cli("calibrate", "--lab", lab_csv, "--config", tmp_path / "cal.toml", "--quiet", "--no-plots",
        "--out", tmp_path / "cal_cli")
    for f in ("calibrated.toml", "history.csv"):
        assert (cal.out / f).read_bytes() == (tmp_path / "cal_cli" / f).read_bytes()
    assert set(cal["parameters"]) >= {"clay.friction", "clay.effective_modulus"}
    assert len(cal.tables["history"]) > 0
    opts = dict(effects="rolling_resistance,platen_friction", noise_seeds=[2, 3, 4], scale=5,
                quiet=True, no_plots=True)
    dg = demcal.diagnose(lab, params=cal.out / "calibrated.toml", out=tmp_path / "dg", **opts)
    cli("diagnose", "--lab", lab_csv, "--params", tmp_path / "cal_cli" / "calibrated.toml",
        "--effects", "rolling_resistance,platen_friction", "--noise-seeds", "2,3,4", "--scale", 5,
        "--quiet", "--no-plots", "--out", tmp_path / "dg_cli")
    assert json_without_times(dg.out / "diagnosis.json") == json_without_times(
        tmp_path / "dg_cli" / "diagnosis.json")
    assert "verdict" in dg.summary
