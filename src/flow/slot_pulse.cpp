#include "fibreflow/flow/slot_pulse.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "fibreflow/base/errors.hpp"

namespace fibreflow {

namespace {

constexpr double two_pi = 2.0 * std::numbers::pi;

// The position in the period, in [0, 1), of time t shifted by `offset`.
double fraction_of_period(double t, double period, double offset) {
  const double p = (t - offset) / period;
  return p - std::floor(p);
}

// The foil pulse's shape over the pulse, tau in [0, 1): a suction lobe
// sin^2(2 pi tau) on the first half, a backflush lobe -beta sin^2 on the
// second; its mean over the pulse is (1 - beta) / 4. With its derivative
// in tau.
void foil_shape(double tau, double beta, double& g, double& dg) {
  if (tau < 0.5) {
    const double s = std::sin(two_pi * tau);
    g = s * s;
    dg = two_pi * std::sin(2.0 * two_pi * tau);
  } else {
    const double s = std::sin(two_pi * (tau - 0.5));
    g = -beta * s * s;
    dg = -beta * two_pi * std::sin(2.0 * two_pi * (tau - 0.5));
  }
}

// The foil pulse's lobe height A and base level B (over the mean): peak
// B + A = P and period mean B + A w (1 - beta) / 4 = 1.
void foil_levels(const SlotPulse& p, double& height, double& base) {
  const double w = p.pulse_width / p.period;
  height = (p.peak_suction - 1.0) / (1.0 - 0.25 * w * (1.0 - p.backflush_fraction));
  base = p.peak_suction - height;
}

// Periodic cubic Hermite (Catmull-Rom slopes) through (times, values),
// the last row one period after the first; value and derivative at t.
void periodic_hermite(const std::vector<double>& times, const std::vector<double>& values, double t,
                      double& value, double& rate) {
  const std::size_t n = times.size();
  const double t0 = times.front(), period = times.back() - t0;
  const double local = t0 + period * fraction_of_period(t, period, t0);
  std::size_t k =
      static_cast<std::size_t>(std::upper_bound(times.begin(), times.end(), local) - times.begin());
  k = std::clamp<std::size_t>(k, 1, n - 1) - 1;  // times[k] <= local < times[k + 1]
  // Slopes at rows i and i + 1, the neighbours wrapped one period round.
  auto slope = [&](std::size_t i) {
    const std::size_t last = n - 1;
    const std::size_t at = i == last ? 0 : i;
    const double t_prev = at == 0 ? times[last - 1] - period : times[at - 1];
    const double f_prev = at == 0 ? values[last - 1] : values[at - 1];
    return (values[at + 1] - f_prev) / (times[at + 1] - t_prev);
  };
  const double h = times[k + 1] - times[k], s = (local - times[k]) / h;
  const double m0 = slope(k) * h, m1 = slope(k + 1) * h;
  const double f0 = values[k], f1 = values[k + 1];
  const double s2 = s * s, s3 = s2 * s;
  value = (2 * s3 - 3 * s2 + 1) * f0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * f1 +
          (s3 - s2) * m1;
  rate = ((6 * s2 - 6 * s) * f0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * f1 +
          (3 * s2 - 2 * s) * m1) /
         h;
}

bool same_grid(const NodalField& a, const NodalField& b) {
  return a.x == b.x && a.y == b.y && a.solid.rows() == b.solid.rows() &&
         a.solid.cols() == b.solid.cols() && (a.solid == b.solid).all();
}

// Scratch of the batched lookups, one set per thread (a flow is shared).
struct Scratch {
  Eigen::Matrix2Xd u0, u1;
  Eigen::Matrix4Xd g0, g1;
  Eigen::Matrix2Xd c00, c01, c11;  // the convective terms at the points
};
Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

}  // namespace

std::string to_string(SlotPulse::Kind kind) {
  switch (kind) {
    case SlotPulse::Kind::steady:
      return "steady";
    case SlotPulse::Kind::sinusoid:
      return "sinusoid";
    case SlotPulse::Kind::foil:
      return "foil";
    case SlotPulse::Kind::table:
      return "table";
  }
  return "steady";
}

void validate(const SlotPulse& p) {
  auto fail = [](const std::string& message) { throw InputError("slot pulse: " + message); };
  if (p.kind == SlotPulse::Kind::steady) return;
  if (p.kind != SlotPulse::Kind::table) {
    if (!(p.period >= 1e-6 && p.period <= 100.0))
      fail(fmt::format("period must lie in [1e-6, 100] s, got {:g}", p.period));
    if (!std::isfinite(p.phase)) fail("phase must be finite");
  }
  if (p.kind == SlotPulse::Kind::sinusoid) {
    if (!(p.amplitude >= 0.0 && p.amplitude <= 10.0))
      fail(fmt::format("amplitude must lie in [0, 10] (of the mean slot velocity), got {:g}",
                       p.amplitude));
  } else if (p.kind == SlotPulse::Kind::foil) {
    if (!(p.pulse_width > 0.0 && p.pulse_width <= p.period))
      fail(fmt::format("pulse_width must lie in (0, period = {:g}] s, got {:g}", p.period,
                       p.pulse_width));
    if (!(p.peak_suction > 1.0 && p.peak_suction <= 100.0))
      fail(fmt::format("peak_suction must lie in (1, 100] (of the mean slot velocity), got {:g}",
                       p.peak_suction));
    if (!(p.backflush_fraction >= 0.0 && p.backflush_fraction <= 10.0))
      fail(fmt::format("backflush_fraction must lie in [0, 10], got {:g}", p.backflush_fraction));
  } else if (p.kind == SlotPulse::Kind::table) {
    const std::size_t n = p.times.size();
    if (n < 3) fail(fmt::format("a table needs at least 3 rows (one period), got {}", n));
    if (p.ratios.size() != n || p.channel_velocities.size() != n)
      fail("times, ratios and channel velocities must have one value per row");
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(p.times[i])) fail(fmt::format("row {}: the time is not finite", i + 1));
      if (i > 0 && !(p.times[i] > p.times[i - 1]))
        fail(fmt::format("row {}: times must increase ({:g} after {:g})", i + 1, p.times[i],
                         p.times[i - 1]));
      if (!(std::abs(p.ratios[i]) <= 10.0))
        fail(fmt::format("row {}: U_s / U_c must lie in [-10, 10], got {:g}", i + 1, p.ratios[i]));
      if (!(p.channel_velocities[i] > 0.0 && p.channel_velocities[i] <= 100.0))
        fail(fmt::format("row {}: U_c must lie in (0, 100] m/s, got {:g}", i + 1,
                         p.channel_velocities[i]));
    }
    const double span = p.times.back() - p.times.front();
    if (!(span >= 1e-6 && span <= 100.0))
      fail(fmt::format("the table's period (last time - first) must lie in [1e-6, 100] s, got {:g}",
                       span));
    auto periodic = [](double a, double b) {
      return std::abs(a - b) <= 1e-9 * std::max({1.0, std::abs(a), std::abs(b)});
    };
    if (!periodic(p.ratios.front(), p.ratios.back()) ||
        !periodic(p.channel_velocities.front(), p.channel_velocities.back()))
      fail(
          fmt::format("the last row (t = {:g} s) must repeat the first (t = {:g} s): the table "
                      "is one period of a periodic pulse",
                      p.times.back(), p.times.front()));
  }
}

