"""The Python functions as demcal command lines, and their results read back.

A keyword argument is the command's long option with ``_`` for ``-``
(``inertial_number=1e-3`` is ``--inertial-number 1e-3``); True switches a
flag on; a list is given once per item to an option that takes several
values and comma-joined for one that takes a comma list. An option the
command does not have is a TypeError that lists the ones it has.
"""

import json
import math
import os
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from . import _core


class DemcalError(RuntimeError):
    """A command line the program refused (an unknown value, a wrong type)."""


# ---------------------------------------------------------------------------
# Command lines


_options_cache = {}


def _command_options(name):
    if name not in _options_cache:
        _options_cache[name] = {o["name"]: o for o in _core.command_options(name)}
    return _options_cache[name]


def options(command_name):
    """The options of ``demcal COMMAND`` as a DataFrame (name, help, flag, ...)."""
    return pd.DataFrame(_core.command_options(command_name))


def _text(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{value} is not a finite number")
        return repr(value)
    return str(value)


def _arguments(name, positional, kwargs):
    known = _command_options(name)
    args = [name] + [_text(p) for p in positional]
    for key, value in kwargs.items():
        if value is None:
            continue
        opt = key.replace("_", "-")
        o = known.get(opt)
        if o is None or o["positional"]:
            listed = ", ".join(k.replace("-", "_") for k, v in known.items() if not v["positional"])
            raise TypeError(f"demcal {name} has no option '{key}' (--{opt}); its options: {listed}")
        if o["flag"]:
            if not isinstance(value, bool):
                raise TypeError(f"demcal {name}: '{key}' is a switch: give True or False")
            if value:
                args.append("--" + opt)
            continue
        if isinstance(value, (list, tuple)):
            if o["repeatable"]:
                for v in value:
                    args += ["--" + opt, _text(v)]
            else:
                args += ["--" + opt, ",".join(_text(v) for v in value)]
        else:
            args += ["--" + opt, _text(value)]
    return args


def command(name, *positional, **kwargs):
    """Runs ``demcal NAME [POSITIONAL...] [--OPTION VALUE...]`` in process.

    Progress goes to stderr as on the command line. A refused command line
    raises DemcalError with the program's message; an error of the command
    itself (bad input, a stale journal) raises ValueError or RuntimeError
    with its message.
    """
    code, out, err = _core.run(_arguments(name, positional, kwargs))
    if code != 0:
        raise DemcalError((err or out).strip())
    if out:
        print(out, end="")


# ---------------------------------------------------------------------------
# Parameters as TOML (a dict in, the file the program reads out)


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k):
    return k if _BARE_KEY.match(k) else json.dumps(k)


def _value(v):
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"{v} cannot be written to a demcal input file")
        return repr(v)
    if isinstance(v, (str, Path)):
        return json.dumps(str(v))
    raise TypeError(f"{v!r} ({type(v).__name__}) cannot be written to a demcal input file")


def _is_table_list(v):
    return isinstance(v, (list, tuple)) and v and all(isinstance(x, dict) for x in v)


def to_toml(data):
    """A dict of sections as TOML: {"clay": {"friction": 0.4}} is ``[clay]`` /
    ``friction = 0.4``; nested dicts are sub-tables, lists of dicts ``[[arrays]]``."""
    lines = []

    def table(prefix, t, header):
        plain = {k: v for k, v in t.items() if not isinstance(v, dict) and not _is_table_list(v)}
        if header and (plain or not t):
            lines.append(f"[{prefix}]")
        for k, v in plain.items():
            lines.append(f"{_key(k)} = {_value(v)}")
        for k, v in t.items():
            name = f"{prefix}.{_key(k)}" if prefix else _key(k)
            if isinstance(v, dict):
                table(name, v, True)
            elif _is_table_list(v):
                for item in v:
                    lines.append(f"[[{name}]]")
                    for ik, iv in item.items():
                        if isinstance(iv, dict):
                            raise TypeError(f"[[{name}]]: a table inside an array of tables")
                        lines.append(f"{_key(ik)} = {_value(iv)}")

    table("", data, False)
    return "\n".join(lines) + "\n"


class _InputFiles:
    """Dict inputs written as files for one command; removed afterwards."""

    def __init__(self):
        self.dir = None

    def path(self, value, name):
        if value is None or isinstance(value, (str, Path)):
            return None if value is None else str(value)
        if not isinstance(value, dict):
            raise TypeError(f"{name}: give a file path or a dict, not {type(value).__name__}")
        if self.dir is None:
            self.dir = tempfile.mkdtemp(prefix="demcal-input-")
        p = os.path.join(self.dir, name + ".toml")
        with open(p, "w", encoding="utf-8") as f:
            f.write(to_toml(value))
        return p

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.dir:
            shutil.rmtree(self.dir, ignore_errors=True)


