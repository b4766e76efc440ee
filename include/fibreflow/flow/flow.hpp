// The undisturbed fluid velocity field seen by a fibre (docs/flows.md).
//
// A flow knows nothing of fibres: it answers "what is U and grad U at this
// point and time". Analytic, computed and imported fields all implement it.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "fibreflow/base/names.hpp"

namespace fibreflow {

/// The flows a case can name ([flow] type).
enum class FlowKind {
  uniform,
  simple_shear,
  planar_extension,
  poiseuille,
  validation,
  slot_channel,
  gridded
};
inline constexpr std::array<EnumName<FlowKind>, 7> flow_kind_names{
    {{FlowKind::uniform, "uniform"},
     {FlowKind::simple_shear, "simple-shear"},
     {FlowKind::planar_extension, "planar-extension"},
     {FlowKind::poiseuille, "poiseuille"},
     {FlowKind::validation, "validation"},
     {FlowKind::slot_channel, "slot-channel"},
     {FlowKind::gridded, "gridded"}}};
inline std::string to_string(FlowKind kind) {
  return name_of(flow_kind_names, kind);
}

using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;

/// Velocity U (m/s) and its gradient G_ij = dU_i/dx_j (1/s) at a point.
struct FlowSample {
  Vec2 velocity = Vec2::Zero();
  Mat2 gradient = Mat2::Zero();
};

/// Where a field that searches for points (a gridded field's cells) found
/// each of one caller's points last time: a fibre's nodes move little from
/// one right-hand side to the next, so each search starts where its node
/// was. Belongs to one caller (a fibre's workspace), never shared between
/// threads. Any content is safe: a stale hint costs only a longer search,
/// and the cell found, so the result, does not depend on it.
struct LookupHints {
  std::vector<int> cells;  // (i, j) of point k at 2 k, 2 k + 1; -1: none yet
};

class FlowField {
 public:
  virtual ~FlowField() = default;

  /// U(x, t) in m/s.
  virtual Vec2 velocity(const Vec2& x, double t) const = 0;
  /// U and grad U at (x, t).
  virtual FlowSample sample(const Vec2& x, double t) const = 0;

  /// U at many points: columns of `points` (2 x N) to columns of `out`.
  /// Fields that can do better than a loop (gridded lookups) override it.
  virtual void velocities(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& out) const;

  /// U and grad U at many points: velocities to the columns of `velocity`
  /// (2 x N), gradients to those of `gradient` (4 x N: G_00, G_10, G_01,
  /// G_11, the 2 x 2 matrix column by column).
  virtual void samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                       Eigen::Matrix4Xd& gradient) const;
  /// velocities() and samples() for points that move a little between
  /// calls (a fibre's nodes), with the caller's hints (may be null); the
  /// results are those of the plain lookups, bit for bit. By default the
  /// plain lookups.
  virtual void tracked_velocities(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& out,
                                  LookupHints* /*hints*/) const {
    velocities(points, t, out);
  }
  virtual void tracked_samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                               Eigen::Matrix4Xd& gradient, LookupHints* /*hints*/) const {
    samples(points, t, velocity, gradient);
  }

  /// U and the fluid's acceleration DU/Dt = dU/dt + (U . grad) U (m/s^2)
  /// at many points, for a fibre with inertia (docs/inertia.md). By
  /// default from samples() (dU/dt by central differences in time for an
  /// unsteady field); a gridded field interpolates nodal values instead, so
  /// that DU/Dt is continuous.
  virtual void accelerations(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                             Eigen::Matrix2Xd& acceleration) const;

  /// True when U does not depend on t (lets integrators skip dU/dt).
  virtual bool is_steady() const { return true; }
  /// Short human-readable description for logs and summaries.
  virtual std::string describe() const = 0;
};

using FlowPtr = std::shared_ptr<const FlowField>;

}  // namespace fibreflow