double SlotPulse::base_level() const {
  double height = 0.0, base = 1.0;
  if (kind == Kind::foil) foil_levels(*this, height, base);
  return base;
}

SlotPulse::State SlotPulse::at(double t, double mean_channel, double mean_slot) const {
  State s{mean_channel, 0.0, mean_slot, 0.0};
  switch (kind) {
    case Kind::steady:
      break;
    case Kind::sinusoid: {
      const double omega = two_pi / period;
      s.slot = mean_slot * (1.0 + amplitude * std::sin(omega * t + phase));
      s.slot_rate = mean_slot * amplitude * omega * std::cos(omega * t + phase);
      break;
    }
    case Kind::foil: {
      double height = 0.0, base = 1.0;
      foil_levels(*this, height, base);
      const double w = pulse_width / period;
      const double p = fraction_of_period(t, period, phase / two_pi * period);
      double factor = base, rate = 0.0;
      if (p < w) {
        double g = 0.0, dg = 0.0;
        foil_shape(p / w, backflush_fraction, g, dg);
        factor += height * g;
        rate = height * dg / pulse_width;
      }
      s.slot = mean_slot * factor;
      s.slot_rate = mean_slot * rate;
      break;
    }
    case Kind::table: {
      double ratio = 0.0, ratio_rate = 0.0;
      periodic_hermite(times, ratios, t, ratio, ratio_rate);
      periodic_hermite(times, channel_velocities, t, s.channel, s.channel_rate);
      s.slot = ratio * s.channel;
      s.slot_rate = ratio_rate * s.channel + ratio * s.channel_rate;
      break;
    }
  }
  return s;
}

