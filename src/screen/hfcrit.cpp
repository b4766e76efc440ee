#include "fibreflow/screen/hfcrit.hpp"

#include <numbers>
#include <optional>
#include <utility>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/io/output.hpp"

namespace fibreflow {

HfcritPlan plan_hfcrit(const Scenario& scenario, const HfcritRequest& request) {
  HfcritPlan plan;
  plan.scan_points =
      request.scan_points ? *request.scan_points : default_scan_points(scenario.description());
  plan.rule = request.rule ? *request.rule : scenario.rule();
  // The default low end: the lowest height at which the fibre fits (radius
  // included), whatever the reference point, plus 1 % of its diameter.
  plan.low = request.low ? *request.low : default_search_low(scenario);
  plan.high = request.high;
  plan.tolerance = request.tolerance;
  check_critical_height_search(plan.low, plan.high, plan.tolerance, plan.scan_points);
  return plan;
}

HfcritReport run_hfcrit(const Scenario& scenario, const HfcritPlan& plan,
                        const std::filesystem::path& folder,
                        const std::function<void(const TrialResult&)>& on_trial) {
  const CaseDescription& c = scenario.description();
  // Claim the output folder before the search, not after it: an unwritable
  // one, or one another run holds, is refused before any trial.
  std::optional<OutputFolder> claim;
  if (!folder.empty()) claim.emplace(folder, /*allow_existing=*/true);
  HfcritReport report;
  nlohmann::ordered_json& json = report.json;
  json["case"] = c.name;
  json["rule"] = to_string(plan.rule);
  json["height_reference"] = to_string(c.contact.height_reference);
  json["orientation_deg"] = c.initial.placement(2) * 180.0 / std::numbers::pi;
  json["status"] = "running";
  json["low_m"] = plan.low;
  json["high_m"] = plan.high;
  json["tolerance_m"] = plan.tolerance;
  json["scan_points"] = plan.scan_points;
  // The fibre's mass and Stokes numbers (docs/inertia.md), at the case's
  // own start.
  json["inertia"] = inertia_json(c, *scenario.flow(), *scenario.model(), scenario.initial_state());
  json["trials"] = nlohmann::ordered_json::array();
  auto save = [&]() {
    if (claim) write_json_atomically(claim->path() / "hfcrit.json", json);
  };
  save();
  try {
    report.result = find_critical_height(
        scenario, plan.low, plan.high, plan.tolerance, plan.scan_points,
        [&](const TrialResult& t) {
          json["trials"].push_back({{"height_m", t.height},
                                    {"outcome", to_string(t.outcome)},
                                    {"time_s", t.time},
                                    {"wall", t.wall},
                                    {"rhs_evaluations", t.rhs_evaluations},
                                    {"max_deflection_over_length", t.max_deflection_over_length}});
          if (t.max_deflection_over_length > report.most_deflected) {
            report.most_deflected = t.max_deflection_over_length;
            report.most_deflected_time = t.time;
          }
          if (on_trial) on_trial(t);
          save();
        },
        plan.rule);
  } catch (const Interrupted& interrupt) {
    json["status"] = "interrupted";
    json["reason"] = interrupt.what();
    save();
    throw;
  } catch (const Error& error) {
    json["status"] = "failed";
    json["reason"] = error.what();
    save();
    throw;
  }
  if (scenario.model_kind() == FibreModelKind::modal &&
      report.most_deflected > small_deflection_limit)
    warn("hfcrit: a trial's " +
         small_deflection_warning(report.most_deflected, report.most_deflected_time));
  json["status"] = "completed";
  json["critical_height_m"] = report.result.critical_height;
  json["lowest_passing_height_m"] = report.result.lowest_passing;
  save();
  return report;
}

}  // namespace fibreflow
