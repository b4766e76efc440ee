// fibreflow's Python module, _fibreflow (docs/python.md): the library's
// run, hfcrit, population and sweep on a case given as TOML text, with the
// GIL released while they work and SIGINT turned into KeyboardInterrupt.
// The Python package fibreflow (python/fibreflow/__init__.py) wraps it:
// cases from files and dicts, NumPy arrays and pandas tables of the files
// these write.
#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <toml++/toml.h>

#include <csignal>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/interrupt.hpp"
#include "fibreflow/driver/simulation.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/hfcrit.hpp"
#include "fibreflow/screen/population.hpp"
#include "fibreflow/screen/screening.hpp"
#include "fibreflow/screen/sweep.hpp"
#include "fibreflow/version.hpp"

namespace py = pybind11;
namespace ff = fibreflow;

namespace {

// ---- cases from Python values -------------------------------------------

toml::table to_table(const py::dict& dict, const std::string& where);

// One TOML value from a Python one; `where` names its key in messages.
void insert(toml::table& table, const std::string& key, const py::handle& value,
            const std::string& where);

// A Python integer as TOML's 64-bit one, or an InputError naming its key.
std::int64_t to_integer(const py::handle& value, const std::string& where) {
  const py::int_ integer(py::reinterpret_borrow<py::object>(value));
  int overflow = 0;
  const long long result = PyLong_AsLongLongAndOverflow(integer.ptr(), &overflow);
  if (overflow != 0)
    throw ff::InputError(where + ": the integer " + py::str(integer.ptr()).cast<std::string>() +
                         " is beyond a TOML integer's 64 bits");
  if (result == -1 && PyErr_Occurred()) throw py::error_already_set();
  return static_cast<std::int64_t>(result);
}

toml::array to_array(const py::handle& sequence, const std::string& where) {
  toml::array array;
  long index = 0;
  for (const py::handle item : sequence) {
    const std::string at = where + "[" + std::to_string(index++) + "]";
    if (py::isinstance<py::bool_>(item)) {
      array.push_back(item.cast<bool>());
    } else if (py::isinstance<py::int_>(item) || py::hasattr(item, "__index__")) {
      array.push_back(to_integer(item, at));
    } else if (py::isinstance<py::float_>(item)) {
      array.push_back(item.cast<double>());
    } else if (py::isinstance<py::str>(item)) {
      array.push_back(item.cast<std::string>());
    } else if (py::isinstance<py::dict>(item)) {
      array.push_back(to_table(py::reinterpret_borrow<py::dict>(item), at));
    } else if (py::isinstance<py::list>(item) || py::isinstance<py::tuple>(item)) {
      array.push_back(to_array(item, at));
    } else {
      throw ff::InputError(at +
                           ": a case value must be a bool, number, string, list or dict, got " +
                           std::string(py::str(py::type::of(item).attr("__name__"))));
    }
  }
  return array;
}

void insert(toml::table& table, const std::string& key, const py::handle& value,
            const std::string& where) {
  if (py::isinstance<py::bool_>(value)) {
    table.insert_or_assign(key, value.cast<bool>());
  } else if (py::isinstance<py::float_>(value)) {
    table.insert_or_assign(key, value.cast<double>());
  } else if (py::isinstance<py::int_>(value) || py::hasattr(value, "__index__")) {
    table.insert_or_assign(key, to_integer(value, where));
  } else if (py::isinstance<py::str>(value)) {
    table.insert_or_assign(key, value.cast<std::string>());
  } else if (py::isinstance<py::dict>(value)) {
    table.insert_or_assign(key, to_table(py::reinterpret_borrow<py::dict>(value), where));
  } else if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value)) {
    table.insert_or_assign(key, to_array(value, where));
  } else if (py::hasattr(value, "tolist")) {  // a NumPy array or scalar
    const py::object plain = value.attr("tolist")();
    insert(table, key, plain, where);
  } else {
    throw ff::InputError(where +
                         ": a case value must be a bool, number, string, list or dict, got " +
                         std::string(py::str(py::type::of(value).attr("__name__"))));
  }
}

toml::table to_table(const py::dict& dict, const std::string& where) {
  toml::table table;
  for (const auto& [key, value] : dict) {
    if (!py::isinstance<py::str>(key)) throw ff::InputError(where + ": table keys must be strings");
    const std::string name = key.cast<std::string>();
    insert(table, name, value, where.empty() ? name : where + "." + name);
  }
  return table;
}

/// The TOML text of a case given as nested dicts.
std::string toml_text(const py::dict& dict) {
  std::ostringstream out;
  out << to_table(dict, "");
  return out.str();
}

// ---- running ------------------------------------------------------------

