"""demcal in Python: the DEM triaxial kernel, its calibration against lab
recordings and its diagnosis, for notebooks.

Every function runs the demcal program's own command in process (the same
options, checks, messages and output files as ``demcal COMMAND`` on the
command line; ``demcal.options("triaxial")`` lists them) and reads back what
it wrote as pandas DataFrames and dicts. The DEM runs release the GIL;
Ctrl-C stops them at their next check and raises KeyboardInterrupt, leaving
every journal with the runs that finished (call again with ``resume=True``).

Import it from a build: ``PYTHONPATH=build/python python3`` (or
``sys.path.insert(0, "build/python")`` in a notebook).
"""

from ._commands import (
    DemcalError,
    LabData,
    LabTest,
    Result,
    Run,
    calibrate,
    campaign,
    command,
    diagnose,
    effects,
    load_lab,
    options,
    parameters,
    tensile,
    to_toml,
    triaxial,
)
from ._core import physics_version, version as __version__

__all__ = [
    "DemcalError",
    "LabData",
    "LabTest",
    "Result",
    "Run",
    "calibrate",
    "campaign",
    "command",
    "diagnose",
    "effects",
    "load_lab",
    "options",
    "parameters",
    "physics_version",
    "tensile",
    "to_toml",
    "triaxial",
]
