// Time-periodic flows (docs/pulsation.md): the rotor's pulse as the Stokes
// superposition of two steady fields (PulsedSlotFlow, slot_pulse.hpp) or as
// snapshots over one period of a flow solved in time (SnapshotFlowField:
// the time-periodic Navier-Stokes slot flow, or any gridded series).
#pragma once

#include <string>
#include <vector>

#include "fibreflow/flow/flow.hpp"
#include "fibreflow/flow/gridded_flow.hpp"

namespace fibreflow {

/// A flow that repeats with a period, on the grid of a gridded field.
class PeriodicFlowField : public FlowField {
 public:
  /// The period (s), and the time at which a period starts (the phase 0).
  virtual double period() const = 0;
  virtual double period_start() const { return 0.0; }
  /// The period's mean of U at x.
  virtual Vec2 mean_velocity(const Vec2& x) const = 0;
  /// The steady field of the period's mean boundary data: the grid, its
  /// fluid and the geometry (and the steady flow to compare with).
  virtual const GriddedFlowField& steady_field() const = 0;
  bool is_steady() const override { return false; }
};

/// Snapshots of a periodic field at the phases k / N of its period (k = 0 ..
/// N - 1, all on one grid with one solid mask), interpolated in time by the
/// periodic cubic through the four nearest (Catmull-Rom: U and dU/dt
/// continuous, third order) and in space as each snapshot's gridded field
/// interpolates. DU/Dt = dU/dt + the snapshots' own (U . grad) U, weighted
/// as U is (continuous; second order in the snapshots' spacing).
/// The nodes' mean velocity over snapshots on one grid (the first one's
/// grid and mask); at least one snapshot.
NodalField snapshots_mean(const std::vector<NodalField>& snapshots);

class SnapshotFlowField final : public PeriodicFlowField {
 public:
  /// Throws InputError for fewer than 4 snapshots, a period that is not
  /// positive, or snapshots on different grids.
  SnapshotFlowField(std::vector<NodalField> snapshots, double period, double period_start,
                    GriddedFlowField steady, std::string description,
                    GridInterpolation interpolation = GridInterpolation::bilinear);

  Vec2 velocity(const Vec2& x, double t) const override;
  FlowSample sample(const Vec2& x, double t) const override;
  void velocities(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& out) const override;
  void samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
               Eigen::Matrix4Xd& gradient) const override;
  void tracked_velocities(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& out,
                          LookupHints* hints) const override;
  void tracked_samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                       Eigen::Matrix4Xd& gradient, LookupHints* hints) const override;
  void accelerations(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                     Eigen::Matrix2Xd& acceleration) const override;
  std::string describe() const override { return description_; }

  double period() const override { return period_; }
  double period_start() const override { return start_; }
  /// The mean of the interpolant over the period: the snapshots' mean.
  Vec2 mean_velocity(const Vec2& x) const override { return mean_.velocity(x, 0.0); }
  const GriddedFlowField& steady_field() const override { return steady_; }
  const std::vector<GriddedFlowField>& snapshots() const { return snapshots_; }

  /// The four snapshots and their weights for U and for dU/dt at t.
  struct Weights {
    int index[4];
    double value[4];
    double rate[4];  // 1/s
  };
  Weights weights(double t) const;

 private:
  std::vector<GriddedFlowField> snapshots_;
  double period_, start_;
  GriddedFlowField steady_, mean_;
  std::string description_;
};

}  // namespace fibreflow