double SlotPulse::mean_slot_factor(double mean_channel, double mean_slot) const {
  if (kind == Kind::steady) return 1.0;
  const double span = kind == Kind::table ? times.back() - times.front() : period;
  const double start = kind == Kind::table ? times.front() : 0.0;
  const int n = 4096;
  double sum = 0.0;
  for (int k = 0; k < n; ++k) sum += at(start + span * (k + 0.5) / n, mean_channel, mean_slot).slot;
  return sum / n / mean_slot;
}

PulsedSlotFlow::PulsedSlotFlow(GriddedFlowField steady, GriddedFlowField no_slot,
                               double mean_channel, double mean_slot, SlotPulse pulse)
    : steady_(std::move(steady)),
      no_slot_(std::move(no_slot)),
      mean_channel_(mean_channel),
      mean_slot_(mean_slot),
      pulse_(std::move(pulse)) {
  if (!(mean_channel_ > 0.0) || !(mean_slot_ > 0.0))
    throw InputError(fmt::format(
        "slot pulse: the steady means must be positive (U_c = {:g} m/s, U_s = {:g} m/s): a "
        "pulse needs a mean slot_velocity_ratio > 0",
        mean_channel_, mean_slot_));
  validate(pulse_);
  if (!same_grid(steady_.field(), no_slot_.field()))
    throw InputError("slot pulse: the steady and the closed-slot fields lie on different grids");
  const double start = pulse_.kind == SlotPulse::Kind::table ? pulse_.times.front() : 0.0;
  const int n = 4096;
  double sum_a = 0.0, sum_b = 0.0;
  for (int k = 0; k < n; ++k) {
    const SlotPulse::State w = weights(start + period() * (k + 0.5) / n);
    sum_a += w.channel;
    sum_b += w.slot;
  }
  mean_a_ = sum_a / n;
  mean_b_ = sum_b / n;
  cross_convection_ = no_slot_.cross_convection_nodes(steady_);
}

double PulsedSlotFlow::period() const {
  return pulse_.kind == SlotPulse::Kind::table ? pulse_.times.back() - pulse_.times.front()
                                               : pulse_.period;
}

double PulsedSlotFlow::period_start() const {
  return pulse_.kind == SlotPulse::Kind::table ? pulse_.times.front() : 0.0;
}

Vec2 PulsedSlotFlow::mean_velocity(const Vec2& x) const {
  return (mean_a_ - mean_b_) * no_slot_.velocity(x, 0.0) + mean_b_ * steady_.velocity(x, 0.0);
}

Vec2 period_mean_velocity(const FlowField& flow, const Vec2& x, double t) {
  if (const auto* periodic = dynamic_cast<const PeriodicFlowField*>(&flow))
    return periodic->mean_velocity(x);
  return flow.velocity(x, t);
}

