// The rotor's pulse (docs/pulsation.md): a slot-channel flow whose slot
// through-flow, and channel flow, vary in time. In Stokes flow the field is
// linear in its boundary data, so the pulsating field is exactly
//   U(x, t) = (U_c(t) / U_c) F_0(x) + (U_s(t) / U_s) (F_1(x) - F_0(x)),
// F_1 the steady field at the mean channel velocity U_c and mean slot
// velocity U_s, F_0 the field at U_c with the slot closed to through-flow:
// two steady solves on one grid.
#pragma once

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "fibreflow/flow/flow.hpp"
#include "fibreflow/flow/gridded_flow.hpp"
#include "fibreflow/flow/periodic_flow.hpp"
#include "fibreflow/flow/slot_flow.hpp"

namespace fibreflow {

/// How the slot's mean through-flow velocity U_s(t) and the channel's mean
/// velocity U_c(t) vary. All kinds are periodic; `steady` is no pulse.
struct SlotPulse {
  enum class Kind { steady, sinusoid, foil, table };
  Kind kind = Kind::steady;
  /// s: sinusoid and foil; a table's is the span of its times.
  double period = 0.0;
  /// sinusoid: U_s(t) = U_s (1 + amplitude sin(2 pi t / period + phase));
  /// above 1 the slot's flow reverses for part of each period.
  double amplitude = 0.0;
  double phase = 0.0;  // rad (sinusoid; foil: the pulse starts at t = phase period / (2 pi))
  /// foil: each period, a pulse of this duration (s, at most the period):
  /// a suction lobe up to peak_suction U_s, then a backflush lobe down to
  /// base - backflush_fraction (peak - base), both sin^2-shaped halves of
  /// the pulse; the base level between pulses makes the period's mean U_s.
  double pulse_width = 0.0;
  double peak_suction = 0.0;  // the pulse's highest U_s(t) over the mean U_s (> 1)
  double backflush_fraction = 0.0;
  /// table: times (s, increasing; the last row repeats the first one
  /// period on), U_s / U_c and U_c (m/s) at each; periodic cubic Hermite
  /// (Catmull-Rom) between rows, so U and dU/dt are continuous.
  std::vector<double> times, ratios, channel_velocities;

  struct State {
    double channel = 0.0;       // U_c(t) (m/s)
    double channel_rate = 0.0;  // dU_c/dt (m/s^2)
    double slot = 0.0;          // U_s(t) (m/s)
    double slot_rate = 0.0;     // dU_s/dt (m/s^2)
  };
  /// The channel and slot velocities at t, given the steady means.
  State at(double t, double mean_channel, double mean_slot) const;
  /// The period's mean of U_s(t) / mean_slot and of U_c(t) / mean_channel
  /// (1 for the sinusoid and the foil by construction), by 4096-point
  /// midpoint sums.
  double mean_slot_factor(double mean_channel, double mean_slot) const;
  double base_level() const;  // foil: U_s between pulses over the mean U_s
};

std::string to_string(SlotPulse::Kind kind);
/// Throws InputError naming the first value out of its range.
void validate(const SlotPulse& pulse);

/// The pulsating slot-channel flow. Both fields share one grid (and its
/// solid mask) and interpolation.
class PulsedSlotFlow final : public PeriodicFlowField {
 public:
  /// `steady`: the field at the means (U_c, U_s > 0); `no_slot`: at U_c
  /// with no flow through the slot. Throws InputError for unusable means
  /// or an invalid pulse, and when the grids differ.
  PulsedSlotFlow(GriddedFlowField steady, GriddedFlowField no_slot, double mean_channel,
                 double mean_slot, SlotPulse pulse);