// SIGINT and SIGTERM recorded for the library (interrupt.hpp) while a call
// works without the GIL; Python's own handlers are put back afterwards.
// Only the main thread installs them (Python delivers signals there).
class SignalScope {
 public:
  SignalScope() {
    ff::reset_interrupt();
    active_ = py::module_::import("threading")
                  .attr("current_thread")()
                  .is(py::module_::import("threading").attr("main_thread")());
    if (!active_) return;
    struct sigaction action {};
    action.sa_handler = [](int signal_number) { ff::request_interrupt(signal_number); };
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, &old_int_);
    sigaction(SIGTERM, &action, &old_term_);
  }
  ~SignalScope() {
    if (active_) {
      sigaction(SIGINT, &old_int_, nullptr);
      sigaction(SIGTERM, &old_term_, nullptr);
    }
    ff::reset_interrupt();
  }
  SignalScope(const SignalScope&) = delete;
  SignalScope& operator=(const SignalScope&) = delete;

 private:
  bool active_ = false;
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

/// Runs `work` without the GIL, with the signal scope around it.
template <class Work>
auto without_gil(Work&& work) {
  SignalScope signals;
  py::gil_scoped_release release;
  return work();
}

ff::CaseDescription read_case(const std::string& text, const std::string& source) {
  return ff::read_case_text(text, source);
}

/// An enumeration's value from its name, or an InputError naming the
/// argument and the names it takes.
template <class E, std::size_t N>
E named(const std::array<ff::EnumName<E>, N>& names, const std::string& name,
        const char* argument) {
  if (const std::optional<E> value = ff::value_named(names, name)) return *value;
  std::string allowed;
  for (const std::string& n : ff::names_of(names)) allowed += (allowed.empty() ? "" : ", ") + n;
  throw ff::InputError(fmt::format("{} = '{}': expected one of {}", argument, name, allowed));
}

/// A table kept by the run (RunOptions::trajectory) as column name ->
/// NumPy array: float64, the "point" index int64 as pandas reads it from
/// the CSV.
py::dict table_arrays(const ff::NumericTable& table) {
  py::dict out;
  const std::size_t rows = table.rows(), width = table.columns.size();
  for (std::size_t c = 0; c < width; ++c) {
    if (table.columns[c] == "point") {
      py::array_t<std::int64_t> column(static_cast<py::ssize_t>(rows));
      auto view = column.mutable_unchecked<1>();
      for (std::size_t r = 0; r < rows; ++r)
        view(static_cast<py::ssize_t>(r)) = static_cast<std::int64_t>(table.values[r * width + c]);
      out[py::str(table.columns[c])] = column;
    } else {
      py::array_t<double> column(static_cast<py::ssize_t>(rows));
      auto view = column.mutable_unchecked<1>();
      for (std::size_t r = 0; r < rows; ++r)
        view(static_cast<py::ssize_t>(r)) = table.values[r * width + c];
      out[py::str(table.columns[c])] = column;
    }
  }
  return out;
}

py::dict run(const std::string& text, const std::string& source, const std::string& folder,
             bool overwrite, std::optional<double> start_height, const std::string& reference) {
  ff::CaseDescription c = read_case(text, source);
  if (!reference.empty())
    ff::set_height_reference(c, named(ff::height_reference_names, reference, "reference"));
  if (start_height) ff::set_start_height(c, *start_height);
  ff::RunOptions options;
  options.overwrite = overwrite;
  ff::Trajectory trajectory;
  options.trajectory = &trajectory;
  const ff::RunReport report = without_gil([&] { return ff::run_case(c, folder, options); });
  py::dict out;
  out["time_series"] = table_arrays(trajectory.time_series);
  out["shapes"] = table_arrays(trajectory.shapes);
  out["status"] = report.status;
  out["contact_outcome"] = report.contact_outcome;
  out["accepted_steps"] = report.stats.accepted_steps;
  out["rejected_steps"] = report.stats.rejected_steps;
  out["rhs_evaluations"] = report.stats.rhs_evaluations;
  out["end_time"] = report.stats.end_time;
  out["wall_time"] = report.wall_time;
  out["folder"] = report.output_folder.string();
  return out;
}

py::dict hfcrit(const std::string& text, const std::string& source, std::optional<double> low,
                double high, double tolerance, std::optional<int> scan_given,
                const std::string& rule_given, const std::string& folder) {
  const ff::CaseDescription c = read_case(text, source);
  ff::HfcritRequest request;
  request.low = low;
  request.high = high;
  request.tolerance = tolerance;
  request.scan_points = scan_given;
  if (!rule_given.empty()) request.rule = named(ff::contact_rule_names, rule_given, "rule");
  // The command's search (screen/hfcrit.hpp): the result is hfcrit.json's
  // content, written into `folder` too when one is given.
  const ff::HfcritReport report = without_gil([&] {
    const ff::Scenario scenario(c);
    return ff::run_hfcrit(scenario, ff::plan_hfcrit(scenario, request), folder);
  });
  return py::module_::import("json").attr("loads")(report.json.dump());
}

