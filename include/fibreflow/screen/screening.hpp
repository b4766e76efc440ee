// Screening answers (docs/slot.md#critical-height): does a fibre released
// at height H_f enter the slot, and the largest H_f for which it does.
#pragma once

#include <functional>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "fibreflow/contact/contact.hpp"
#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/io/case_file.hpp"
#include "fibreflow/screen/scenario.hpp"

namespace fibreflow {

/// The case's walls and what watches them in one run (docs/slot.md):
/// under the first-contact rule a ContactMonitor ends the run at the first
/// touch; under the continued rule contact forces keep the fibre out of
/// the walls and a ScreeningMonitor ends it when the screen has decided.
class ContactWatch {
 public:
  /// Checks the start: the fibre (radius included) must lie in the fluid,
  /// clear of every wall; throws InputError naming the point and wall.
  /// `deciding_walls_only` watches, under the first-contact rule, only the
  /// walls that decide screening (the thesis's rule, used by hfcrit).
  /// In a pulsating flow the watch reads `flow` (the backflush) while it
  /// runs: the flow must outlive it.
  ContactWatch(const CaseDescription& description, std::shared_ptr<const FibreModel> model,
               const FlowField& flow, const Eigen::VectorXd& q0, ContactRule rule,
               bool deciding_walls_only);
  /// The same with the case's walls already made (make_walls), and the
  /// flow's backflow_beyond_edge() if already measured (NaN: measured here).
  ContactWatch(const CaseDescription& description, std::shared_ptr<const FibreModel> model,
               const FlowField& flow, Walls walls, const Eigen::VectorXd& q0, ContactRule rule,
               bool deciding_walls_only,
               double backflow_length = std::numeric_limits<double>::quiet_NaN());

  /// False when the case has no walls and an unbounded domain (nothing to
  /// watch).
  bool active() const { return !walls_.segments.empty() || domain_ != nullptr; }
  ContactRule rule() const { return rule_; }
  const Walls& walls() const { return walls_; }
  /// Installs the contact forces (continued rule) in the dynamics.
  void install(FibreDynamics& dynamics) const;
  /// The integrator's event function: the first decision in the step, or -1.
  double locate(const StepInterpolant& step, const FibreOdeSystem& system);
  std::optional<ContactEvent> event() const;
  /// At the end of a run without a decision (end time, collapsed steps):
  /// `stapled` if the fibre q is held across the slot's downstream edge.
  void finish(double time, const Eigen::VectorXd& q);
  /// What decides by position (entry depth, pass distance, staple time).
  const ScreenDecision& decision() const { return decision_; }
  /// ScreeningMonitor::arrival_height (NaN without a screen).
  double arrival_height() const;
  /// In a pulsating flow, the holds across the slot's downstream edge
  /// (stapling) that a backflush ended, and their time (s); 0 otherwise.
  int backflush_releases() const;
  double released_hold_time() const;
  /// True when the event is a wall touch (first-contact), not a position.
  bool decided_by_touch() const { return decided_by_touch_; }
  /// The outcome for a summary: rule, outcome, time, wall and points.
  nlohmann::ordered_json to_json(double end_time) const;