double pulse_period(const FlowField& flow) {
  const auto* periodic = dynamic_cast<const PeriodicFlowField*>(&flow);
  return periodic ? periodic->period() : 0.0;
}

SlotPulse::State PulsedSlotFlow::weights(double t) const {
  const SlotPulse::State s = pulse_.at(t, mean_channel_, mean_slot_);
  return {s.channel / mean_channel_, s.channel_rate / mean_channel_, s.slot / mean_slot_,
          s.slot_rate / mean_slot_};
}

// U = a F_0 + b (F_1 - F_0) = (a - b) F_0 + b F_1.
Vec2 PulsedSlotFlow::velocity(const Vec2& x, double t) const {
  const SlotPulse::State w = weights(t);
  return (w.channel - w.slot) * no_slot_.velocity(x, t) + w.slot * steady_.velocity(x, t);
}

Vec2 PulsedSlotFlow::time_derivative(const Vec2& x, double t) const {
  const SlotPulse::State w = weights(t);
  return (w.channel_rate - w.slot_rate) * no_slot_.velocity(x, t) +
         w.slot_rate * steady_.velocity(x, t);
}

FlowSample PulsedSlotFlow::sample(const Vec2& x, double t) const {
  const SlotPulse::State w = weights(t);
  const FlowSample a = no_slot_.sample(x, t), b = steady_.sample(x, t);
  FlowSample s;
  s.velocity = (w.channel - w.slot) * a.velocity + w.slot * b.velocity;
  s.gradient = (w.channel - w.slot) * a.gradient + w.slot * b.gradient;
  return s;
}

void PulsedSlotFlow::velocities(const Eigen::Matrix2Xd& points, double t,
                                Eigen::Matrix2Xd& out) const {
  tracked_velocities(points, t, out, nullptr);
}

// The two fields share one grid, so one set of hints serves both.
void PulsedSlotFlow::tracked_velocities(const Eigen::Matrix2Xd& points, double t,
                                        Eigen::Matrix2Xd& out, LookupHints* hints) const {
  const SlotPulse::State w = weights(t);
  Scratch& s = scratch();
  no_slot_.tracked_velocities(points, t, s.u0, hints);
  steady_.tracked_velocities(points, t, s.u1, hints);
  out.noalias() = (w.channel - w.slot) * s.u0 + w.slot * s.u1;
}

void PulsedSlotFlow::samples(const Eigen::Matrix2Xd& points, double t, Eigen::Matrix2Xd& velocity,
                             Eigen::Matrix4Xd& gradient) const {
  tracked_samples(points, t, velocity, gradient, nullptr);
}

void PulsedSlotFlow::tracked_samples(const Eigen::Matrix2Xd& points, double t,
                                     Eigen::Matrix2Xd& velocity, Eigen::Matrix4Xd& gradient,
                                     LookupHints* hints) const {
  const SlotPulse::State w = weights(t);
  Scratch& s = scratch();
  no_slot_.tracked_samples(points, t, s.u0, s.g0, hints);
  steady_.tracked_samples(points, t, s.u1, s.g1, hints);
  velocity.noalias() = (w.channel - w.slot) * s.u0 + w.slot * s.u1;
  gradient.noalias() = (w.channel - w.slot) * s.g0 + w.slot * s.g1;
}

