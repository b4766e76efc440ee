// What a case says of its flow ([flow], docs/case-file.md), one spec per
// kind of flow, each with what it alone knows: its walls (the slot channel
// makes its own) and the time over which it changes along a fibre's path.
// make_flow (io/case_file.hpp) builds the field a spec describes.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "fibreflow/flow/flow.hpp"
#include "fibreflow/flow/gridded_flow.hpp"
#include "fibreflow/flow/slot_flow.hpp"
#include "fibreflow/flow/slot_pulse.hpp"
#include "fibreflow/geometry/walls.hpp"

namespace fibreflow {

/// The time over which a flow changes along a fibre's path, and what it is
/// made of: a fibre's Stokes number is tau_n / this.
struct FlowTimeScale {
  double seconds = std::numeric_limits<double>::infinity();  // infinite: at rest
  std::string basis;
};

namespace detail {
inline double over(double length, double speed) {
  return speed > 0.0 ? length / speed : std::numeric_limits<double>::infinity();
}
}  // namespace detail

struct UniformFlowSpec {
  Vec2 velocity = Vec2::Zero();  // m/s
  /// None of its own: a uniform flow changes along no path.
  std::optional<FlowTimeScale> time_scale() const { return std::nullopt; }
};

struct SimpleShearFlowSpec {
  double shear_rate = 0.0;        // G (1/s)
  double reference_height = 0.0;  // y0, where U = 0 (m)
  std::optional<FlowTimeScale> time_scale() const {
    return FlowTimeScale{detail::over(1.0, std::abs(shear_rate)), "1 / shear rate"};
  }
};

struct PlanarExtensionFlowSpec {
  double strain_rate = 0.0;              // E (1/s)
  Vec2 stagnation_point = Vec2::Zero();  // m
  std::optional<FlowTimeScale> time_scale() const {
    return FlowTimeScale{detail::over(1.0, std::abs(strain_rate)), "1 / strain rate"};
  }
};

struct PoiseuilleFlowSpec {
  double centreline_velocity = 0.0;  // m/s
  double half_height = 0.0;          // m
  double centre_height = 0.0;        // m
  std::optional<FlowTimeScale> time_scale() const {
    return FlowTimeScale{detail::over(half_height, std::abs(centreline_velocity)),
                         "half height / centreline velocity"};
  }
};

struct ValidationFlowSpec {
  double peak_velocity = 0.0;     // U* (m/s)
  double centre_height = 0.0;     // m
  double reference_length = 0.0;  // L_ref (m)
  std::optional<FlowTimeScale> time_scale() const {
    return FlowTimeScale{detail::over(reference_length, std::abs(peak_velocity)),
                         "reference length / peak velocity"};
  }
};

struct SlotChannelFlowSpec {
  SlotChannelSpec slot;
  SlotPulse pulse;                   // [flow.pulse]: steady without it
  UnsteadySlotSettings unsteady;     // the pulse solved in time (reynolds > 0)
  std::filesystem::path cache_file;  // where the field is kept ("" nowhere)
  GridInterpolation interpolation = GridInterpolation::bicubic;
  std::optional<FlowTimeScale> time_scale() const {
    return FlowTimeScale{detail::over(slot.slot_width, slot.mean_velocity),
                         "slot width / mean channel velocity"};
  }
  /// The channel's outline: the slot channel makes its own walls.
  Walls walls() const { return slot_channel_walls(slot); }
};

struct GriddedFlowSpec {
  std::filesystem::path field_file;  // the imported field ("" for a series)
  /// A time series instead: the fields of one period at equally spaced
  /// times period_start + k period / n, k = 0 .. n-1 (n >= 4), on one grid;
  /// the flow repeats with `period` (s). Empty for a steady field.
  std::vector<std::filesystem::path> series_files;
  double period = 0.0;              // s
  double period_start = 0.0;        // s: the time of series_files[0]
  std::string format = "vtk";       // "vtk" or "csv"
  std::string vector_name;          // vtk: the VECTORS to use ("" the first)
  std::string mask_name = "solid";  // the solid-node mask's name
  bool mask_given = false;          // named in the case: the file must have it
  double length_unit = 1.0;         // metres per file length unit
  double velocity_unit = 1.0;       // m/s per file velocity unit
  GridInterpolation interpolation = GridInterpolation::bicubic;
  /// None of its own: an imported field's scale is the fibre's.
  std::optional<FlowTimeScale> time_scale() const { return std::nullopt; }
};

/// One alternative per FlowKind, in its order.
using FlowVariant =
    std::variant<UniformFlowSpec, SimpleShearFlowSpec, PlanarExtensionFlowSpec, PoiseuilleFlowSpec,
                 ValidationFlowSpec, SlotChannelFlowSpec, GriddedFlowSpec>;
static_assert(
    std::is_same_v<
        std::variant_alternative_t<static_cast<std::size_t>(FlowKind::slot_channel), FlowVariant>,
        SlotChannelFlowSpec> &&
        std::is_same_v<
            std::variant_alternative_t<static_cast<std::size_t>(FlowKind::gridded), FlowVariant>,
            GriddedFlowSpec>,
    "FlowVariant's alternatives follow FlowKind's order");

struct FlowSpec {
  FlowVariant kind;
  double rotation = 0.0;            // frame rotation of the whole flow (rad)
  Vec2 translation = Vec2::Zero();  // frame translation of the whole flow (m)

  FlowKind type() const { return static_cast<FlowKind>(kind.index()); }
  template <class Spec>
  const Spec* as() const {
    return std::get_if<Spec>(&kind);
  }
  template <class Spec>
  Spec* as() {
    return std::get_if<Spec>(&kind);
  }
  /// The slot channel's geometry; std::bad_variant_access for another flow.
  const SlotChannelSpec& slot() const { return std::get<SlotChannelFlowSpec>(kind).slot; }
  SlotChannelSpec& slot() { return std::get<SlotChannelFlowSpec>(kind).slot; }
  /// True for a slot channel with a [flow.pulse].
  bool pulsating() const {
    const auto* s = as<SlotChannelFlowSpec>();
    return s && s->pulse.kind != SlotPulse::Kind::steady;
  }
  /// The spec's own time scale, if it has one (not a uniform or imported
  /// flow's, which follows the fibre).
  std::optional<FlowTimeScale> time_scale() const {
    return std::visit([](const auto& spec) { return spec.time_scale(); }, kind);
  }
};

}  // namespace fibreflow