  Vec2 velocity(const Vec2& x, double t) const override;
  FlowSample sample(const Vec2& x, double t) const override;
  void velocities(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& out) const override;
  void samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
               Eigen::Matrix4Xd& gradient) const override;
  void tracked_velocities(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& out,
                          LookupHints* hints) const override;
  void tracked_samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                       Eigen::Matrix4Xd& gradient, LookupHints* hints) const override;
  /// DU/Dt = dU/dt + (U . grad) U, dU/dt exact from the pulse's rates and
  /// the convective term, quadratic in the weights, from the nodal
  /// convective terms of the two fields and their cross term, interpolated
  /// as a steady gridded field interpolates its own (continuous; at the
  /// means it is the steady field's to rounding).
  void accelerations(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                     Eigen::Matrix2Xd& acceleration) const override;
  /// dU/dt at x (m/s^2).
  Vec2 time_derivative(const Vec2& x, double t) const;
  std::string describe() const override;

  /// The steady field at the means: the grid, its fluid and the geometry.
  const GriddedFlowField& steady_field() const override { return steady_; }
  const SlotPulse& pulse() const { return pulse_; }
  /// (a, b): U = a F_0 + b (F_1 - F_0), and their rates.
  SlotPulse::State weights(double t) const;
  /// The pulse's period (s): a table's is the span of its times.
  double period() const override;
  /// A table's first time; 0 for the sinusoid and the foil.
  double period_start() const override;
  /// The period's mean of U at x: the weights' means (4096-point midpoint
  /// sums) on the two fields. For the sinusoid and the foil pulse it is the
  /// steady field F_1 (to the sums' accuracy).
  Vec2 mean_velocity(const Vec2& x) const override;

 private:
  GriddedFlowField steady_, no_slot_;
  double mean_channel_, mean_slot_;
  SlotPulse pulse_;
  double mean_a_ = 1.0, mean_b_ = 1.0;  // the period's means of the weights
  Eigen::Matrix2Xd cross_convection_;   // (F_0 . grad) F_1 + (F_1 . grad) F_0 at the nodes
};

/// The pulse's flow at a finite Reynolds number (docs/pulsation.md#unsteady):
/// the time-periodic Navier-Stokes equations (solve_periodic_flow) on the
/// slot flow's grid, with the inflow scaled by U_c(t) / U_c and the slot's
/// outflow by U_s(t) / U_s.
struct UnsteadySlotSettings {
  int steps_per_period = 64;  // BDF2 steps, and snapshots, per period
  /// false: the unsteady Stokes equations, rho dU/dt = -grad p + mu lap U
  /// (the pulse's unsteadiness without convection; the same mean field as
  /// the superposition).
  bool convection = true;
  int max_periods = 40;       // start-up periods at most
  double periodicity = 1e-5;  // consecutive periods agree to this fraction of the largest speed
};

struct UnsteadySlotFlow {
  std::vector<NodalField> snapshots;  // SI, at period_start + k period / N
  double period = 0.0, period_start = 0.0;
  int periods = 0;           // periods run
  double periodicity = 0.0;  // the last period's change
  long newton_steps = 0, factorisations = 0;
};

/// Solves the pulse's periodic flow. Throws InputError for Re = 0 (no
/// unsteadiness without inertia: the superposition is exact) or a bad spec
/// or pulse, SolverFailure when the flow does not repeat within
/// max_periods or Newton's method fails.
UnsteadySlotFlow solve_slot_channel_pulse(const SlotChannelSpec& spec, const SlotPulse& pulse,
                                          const UnsteadySlotSettings& settings);

/// The exit layer of a slot-channel flow at time t (docs/pulsation.md): the
/// height H_EL(t) below which the channel's inflow at the inlet, x = -L_up,
/// carries the fluid the slot takes in at that moment, int_0^H_EL u dy =
/// Q_slot(t) = -int v dx across the slot's entrance (trapezoid sums on 801
/// points; the inlet column by the field's nodes). 0 while the slot flows
/// backward (a backflush takes no channel fluid in). For a steady field it
/// is the steady H_EL. With `column_x`, the column there instead of the
/// inlet's: in steady flow the dividing streamline's height there (a plug
/// inflow's H_EL at the inlet is not yet the height it has once the
/// profile has developed).
double exit_layer_height(const FlowField& flow, const SlotChannelSpec& slot, double t,
                         double column_x = std::numeric_limits<double>::quiet_NaN());

/// H_EL(t) over a pulse's period: its mean, least and largest over `phases`
/// equally spaced times, beside the steady H_EL of the mean flow.
struct ExitLayer {
  double steady = 0.0, mean = 0.0, least = 0.0, largest = 0.0;  // m
};
ExitLayer pulse_exit_layer(const PeriodicFlowField& flow, const SlotChannelSpec& slot,
                           int phases = 256);

/// U at x averaged over a pulsating flow's period, or U(x, t) of any other
/// flow: what a population's feed and flux ratio are measured on.
Vec2 period_mean_velocity(const FlowField& flow, const Vec2& x, double t);
/// A pulsating flow's period (s); 0 for any other flow.
double pulse_period(const FlowField& flow);

/// The gridded field behind `flow` when it has one (a gridded field, or a
/// periodic one's steady field), for its fluid mask and grid; else null.
const GriddedFlowField* gridded_geometry(const FlowField& flow);

}  // namespace fibreflow
