// The H_fcrit search as the command runs it (docs/cli.md#hfcrit): the
// search's settings resolved from the scenario, hfcrit.json written after
// every trial, and the summary a program or Python receives. The command
// line and the Python module are thin clients of it.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>

#include "fibreflow/screen/scenario.hpp"
#include "fibreflow/screen/screening.hpp"

namespace fibreflow {

/// What a user may leave out; `plan_hfcrit` fills it in.
struct HfcritRequest {
  std::optional<double> low;        // m; default_search_low
  double high = 1.0e-3;             // m
  double tolerance = 1.0e-6;        // m
  std::optional<int> scan_points;   // default_scan_points
  std::optional<ContactRule> rule;  // the scenario's
};

/// The search resolved and checked (check_critical_height_search).
struct HfcritPlan {
  double low = 0.0, high = 0.0, tolerance = 0.0;
  int scan_points = 0;
  ContactRule rule = ContactRule::first_contact;
};

/// Resolves the defaults against the scenario. Throws InputError for a
/// search that cannot run.
HfcritPlan plan_hfcrit(const Scenario& scenario, const HfcritRequest& request);

struct HfcritReport {
  CriticalHeight result;
  /// hfcrit.json's content: the case, rule, height reference, the search,
  /// the fibre's inertia block, every trial, the status and H_fcrit.
  nlohmann::ordered_json json;
  /// The largest deflection over length of any trial, and its time.
  double most_deflected = 0.0, most_deflected_time = 0.0;
};

/// Runs the search. With a `folder`, claims it before the first trial and
/// rewrites hfcrit.json atomically after every trial ("running"), and at
/// the end ("completed"; "interrupted" or "failed" with the reason, then
/// the error rethrown), so that a search stopped midway keeps every
/// finished trial. `on_trial` sees each trial as it ends. Warns once when a
/// modal trial went past the small-deflection limit.
HfcritReport run_hfcrit(const Scenario& scenario, const HfcritPlan& plan,
                        const std::filesystem::path& folder = {},
                        const std::function<void(const TrialResult&)>& on_trial = {});

}  // namespace fibreflow