void PulsedSlotFlow::accelerations(const Eigen::Matrix2Xd& points, double t,
                                   Eigen::Matrix2Xd& velocity,
                                   Eigen::Matrix2Xd& acceleration) const {
  // U = a F_0 + b F_1 (a = U_c(t)/U_c - U_s(t)/U_s, b = U_s(t)/U_s):
  // (U . grad) U = a^2 (F_0 . grad) F_0 + a b [(F_0 . grad) F_1 +
  // (F_1 . grad) F_0] + b^2 (F_1 . grad) F_1, each term's nodal values
  // interpolated as the steady field interpolates its own.
  const SlotPulse::State w = weights(t);
  const double a = w.channel - w.slot, b = w.slot;
  Scratch& s = scratch();
  no_slot_.velocities(points, t, s.u0);
  steady_.velocities(points, t, s.u1);
  no_slot_.interpolate_node_values(no_slot_.convection_nodes(), points, s.c00);
  no_slot_.interpolate_node_values(cross_convection_, points, s.c01);
  steady_.interpolate_node_values(steady_.convection_nodes(), points, s.c11);
  velocity.noalias() = a * s.u0 + b * s.u1;
  acceleration.noalias() = (w.channel_rate - w.slot_rate) * s.u0 + w.slot_rate * s.u1 +
                           (a * a) * s.c00 + (a * b) * s.c01 + (b * b) * s.c11;
}

double exit_layer_height(const FlowField& flow, const SlotChannelSpec& slot, double t,
                         double column_x) {
  // The slot's intake: -v across its entrance y = 0, between its edges.
  const int m = 801;
  const double half = 0.5 * slot.slot_width;
  double intake = 0.0;
  for (int k = 0; k < m; ++k) {
    const double x = -half + slot.slot_width * k / (m - 1);
    intake -= (k == 0 || k == m - 1 ? 0.5 : 1.0) * flow.velocity(Vec2(x, 0.0), t).y();
  }
  intake *= slot.slot_width / (m - 1);
  if (!(intake > 0.0)) return 0.0;
  // The inflow's cumulative flux up the inlet column, by the field's own
  // nodes where it has them (exact for its piecewise interpolant's nodes).
  const double x_in = std::isnan(column_x) ? -slot.upstream_length : column_x;
  std::vector<double> heights;
  if (const GriddedFlowField* gridded = gridded_geometry(flow)) {
    for (double y : gridded->field().y)
      if (y >= 0.0 && y <= slot.channel_height) heights.push_back(y);
  }
  if (heights.size() < 2) {
    heights.clear();
    for (int k = 0; k <= 400; ++k) heights.push_back(slot.channel_height * k / 400.0);
  }
  double cumulative = 0.0;
  double below = flow.velocity(Vec2(x_in, heights[0]), t).x();
  for (std::size_t j = 1; j < heights.size(); ++j) {
    const double above = flow.velocity(Vec2(x_in, heights[j]), t).x();
    const double dy = heights[j] - heights[j - 1];
    const double cell = 0.5 * (below + above) * dy;
    if (cumulative + cell >= intake && cell > 0.0)
      return heights[j - 1] + dy * (intake - cumulative) / cell;
    cumulative += cell;
    below = above;
  }
  return slot.channel_height;
}

ExitLayer pulse_exit_layer(const PeriodicFlowField& flow, const SlotChannelSpec& slot, int phases) {
  ExitLayer layer;
  layer.steady = exit_layer_height(flow.steady_field(), slot, 0.0);
  const double start = flow.period_start();
  layer.least = HUGE_VAL;
  layer.largest = -HUGE_VAL;
  double sum = 0.0;
  for (int k = 0; k < phases; ++k) {
    const double h = exit_layer_height(flow, slot, start + flow.period() * (k + 0.5) / phases);
    sum += h;
    layer.least = std::min(layer.least, h);
    layer.largest = std::max(layer.largest, h);
  }
  layer.mean = sum / phases;
  return layer;
}

std::string PulsedSlotFlow::describe() const {
  std::string pulse;
  switch (pulse_.kind) {
    case SlotPulse::Kind::steady:
      pulse = "steady";
      break;
    case SlotPulse::Kind::sinusoid:
      pulse =
          fmt::format("sinusoid, period {:g} s, amplitude {:g}", pulse_.period, pulse_.amplitude);
      break;
    case SlotPulse::Kind::foil:
      pulse = fmt::format("foil pulse, period {:g} s, width {:g} s, peak {:g}, backflush {:g}",
                          pulse_.period, pulse_.pulse_width, pulse_.peak_suction,
                          pulse_.backflush_fraction);
      break;
    case SlotPulse::Kind::table:
      pulse = fmt::format("table of {} rows over {:g} s", pulse_.times.size(),
                          pulse_.times.back() - pulse_.times.front());
      break;
  }
  return fmt::format("pulsating slot flow ({}) over {}", pulse, steady_.describe());
}

