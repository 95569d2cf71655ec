// demcal._core: what the Python package (python/demcal/) builds on. The
// commands are the program's own (runs/cli/command_line.h), run in process
// on a worker thread with the GIL released; the loaders and tables are the
// C++ ones. Ctrl-C asks the running work to stop (kernel/stop_request.h)
// and is raised as KeyboardInterrupt once it has, so a journal holds every
// run that finished and nothing half-written.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>
#include <tuple>

#include "calibrate/calibration/calibration_config.h"
#include "kernel/effects/effect.h"
#include "kernel/physics_version.h"
#include "kernel/stop_request.h"
#include "runs/cli/cli_args.h"
#include "runs/cli/command_line.h"
#include "runs/executor/rank_dispatch.h"

namespace py = pybind11;

namespace demcal {
namespace {

// Runs f on a worker thread while this one waits without the GIL, taking
// it every 0.1 s so that Python sees a Ctrl-C; a Ctrl-C asks f to stop and
// is raised when f has returned.
template <class F>
auto RunInterruptible(F f) -> decltype(f()) {
  using R = decltype(f());
  ClearStopRequest();
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  std::optional<R> result;
  std::exception_ptr error;
  std::thread worker([&] {
    try {
      result.emplace(f());
    } catch (...) {
      error = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(mu);
    done = true;
    cv.notify_one();
  });
  bool interrupted = false;
  for (;;) {
    bool finished = false;
    {
      py::gil_scoped_release nogil;
      std::unique_lock<std::mutex> lock(mu);
      finished = cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return done; });
    }
    if (finished) break;
    if (!interrupted && PyErr_CheckSignals() != 0) {
      PyErr_Clear();
      interrupted = true;
      RequestStop();
    }
  }
  worker.join();
  ClearStopRequest();
  if (interrupted) {
    PyErr_SetString(PyExc_KeyboardInterrupt,
                    "demcal: stopped by Ctrl-C; every run that had finished is kept in the "
                    "journal (call again with resume=True to go on)");
    throw py::error_already_set();
  }
  if (error) std::rethrow_exception(error);
  return std::move(*result);
}

py::array_t<double> Array(const std::vector<double>& v) {
  return py::array_t<double>(static_cast<py::ssize_t>(v.size()), v.data());
}

py::dict LoadLabDict(const std::vector<std::string>& paths, const std::string& sigma3,
                     const std::string& layers, const std::string& columns,
                     const std::string& q_offset, double q_tolerance, bool quiet) {
  LabArgs a;
  a.paths = paths;
  a.sigma3 = sigma3;
  a.layers = layers;
  a.columns = columns;
  a.q_offset = q_offset;
  a.q_tolerance = q_tolerance;
  const LabData lab = LoadLab(a.Files(), quiet);
  py::list tests;
  for (const TriaxialRecord& t : lab.tests) {
    py::dict d;
    d["sigma3_kPa"] = t.sigma3_kpa;
    d["layers"] = t.layers;
    d["axial_strain"] = Array(t.axial_strain);
    d["deviator_stress_kPa"] = Array(t.deviator_stress_kpa);
    d["volumetric_strain"] = Array(t.volumetric_strain);
    d["pore_pressure_kPa"] = Array(t.pore_pressure_kpa);
    d["source"] = t.source;
    d["first_line"] = t.first_line;
    tests.append(d);
  }
  py::dict out;
  out["tests"] = tests;
  out["metadata"] = lab.metadata;
  out["source"] = lab.source;
  out["warnings"] = lab.warnings;
  return out;
}

py::list Parameters() {
  py::list list;
  const CalibrationConfig config = DefaultCalibrationConfig();
  for (const CalibrationParameter& p : config.space.parameters()) {
    py::dict d;
    d["name"] = p.name;
    d["unit"] = p.unit;
    d["default"] = p.value;
    d["lower"] = p.lower;
    d["upper"] = p.upper;
    d["log_scale"] = p.log_scale;
    d["calibrated_by_default"] = p.free;
    d["plausible_lower"] = p.plausible_lower;
    d["plausible_upper"] = p.plausible_upper;
    d["plausible_why"] = p.plausible_why;
    d["description"] = p.description;
    list.append(d);
  }
  return list;
}

py::list Effects() {
  py::list list;
  for (const EffectDefinition& e : EffectTable())
    for (const EffectParameter& p : e.parameters) {
      py::dict d;
      d["effect"] = e.name;
      d["parameter"] = p.name;
      d["unit"] = p.unit;
      d["neutral"] = p.neutral;
      d["lower"] = p.lower;
      d["upper"] = p.upper;
      d["typical"] = p.typical;
      d["geogrid_only"] = e.geogrid_only;
      d["description"] = p.description;
      d["effect_description"] = e.description;
      d["direct_measurement"] = e.direct_measurement;  // "" = none
      list.append(d);
    }
  return list;
}

}  // namespace
}  // namespace demcal

PYBIND11_MODULE(_core, m) {
  using namespace demcal;
  m.doc() = "demcal's C++ core: the program's commands in process, its loaders and tables";
  LeaveSignalsToHost();  // Ctrl-C is Python's: it asks the runs to stop
  m.attr("physics_version") = kPhysicsVersion;
  m.attr("version") = DEMCAL_VERSION;
  m.def(
      "run",
      [](const std::vector<std::string>& args) {
        return RunInterruptible([&] {
          std::ostringstream out, err;
          std::vector<std::string> argv = {"demcal"};
          argv.insert(argv.end(), args.begin(), args.end());
          const int code = RunCommandLine(argv, out, err);
          return std::make_tuple(code, out.str(), err.str());  // no Python objects here
        });
      },
      "Runs `demcal ARGS...` in process (GIL released): (exit code, CLI11's help or "
      "parse-error text on stdout, on stderr). A command's error is raised.");
  m.def(
      "command_options",
      [](const std::string& command) {
        py::list list;
        for (const CommandOption& o : CommandOptions(command)) {
          py::dict d;
          d["name"] = o.name;
          d["help"] = o.help;
          d["flag"] = o.flag;
          d["repeatable"] = o.repeatable;
          d["positional"] = o.positional;
          list.append(d);
        }
        return list;
      },
      "The options of a demcal command: name, help, flag, repeatable, positional.");
  m.def("load_lab", &LoadLabDict, py::arg("paths"), py::arg("sigma3") = "", py::arg("layers") = "",
        py::arg("columns") = "", py::arg("q_offset") = "keep", py::arg("q_tolerance") = 0.0,
        py::arg("quiet") = false,
        "The recordings as demcal reads them (the --lab options of the program).");
  m.def("parameters", &Parameters, "The model's parameters with units, bounds and defaults.");
  m.def("effects", &Effects, "The optional physics effects' parameters with units and bounds.");
}