def _effect_args(effects):
    if effects is None:
        return None
    if isinstance(effects, str):
        return [effects]
    if isinstance(effects, dict):
        out = []
        for name, params in effects.items():
            if params:
                out.append(name + ":" + ",".join(f"{k}={_text(v)}" for k, v in params.items()))
            else:
                out.append(name)
        return out
    return list(effects)


def _out_dir(out, prefix):
    return Path(out) if out is not None else Path(tempfile.mkdtemp(prefix=f"demcal-{prefix}-"))


def _json(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


# ---------------------------------------------------------------------------
# Results


@dataclass
class Run:
    """One DEM test: its curve (a DataFrame; ``.to_numpy()`` for arrays), its
    summary (a dict, summary.json) and the folder with every file it wrote.
    Unpacks as ``curve, summary = demcal.triaxial(...)``."""

    curve: pd.DataFrame
    summary: dict
    out: Path

    def __iter__(self):
        return iter((self.curve, self.summary))

    def __repr__(self):
        peak = self.summary.get("peak_deviator_kPa", self.summary.get("ultimate_tension_kN_per_m"))
        return f"Run({len(self.curve)} curve points, peak {peak:.4g}, out={str(self.out)!r})"


@dataclass
class Result:
    """A calibration, diagnosis or campaign: its summary (a dict, the JSON it
    wrote), its tables (DataFrames by name) and its output folder."""

    summary: dict
    out: Path
    tables: dict = field(default_factory=dict)

    def __getitem__(self, key):
        return self.summary[key]

    def __repr__(self):
        return (f"Result(summary keys {sorted(self.summary)[:6]}..., tables {sorted(self.tables)}, "
                f"out={str(self.out)!r})")


@dataclass
class LabTest:
    sigma3_kPa: float
    layers: int
    curve: pd.DataFrame  # axial_strain, deviator_stress_kPa[, volumetric_strain][, pore_pressure_kPa]
    source: str


@dataclass
class LabData:
    """Recordings as demcal reads them, and how to read them again: pass it as
    ``lab=`` to calibrate and diagnose (the same files and import options)."""

    tests: list
    metadata: dict
    warnings: list
    paths: list
    import_options: dict

    def frame(self):
        """Every test in one tidy DataFrame (sigma3_kPa and layers columns)."""
        parts = []
        for t in self.tests:
            c = t.curve.copy()
            c.insert(0, "layers", t.layers)
            c.insert(0, "sigma3_kPa", t.sigma3_kPa)
            parts.append(c)
        return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()

    def __repr__(self):
        tests = ", ".join(f"{t.sigma3_kPa:g} kPa/{t.layers}L" for t in self.tests)
        return f"LabData({len(self.tests)} tests: {tests})"

    def find(self, sigma3_kPa, layers=0):
        for t in self.tests:
            if t.sigma3_kPa == sigma3_kPa and t.layers == layers:
                return t
        raise KeyError(f"no test at sigma3 = {sigma3_kPa} kPa with {layers} layers")


def _lab_args(lab):
    """The --lab options of a lab argument: None (the embedded seed curves),
    a path, a list of paths, or a LabData."""
    if lab is None:
        return {}
    if isinstance(lab, LabData):
        return dict(lab=lab.paths or None, **lab.import_options)
    if isinstance(lab, (str, Path)):
        return {"lab": [str(lab)]}
    return {"lab": [str(p) for p in lab]}


# ---------------------------------------------------------------------------
# The functions


def load_lab(path=None, *, sigma3=None, layers=None, columns=None, q_offset="keep",
             q_tolerance=0.0, quiet=False):
    """Triaxial recordings: demcal's tidy CSV or a rig's or another code's
    export (``columns="axial_strain=Strain (%),deviator_stress_kPa=q (kPa)"``);
    a list of paths merges their tests; None = the seed study's 12 curves.
    What the import changed is in ``.warnings`` (and on stderr)."""
    paths = [] if path is None else [str(path)] if isinstance(path, (str, Path)) else [
        str(p) for p in path]

    def comma(v):
        return "" if v is None else ",".join(_text(x) for x in v) if isinstance(
            v, (list, tuple)) else _text(v)

    opts = {"sigma3": comma(sigma3), "layers": comma(layers), "columns": columns or "",
            "q_offset": q_offset, "q_tolerance": float(q_tolerance)}
    d = _core.load_lab(paths, opts["sigma3"], opts["layers"], opts["columns"], q_offset,
                       float(q_tolerance), quiet)
    tests = []
    for t in d["tests"]:
        cols = {"axial_strain": t["axial_strain"], "deviator_stress_kPa": t["deviator_stress_kPa"]}
        for k in ("volumetric_strain", "pore_pressure_kPa"):
            if len(t[k]):
                cols[k] = t[k]
        tests.append(LabTest(t["sigma3_kPa"], t["layers"], pd.DataFrame(cols), t["source"]))
    import_options = {k: v for k, v in opts.items()
                      if v not in ("", None) and not (k == "q_offset" and v == "keep")
                      and not (k == "q_tolerance" and v == 0.0)}
    return LabData(tests, dict(d["metadata"]), list(d["warnings"]), paths, import_options)


def triaxial(params=None, *, sigma3=100, layers=0, scale=1.5, seed=1, effects=None, out=None,
             **kwargs):
    """One consolidated triaxial test (``demcal triaxial``).

    params: a --params file or a dict of sections ({"clay": {"friction": 0.4}});
    effects: {"rolling_resistance": {"friction": 0.2}} or ["NAME:PARAM=VALUE"];
    out: the folder for curve.csv, summary.json, run.h5 (a new temporary one
    if None); other options as in ``demcal.options("triaxial")`` (strain,
    threads, no_plots=True, ...). Returns a Run (curve, summary, out).
    """
    o = _out_dir(out, "triaxial")
    with _InputFiles() as files:
        command("triaxial", params=files.path(params, "params"), sigma3=sigma3, layers=layers,
                scale=scale, seed=seed, effect=_effect_args(effects), out=str(o), **kwargs)
    return Run(pd.read_csv(o / "curve.csv"), _json(o / "summary.json"), o)


def tensile(params=None, *, out=None, **kwargs):
    """The wide-width tensile test of a geogrid strip (``demcal tensile``).
    Returns a Run (curve: strain, tension_kN_per_m, bonds; summary; out)."""
    o = _out_dir(out, "tensile")
    with _InputFiles() as files:
        command("tensile", params=files.path(params, "params"), out=str(o), **kwargs)
    return Run(pd.read_csv(o / "tensile.csv"), _json(o / "summary.json"), o)


def calibrate(lab=None, *, config=None, stages=None, out="results/calibrate", params=None,
              **kwargs):
    """Calibrates the micro-parameters to the recordings (``demcal calibrate``).

    lab: None (the embedded seed data), a path, paths or a LabData; config: a
    calibration TOML or a dict; stages: e.g. ["clay"]; resume=True goes on
    from the journal in out. Returns a Result: summary (summary.json),
    tables["history"], out (calibrated.toml is ``out / "calibrated.toml"``).
    """
    o = Path(out)
    with _InputFiles() as files:
        command("calibrate", config=files.path(config, "config"),
                params=files.path(params, "params"), stages=stages, out=str(o),
                **_lab_args(lab), **kwargs)
    tables = {}
    if (o / "history.csv").exists():
        tables["history"] = pd.read_csv(o / "history.csv")
    return Result(_json(o / "summary.json"), o, tables)


def diagnose(lab=None, *, params, out="results/diagnose", **kwargs):
    """Locates and names the physics the calibration left out (``demcal
    diagnose``): params is the calibration's calibrated.toml (the journal
    beside it serves its runs). Returns a Result: summary (diagnosis.json),
    out (report.md, params_after.toml)."""
    o = Path(out)
    with _InputFiles() as files:
        command("diagnose", params=files.path(params, "params"), out=str(o), **_lab_args(lab),
                **kwargs)
    return Result(_json(o / "diagnosis.json"), o)


def campaign(spec, *, out="results/campaign", **kwargs):
    """A design of DEM runs and its sensitivity analysis (``demcal campaign``).

    spec: a campaign TOML or a dict of its sections (written to out /
    "campaign.toml"). Returns a Result: summary (the spec and what ran),
    tables["results"] (one row per run) and tables["morris_OUTPUT"] or
    ["sobol_OUTPUT"] (the sensitivity of each output), out.
    """
    o = Path(out)
    if isinstance(spec, dict):
        o.mkdir(parents=True, exist_ok=True)
        path = o / "campaign.toml"
        path.write_text(to_toml(spec), encoding="utf-8")
        spec = path
    command("campaign", str(spec), out=str(o), **kwargs)
    tables = {"results": pd.read_csv(o / "results.csv")}
    for p in sorted(o.glob("*.csv")):
        if p.stem.startswith(("morris_", "sobol_")):
            tables[p.stem] = pd.read_csv(p)
    summary = {"spec": str(spec), "runs": len(tables["results"]),
               "failed": int((tables["results"]["status"] != "ok").sum())
               if "status" in tables["results"] else 0}
    return Result(summary, o, tables)


def parameters():
    """The model's parameters (``clay.friction``, ...): unit, default, search
    bounds, plausible range and whether the default calibration fits it."""
    return pd.DataFrame(_core.parameters())


def effects():
    """The optional physics effects, one row per parameter: unit, neutral
    value (off), bounds, typical strength."""
    return pd.DataFrame(_core.effects())
