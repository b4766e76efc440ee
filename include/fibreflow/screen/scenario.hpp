// A scenario: a validated case built once into what a run needs (the
// fibre model, the flow, the walls and screen, the fibre's inertia, the
// initial state), with typed settings (the model kind, the flow kind, the
// contact rule and height reference are enumerations in the case), and
// changed by value: a study varies a scenario's fibre, placement, start
// height or start time, never the case file's text. Trials, H_fcrit,
// populations and sweeps take one (docs/library.md#scenarios).
//
// A scenario is immutable and cheap to copy: its parts are shared, and a
// change rebuilds only what depends on what changed (a new fibre makes a
// new model; the flow and walls stay shared). Shared between threads.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>

#include "fibreflow/dynamics/fibre_dynamics.hpp"
#include "fibreflow/fibre/fibre_model.hpp"
#include "fibreflow/flow/flow.hpp"
#include "fibreflow/geometry/walls.hpp"
#include "fibreflow/io/case_file.hpp"

namespace fibreflow {

class Scenario {
 public:
  /// Builds the case's model, flow (solved or read from its cache; `flow`
  /// if given, the case's own flow already made), walls (make_walls) and
  /// screen. Throws InputError for what the case's reader cannot see (a
  /// gridded field whose walls do not close it).
  explicit Scenario(CaseDescription description, FlowPtr flow = nullptr);

  const CaseDescription& description() const { return *description_; }
  const std::shared_ptr<const FibreModel>& model() const { return model_; }
  const FlowPtr& flow() const { return flow_; }
  const Walls& walls() const { return *walls_; }
  /// The slot's geometry, if the walls make a screen.
  const std::optional<ScreenGeometry>& screen() const { return *screen_; }
  /// How far the flow beside the slotted wall runs back toward the slot
  /// beyond its downstream edge (backflow_beyond_edge(); 0 without a
  /// screen), measured once for every trial of the scenario.
  double backflow_length() const { return backflow_length_; }
  /// The slotted wall's level (0 without a screen).
  double entrance_y() const { return screen_->has_value() ? (*screen_)->entrance_y : 0.0; }
  const FibreInertia& inertia() const { return inertia_; }
  /// The case's initial state q0 for its model.
  const Eigen::VectorXd& initial_state() const { return q0_; }

  FibreModelKind model_kind() const { return description_->fibre.model(); }
  FlowKind flow_kind() const { return description_->flow.type(); }
  ContactRule rule() const { return description_->contact.rule; }
  HeightReference height_reference() const { return description_->contact.height_reference; }
  const IntegratorSettings& integrator() const { return description_->integrator; }
  double start_time() const { return description_->start_time; }
  double end_time() const { return description_->end_time; }

  /// The same scenario with another fibre (set_fibre: what follows from
  /// the fibre derived again and checked); the placement kept. Throws
  /// InputError naming the quantity.
  Scenario with_fibre(const FibreSpec& fibre) const;
  /// Placed at (X, Y, phi) of the undeflected fibre's midpoint frame, the
  /// modal amplitudes kept.
  Scenario with_placement(const Eigen::Vector3d& placement) const;
  /// Released with its height reference point `height` above the slotted
  /// wall (the undeflected fibre at its orientation). Throws InputError
  /// without a screen.
  Scenario with_start_height(double height) const;
  /// Another point to measure start heights from (hfcrit, --start-height).
  Scenario with_height_reference(HeightReference reference) const;
  /// Starting at `start_time`, the run as long as before.
  Scenario with_start_time(double start_time) const;
  Scenario with_rule(ContactRule rule) const;

 private:
  Scenario() = default;
  /// A copy with the description changed by `edit` and the model,
  /// inertia and initial state rebuilt from it.
  template <class Edit>
  Scenario changed(Edit&& edit, bool new_model) const;

  std::shared_ptr<const CaseDescription> description_;
  std::shared_ptr<const FibreModel> model_;
  FlowPtr flow_;
  std::shared_ptr<const Walls> walls_;
  std::shared_ptr<const std::optional<ScreenGeometry>> screen_;
  FibreInertia inertia_;
  Eigen::VectorXd q0_;
  double backflow_length_ = 0.0;
};

/// make_scenario(case): the scenario a validated case describes.
inline Scenario make_scenario(CaseDescription description, FlowPtr flow = nullptr) {
  return Scenario(std::move(description), std::move(flow));
}

}  // namespace fibreflow