 private:
  ContactRule rule_;
  Walls walls_;
  ScreenDecision decision_;
  bool decided_by_touch_ = false;
  std::unique_ptr<ContactMonitor> first_contact_;
  std::unique_ptr<ScreeningMonitor> screening_;
  std::unique_ptr<DomainMonitor> domain_;  // no screen, a finite domain
  std::shared_ptr<ContactConstraint> constraint_;
};

/// How far beyond the slot's downstream edge the flow along the slotted
/// wall runs back toward the slot (m; 0 where it runs downstream from the
/// edge): where the dividing streamline meets the wall. Measured on the
/// flow 0.02, 0.05 and 0.1 slot widths above the wall (half-depths without
/// an upstream wall), every hundredth of that width up to four widths, the
/// longest of the three; for a periodic flow the longest over 16 phases of
/// a period.
double backflow_beyond_edge(const FlowField& flow, const ScreenGeometry& screen, double time);

/// Whether `name` is one a trial's wall (fibres.csv, sweep.csv) can hold:
/// empty, a wall's role (to_string(WallRole)), "outlet", a domain edge a
/// fibre left through, or a parenthesised decision ("(screen decided)").
/// What --resume checks kept rows against.
bool is_trial_wall_name(const std::string& name);

/// The screen's positional decision for a case (docs/passage.md): the
/// entry depth (default the slot's width, or half its depth without an
/// upstream wall), the pass distance (default the larger of the fibre's
/// length and twice the flow's backflow_beyond_edge(), `backflow_length`
/// if given, else measured) and, under the continued rule, the staple time
/// (default 20 fibre lengths' travel at the channel's mean velocity, or at
/// the flow's speed a fibre length beyond the corner).
ScreenDecision screen_decision(const CaseDescription& description, ContactRule rule,
                               const FlowField& flow, const FibreModel& model,
                               const ScreenGeometry& screen, const Walls& walls,
                               double backflow_length = std::numeric_limits<double>::quiet_NaN());

/// The midpoint height Y that puts the case's fibre's `reference` point
/// (ContactSpec::height_reference) `height` above the slotted wall at
/// `entrance_y`, the fibre undeflected at its initial orientation.
double midpoint_y_for_height(const CaseDescription& description, double entrance_y, double height,
                             HeightReference reference);
/// The same for a model already made and its state q0 (placement and
/// orientation kept, deflection ignored).
double midpoint_y_for_height(const FibreModel& model, const Eigen::VectorXd& q0, double entrance_y,
                             double height, HeightReference reference);
/// The case's start height reference replaced (its summary's echo too):
/// the command's and Python's --reference.
void set_height_reference(CaseDescription& description, HeightReference reference);
/// The case's fibre released with its height reference point `height`
/// above the slotted wall (the summary's echo records the override): the
/// command's --start-height and Python's start_height.
void set_start_height(CaseDescription& description, double height);
/// The reference point's height above `entrance_y` of a placed fibre.
double reference_height(const FibreModel& model, const Eigen::VectorXd& q, double entrance_y,
                        HeightReference reference);
/// The lowest starting height (of the reference point) at which the
/// scenario's fibre, radius included, clears every wall at its initial x
/// and orientation: hfcrit's default low end. Throws InputError if none
/// below the channel's top does, or without a screen.
double lowest_fitting_height(const Scenario& scenario, HeightReference reference);

/// The fibre's mass and the fluid's inertia a case describes (inactive
/// when [fibre] gives no density or mass_per_length; docs/inertia.md).
FibreInertia fibre_inertia(const CaseDescription& description);

/// The integrator's initial state for q0: with inertia, moving at the
/// case's [initial] velocity (inertialess: q0 settled in the flow,
/// FibreOdeSystem::settled_state; at rest; or a given rigid motion), the
/// fastest bending mode measured. Install constraints on the dynamics
/// first.
std::vector<double> initial_ode_state(const CaseDescription& description, FibreOdeSystem& system,
                                      const Eigen::VectorXd& q0);

/// The time over which the flow changes along a fibre's path, and what it
/// is made of: the Stokes number of a run is tau_n / this.
FlowTimeScale flow_time_scale(const CaseDescription& description, const FlowField& flow,
                              const FibreModel& model, const Eigen::VectorXd& q0);

/// The summary's "inertia" block: masses, relaxation times, the flow's
/// time scale and the Stokes number (0 and `included: false` inertialess).
nlohmann::ordered_json inertia_json(const CaseDescription& description, const FlowField& flow,
                                    const FibreModel& model, const Eigen::VectorXd& q0);

struct TrialResult {
  double height = 0.0;  // H_f: initial height of the reference point above the slotted wall (m)
  ContactOutcome outcome = ContactOutcome::out_of_time;
  double time = 0.0;  // contact (or end) time (s)
  std::string wall;
  long rhs_evaluations = 0;
  long accepted_steps = 0;
  /// Largest |deflection| along the fibre at the decision (or end) time
  /// over its length: the small-deflection model's validity (docs/slot.md).
  double max_deflection_over_length = 0.0;
  /// The state q at the decision (or end) time, and its placement
  /// (X, Y, phi) (FibreModel::placement: the same for either model).
  Eigen::VectorXd end_state;
  Eigen::Vector3d end_placement = Eigen::Vector3d::Zero();
  /// The centroid's height above the slot entrance when it reached the
  /// slot (ScreeningMonitor::arrival_height); NaN if it never did.
  double arrival_height = std::numeric_limits<double>::quiet_NaN();
  /// Continued rule in a pulsating flow: how often the fibre, held across
  /// the downstream edge for at least a tenth of staple_time, was released
  /// by a backflush, and how long those holds lasted (s).
  int backflush_releases = 0;
  double released_hold_time = 0.0;
};

/// Runs the scenario's fibre from its initial placement until the screen
/// decides or the end time, writing nothing, under the scenario's contact
/// rule or `rule`. Throws InputError if the fibre starts outside the fluid
/// or touching a wall, NumericalFailure if the run fails (the continued
/// rule's collapsed steps are the outcome `stalled` instead).
TrialResult run_screening_trial(const Scenario& scenario);
TrialResult run_screening_trial(const Scenario& scenario, ContactRule rule);

/// Runs the scenario's fibre released from starting height `height` (of
/// its height reference point above the slotted wall), until the screen
/// decides or the end time; writes nothing. `rule`: first-contact (the
/// thesis's: deciding walls watched, no contact forces) or continued
/// (contact forces keep the fibre out of every wall until the screen
/// decides, docs/slot.md). Throws as run_screening_trial, and InputError
/// without a screen.
TrialResult run_contact_trial(const Scenario& scenario, double height,
                              ContactRule rule = ContactRule::first_contact);
/// The same for a case, its flow made or given.
TrialResult run_contact_trial(const CaseDescription& description, FlowPtr flow, double height,
                              ContactRule rule = ContactRule::first_contact);

struct CriticalHeight {
  double critical_height = 0.0;  // largest height found to enter (m)
  double lowest_passing = 0.0;   // smallest height found not to enter (m)
  std::vector<TrialResult> trials;
};

/// The heights H_fcrit's search scans before it bisects, when the user
/// gives none: 12, or 48 in a pulsating slot flow, where the heights that
/// enter need not form one interval (docs/pulsation.md).
int default_scan_points(const CaseDescription& description);

/// Throws InputError if [low, high], the tolerance or the scan cannot make
/// a search: low >= high, non-finite values, a tolerance below the spacing
/// of doubles at the bracket (bisection would stall), fewer than 2 heights.
void check_critical_height_search(double low, double high, double tolerance, int scan_points);

/// How many times finer the scan of H_fcrit's search is made next to a
/// fibre that reaches the slot's mouth without entering, above the
/// highest height that enters (find_critical_height).
inline constexpr int critical_height_refinement = 8;

/// H_fcrit: the largest H_f in [low, high] from which the fibre enters.
/// A scan of `scan_points` equally spaced heights brackets it (the largest
/// that enters and the next above), bisection narrows the bracket to
/// `tolerance` (m). Where a scanned fibre reaches the slot's mouth without
/// entering (a corner touch; held across the slot's downstream edge, or
/// pinned there) above the highest scanned height that enters, an
/// entering window may lie next to it: the scan is then made
/// `critical_height_refinement` times finer on both sides of each such
/// height, and the bracket taken from every height tried (at most
/// 2 (critical_height_refinement - 1) more trials for each). "Enters" is the thesis's first-contact
/// rule: of the deciding walls (the slot's downstream wall, the channel wall beyond it, and the
/// corner between them) the first touched is the slot's downstream wall; a corner touch does not
/// count; other walls are not watched. Throws InputError when no scanned height enters, or the
/// highest does. `flow`: the case's flow if already made (else made here).
CriticalHeight find_critical_height(const Scenario& scenario, double low, double high,
                                    double tolerance, int scan_points = 12,
                                    const std::function<void(const TrialResult&)>& on_trial = {},
                                    ContactRule rule = ContactRule::first_contact);
CriticalHeight find_critical_height(const CaseDescription& description, double low, double high,
                                    double tolerance, int scan_points = 12,
                                    const std::function<void(const TrialResult&)>& on_trial = {},
                                    ContactRule rule = ContactRule::first_contact,
                                    FlowPtr flow = nullptr);

/// The slotted wall's level of a case with a screen (0 for a slot-channel
/// flow, whose entrance is y = 0, and for a case without walls).
double entrance_level(const CaseDescription& description);

/// hfcrit's default low end of the search: the lowest height at which the
/// fibre fits (its radius included) for the case's height reference, plus
/// 1 % of its diameter.
double default_search_low(const Scenario& scenario);

}  // namespace fibreflow