py::dict population(const std::string& text, const std::string& source, const std::string& folder,
                    int threads, bool resume) {
  const ff::CaseDescription c = read_case(text, source);
  if (!c.has_population)
    throw ff::InputError(source + ": no [population] table: see docs/population.md");
  if (threads < 0 || threads > 1024)
    throw ff::InputError("threads must lie in [0, 1024] (0: all cores)");
  ff::PopulationOptions options;
  options.threads = threads;
  options.resume = resume;
  const ff::PopulationReport report =
      without_gil([&] { return ff::run_population(c, folder, options, nullptr); });
  py::dict out;
  out["status"] = report.status;
  out["fibres"] = report.fibres;
  out["run_now"] = report.run_now;
  out["resumed_from"] = report.resumed_from;
  out["entered"] = report.entered;
  out["undecided"] = report.undecided;
  out["passage_ratio"] = report.passage_ratio;
  out["wall_time"] = report.wall_time;
  out["threads"] = report.threads;
  return out;
}

py::dict sweep(const std::string& text, const std::string& source, const std::string& folder,
               int threads, bool resume) {
  const ff::CaseDescription c = read_case(text, source);
  if (!c.has_sweep)
    throw ff::InputError(source + ": no [sweep] table: see docs/population.md#sweeps");
  if (threads < 0 || threads > 1024)
    throw ff::InputError("threads must lie in [0, 1024] (0: all cores)");
  ff::SweepOptions options;
  options.threads = threads;
  options.resume = resume;
  const ff::SweepReport report =
      without_gil([&] { return ff::run_sweep(c, folder, options, nullptr); });
  py::dict out;
  out["status"] = report.status;
  out["points"] = report.points;
  out["run_now"] = report.run_now;
  out["resumed_from"] = report.resumed_from;
  out["wall_time"] = report.wall_time;
  out["threads"] = report.threads;
  return out;
}

std::string check(const std::string& text, const std::string& source) {
  return ff::check_case(read_case(text, source)).dump();
}

}  // namespace

PYBIND11_MODULE(_fibreflow, m) {
  m.doc() = "fibreflow's library calls (use the fibreflow package: docs/python.md)";
  m.attr("__version__") = ff::version;

  // The exit-status classes of docs/cli.md as exceptions; each carries
  // .status, the command line's exit status for the same failure.
  static py::exception<ff::Error> error(m, "Error", PyExc_RuntimeError);
  static py::exception<ff::InputError> input_error(m, "InputError", error.ptr());
  static py::exception<ff::OutputError> output_error(m, "OutputError", error.ptr());
  static py::exception<ff::NumericalFailure> numerical(m, "NumericalFailure", error.ptr());
  static py::exception<ff::SolverFailure> solver(m, "SolverFailure", error.ptr());
  // The status of one raised from Python (an unreadable case file), as
  // the command line's for the same failure; a raised C++ error sets its own.
  error.attr("status") = static_cast<int>(ff::ExitStatus::internal_error);
  input_error.attr("status") = static_cast<int>(ff::ExitStatus::input_error);
  output_error.attr("status") = static_cast<int>(ff::ExitStatus::output_error);
  numerical.attr("status") = static_cast<int>(ff::ExitStatus::numerical_failure);
  solver.attr("status") = static_cast<int>(ff::ExitStatus::numerical_failure);
  py::register_exception_translator([](std::exception_ptr p) {
    auto raise = [](PyObject* type, const ff::Error& e) {
      py::object instance =
          py::reinterpret_steal<py::object>(PyObject_CallFunction(type, "s", e.what()));
      instance.attr("status") = static_cast<int>(e.status());
      PyErr_SetObject(type, instance.ptr());
    };
    try {
      if (p) std::rethrow_exception(p);
    } catch (const ff::Interrupted& e) {
      PyErr_SetString(PyExc_KeyboardInterrupt, e.what());
    } catch (const ff::InputError& e) {
      raise(input_error.ptr(), e);
    } catch (const ff::OutputError& e) {
      raise(output_error.ptr(), e);
    } catch (const ff::NumericalFailure& e) {
      raise(numerical.ptr(), e);
    } catch (const ff::SolverFailure& e) {
      raise(solver.ptr(), e);
    } catch (const ff::Error& e) {
      raise(error.ptr(), e);
    }
  });

  m.def("toml_text", &toml_text, py::arg("case"), "The TOML text of a case given as nested dicts");
  m.def("check", &check, py::arg("text"), py::arg("source"),
        "Reads and validates a case; returns its echo (JSON text)");
  m.def("run", &run, py::arg("text"), py::arg("source"), py::arg("folder"), py::arg("overwrite"),
        py::arg("start_height") = py::none(), py::arg("reference") = "");
  m.def("hfcrit", &hfcrit, py::arg("text"), py::arg("source"), py::arg("low") = py::none(),
        py::arg("high"), py::arg("tolerance"), py::arg("scan_points"), py::arg("rule") = "",
        py::arg("folder") = "");
  m.def("population", &population, py::arg("text"), py::arg("source"), py::arg("folder"),
        py::arg("threads"), py::arg("resume"));
  m.def("sweep", &sweep, py::arg("text"), py::arg("source"), py::arg("folder"), py::arg("threads"),
        py::arg("resume"));
}
