#include "fibreflow/screen/scenario.hpp"

#include <fmt/format.h>

#include <utility>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/screen/screening.hpp"

namespace fibreflow {

Scenario::Scenario(CaseDescription description, FlowPtr flow)
    : flow_(flow ? std::move(flow) : make_flow(description.flow)) {
  auto walls = std::make_shared<const Walls>(make_walls(description, *flow_));
  screen_ = std::make_shared<const std::optional<ScreenGeometry>>(screen_geometry(*walls));
  walls_ = std::move(walls);
  if (*screen_) backflow_length_ = backflow_beyond_edge(*flow_, **screen_, description.start_time);
  model_ = make_fibre_model(description);
  inertia_ = fibre_inertia(description);
  q0_ = fibreflow::initial_state(description, *model_);
  description_ = std::make_shared<const CaseDescription>(std::move(description));
}

template <class Edit>
Scenario Scenario::changed(Edit&& edit, bool new_model) const {
  Scenario next = *this;
  auto description = std::make_shared<CaseDescription>(*description_);
  edit(*description);
  if (new_model) {
    next.model_ = make_fibre_model(*description);
    next.inertia_ = fibre_inertia(*description);
  }
  next.q0_ = fibreflow::initial_state(*description, *next.model_);
  next.description_ = std::move(description);
  return next;
}

Scenario Scenario::with_fibre(const FibreSpec& fibre) const {
  return changed([&](CaseDescription& c) { set_fibre(c, fibre); }, true);
}

Scenario Scenario::with_placement(const Eigen::Vector3d& placement) const {
  return changed([&](CaseDescription& c) { c.initial.placement = placement; }, false);
}

Scenario Scenario::with_start_height(double height) const {
  if (!screen())
    throw InputError(
        fmt::format("{}: starting heights need a screen: a slot-channel flow, or [walls] with a "
                    "slot-downstream wall",
                    description_->source.string()));
  const double y = midpoint_y_for_height(*model_, q0_, entrance_y(), height, height_reference());
  return changed([&](CaseDescription& c) { c.initial.placement(1) = y; }, false);
}

Scenario Scenario::with_height_reference(HeightReference reference) const {
  return changed([&](CaseDescription& c) { c.contact.height_reference = reference; }, false);
}

Scenario Scenario::with_start_time(double start_time) const {
  return changed(
      [&](CaseDescription& c) {
        c.end_time += start_time - c.start_time;
        c.start_time = start_time;
      },
      false);
}

Scenario Scenario::with_rule(ContactRule rule) const {
  return changed([&](CaseDescription& c) { c.contact.rule = rule; }, false);
}

}  // namespace fibreflow