UnsteadySlotFlow solve_slot_channel_pulse(const SlotChannelSpec& spec, const SlotPulse& pulse,
                                          const UnsteadySlotSettings& settings) {
  if (!(spec.reynolds > 0.0))
    throw InputError(
        "the unsteady pulse needs a Reynolds number above 0 (at Re = 0 the flow follows its "
        "boundary data at once: the Stokes superposition)");
  validate(pulse);
  if (pulse.kind == SlotPulse::Kind::steady)
    throw InputError("the unsteady slot flow needs a pulse (kind steady given)");
  SlotChannelProblem slot = slot_channel_problem(spec);
  slot.problem.stokes = !settings.convection;
  slot.problem.viscosity = 1.0 / spec.reynolds;
  const double H = spec.channel_height, U = spec.mean_velocity;
  const double mean_slot = spec.slot_velocity_ratio * U;
  UnsteadySlotFlow out;
  out.period = pulse.kind == SlotPulse::Kind::table ? pulse.times.back() - pulse.times.front()
                                                    : pulse.period;
  out.period_start = pulse.kind == SlotPulse::Kind::table ? pulse.times.front() : 0.0;
  // The solver's time is in units of H / U_c from the period's start.
  auto data_at = [&slot, &pulse, &out, H, U, mean_slot](double time) {
    const SlotPulse::State state = pulse.at(out.period_start + time * H / U, U, mean_slot);
    return [&slot, channel = state.channel / U, through = state.slot / U](
               const Eigen::Vector2d& point, const Eigen::Vector2d& normal) {
      return slot.data(point, normal, channel, through);
    };
  };
  PeriodicFlowSettings periodic;
  periodic.period = out.period * U / H;
  periodic.steps_per_period = settings.steps_per_period;
  periodic.max_periods = settings.max_periods;
  periodic.periodicity = settings.periodicity;
  periodic.start = slot.settings;
  const TimeBoundaryFunction boundary = [&data_at](const Eigen::Vector2d& point,
                                                   const Eigen::Vector2d& normal, double time) {
    return data_at(time)(point, normal);
  };
  PeriodicFlowSolution solution;
  try {
    solution = solve_periodic_flow(slot.problem, boundary, periodic);
  } catch (const SolverFailure& failure) {
    throw SolverFailure(
        fmt::format("the pulse's slot flow at Re = {:g}: {}", spec.reynolds, failure.what()));
  }
  if (!solution.periodic)
    throw SolverFailure(fmt::format(
        "the pulse's slot flow at Re = {:g} does not repeat within {} periods (consecutive "
        "periods differ by {:.3g} of the largest speed, asked {:g}); raise [flow.pulse] "
        "max_periods or periodicity",
        spec.reynolds, solution.periods, solution.periodicity, settings.periodicity));
  out.periods = solution.periods;
  out.periodicity = solution.periodicity;
  out.newton_steps = solution.newton_steps;
  out.factorisations = solution.factorisations;
  const int n = settings.steps_per_period;
  out.snapshots.reserve(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    const double time = periodic.period * k / n;
    const auto data = data_at(time);
    out.snapshots.push_back(slot_nodal_field(spec, slot.problem,
                                             solution.snapshots[static_cast<std::size_t>(k)],
                                             BoundaryFunction(data)));
  }
  return out;
}

const GriddedFlowField* gridded_geometry(const FlowField& flow) {
  if (const auto* gridded = dynamic_cast<const GriddedFlowField*>(&flow)) return gridded;
  if (const auto* periodic = dynamic_cast<const PeriodicFlowField*>(&flow))
    return &periodic->steady_field();
  return nullptr;
}

}  // namespace fibreflow
