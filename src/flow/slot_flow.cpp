#include "fibreflow/flow/slot_flow.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/files.hpp"

namespace fibreflow {

std::string SlotChannelSpec::signature() const {
  return fmt::format(
      "fibreflow slot-channel v1 H={} W={} D={} Lup={} Ldown={} Uc={} ratio={} Re={} inflow={} "
      "fine={} coarse={} grading={}",
      channel_height, slot_width, slot_depth, upstream_length, downstream_length, mean_velocity,
      slot_velocity_ratio, reynolds, inflow, fine_spacing, coarse_spacing, grading);
}

double estimated_cells(const SlotChannelSpec& s) {
  // Cells on a length L refined at one end: int_0^L dx / h(x) with
  // h = min(coarse, fine + (grading - 1) x), as graded_edges marches it.
  auto graded = [&s](double length) {
    const double g = s.grading - 1.0;
    if (g <= 0.0) return length / s.fine_spacing;
    const double ramp = std::min(length, (s.coarse_spacing - s.fine_spacing) / g);
    return std::log1p(g * ramp / s.fine_spacing) / g + (length - ramp) / s.coarse_spacing;
  };
  const double nx = graded(s.upstream_length - 0.5 * s.slot_width) + s.slot_width / s.fine_spacing +
                    graded(s.downstream_length - 0.5 * s.slot_width);
  const double ny = graded(s.slot_depth) + 2.0 * graded(0.5 * s.channel_height);
  return (nx + 1.0) * (ny + 1.0);
}

void validate(const SlotChannelSpec& s) {
  auto positive = [](double value, const char* name) {
    if (!(value > 0.0) || !std::isfinite(value))
      throw InputError(fmt::format("slot channel: {} must be positive, got {:g}", name, value));
  };
  positive(s.channel_height, "channel_height");
  positive(s.slot_width, "slot_width");
  positive(s.slot_depth, "slot_depth");
  positive(s.upstream_length, "upstream_length");
  positive(s.downstream_length, "downstream_length");
  positive(s.mean_velocity, "mean_velocity");
  positive(s.fine_spacing, "fine_spacing");
  positive(s.coarse_spacing, "coarse_spacing");
  if (!(s.slot_velocity_ratio >= 0.0))
    throw InputError(fmt::format("slot channel: slot_velocity_ratio must be >= 0, got {:g}",
                                 s.slot_velocity_ratio));
  // The slot cannot take more than the channel brings (the rest would have
  // to come in through the outlet), nor at a speed the liquid could not
  // keep incompressible.
  if (!(s.slot_velocity_ratio * s.slot_width < s.channel_height))
    throw InputError(fmt::format(
        "slot channel: slot_velocity_ratio {:g} makes the slot take {:g} times the channel's "
        "flux: it must take less than all of it (ratio below H / W = {:g})",
        s.slot_velocity_ratio, s.slot_velocity_ratio * s.slot_width / s.channel_height,
        s.channel_height / s.slot_width));
  if (!(s.slot_velocity_ratio * s.mean_velocity <= 1e3))
    throw InputError(
        fmt::format("slot channel: the slot's mean velocity {:g} m/s: at most 1000 m/s",
                    s.slot_velocity_ratio * s.mean_velocity));
  if (!(s.reynolds >= 0.0))
    throw InputError(
        fmt::format("slot channel: reynolds must be >= 0 (0: Stokes flow), got {:g}", s.reynolds));
  // The solver finds the steady laminar flow; a plane channel has none to
  // find far beyond transition (rho U_c H / mu of a few thousand).
  if (!(s.reynolds <= 1e4))
    throw InputError(fmt::format(
        "slot channel: reynolds {:g}: at most 10^4 (the flow is computed steady and laminar; "
        "a plane channel is turbulent beyond a few thousand)",
        s.reynolds));
  if (s.upstream_length <= 0.5 * s.slot_width || s.downstream_length <= 0.5 * s.slot_width)
    throw InputError("slot channel: upstream and downstream lengths must reach beyond the slot");
  if (s.coarse_spacing < s.fine_spacing)
    throw InputError("slot channel: coarse_spacing must be >= fine_spacing");
  if (s.fine_spacing > 0.25 * s.slot_width)
    throw InputError(
        fmt::format("slot channel: fine_spacing {:g} m leaves fewer than 4 cells across the slot",
                    s.fine_spacing));
  if (!(s.grading >= 1.0 && s.grading <= 2.0))
    throw InputError("slot channel: grading must lie in [1, 2]");
  if (s.reynolds_steps < 0 || s.reynolds_steps > 1000)
    throw InputError(
        fmt::format("slot channel: reynolds_steps must lie in [0, 1000] (0: automatic), got {}",
                    s.reynolds_steps));
  // The direct solver's memory grows faster than the number of cells: a
  // grid far beyond any useful resolution is refused before it is built.
  if (const double cells = estimated_cells(s); !(cells <= max_cells))
    throw InputError(fmt::format(
        "slot channel: fine_spacing {:g} m and coarse_spacing {:g} m would make about {:.3g} "
        "grid cells (at most {:g}); use larger spacings",
        s.fine_spacing, s.coarse_spacing, cells, max_cells));
  if (s.inflow != "developed" && s.inflow != "plug")
    throw InputError(fmt::format(
        "slot channel: inflow must be \"developed\" or \"plug\", got \"{}\"", s.inflow));
  // A slot flux larger than the inflow would pull fluid in at the outlet.
  if (s.slot_velocity_ratio * s.slot_width >= s.channel_height)
    throw InputError("slot channel: the slot would take all the channel's flow (U_s W >= U_c H)");
}

namespace {

std::vector<double> join(std::vector<double> a, const std::vector<double>& b) {
  a.insert(a.end(), b.begin() + 1, b.end());
  return a;
}

}  // namespace

SlotChannelProblem slot_channel_problem(const SlotChannelSpec& spec) {
  validate(spec);
  // Work in units of H and U_c.
  const double H = spec.channel_height;
  const double W = spec.slot_width / H, D = spec.slot_depth / H;
  const double Lu = spec.upstream_length / H, Ld = spec.downstream_length / H;
  const double fine = spec.fine_spacing / H, coarse = spec.coarse_spacing / H;
  const double g = spec.grading;
  FlowProblem problem;
  problem.grid.x = join(join(graded_edges(-Lu, -0.5 * W, fine, coarse, g, false, true),
                             graded_edges(-0.5 * W, 0.5 * W, fine, fine, 1.0, false, false)),
                        graded_edges(0.5 * W, Ld, fine, coarse, g, true, false));
  problem.grid.y = join(graded_edges(-D, 0.0, fine, coarse, g, false, true),
                        graded_edges(0.0, 1.0, fine, coarse, g, true, false));
  const int nx = problem.grid.nx(), ny = problem.grid.ny();
  problem.fluid.assign(nx * ny, 0);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double xc = problem.grid.x_centre(i), yc = problem.grid.y_centre(j);
      const bool channel = yc > 0.0 && yc < 1.0;
      const bool slot = std::abs(xc) < 0.5 * W && yc < 0.0;
      problem.fluid[i + nx * j] = channel || slot;
    }
  const bool developed = spec.inflow == "developed";
  const double tolerance = 1e-9;
  auto inflow_profile = [developed](double y) { return developed ? 6.0 * y * (1.0 - y) : 1.0; };
  auto slot_profile = [W](double x) {
    const double r = 2.0 * x / W;
    return 1.5 * (1.0 - r * r);
  };
  // Scale both profiles so the discrete fluxes (face values times face
  // widths) are exactly U_c H and U_s W: the split is then exact.
  double inflow_sum = 0.0, slot_sum = 0.0;
  for (int j = 0; j < ny; ++j)
    if (problem.grid.y_centre(j) > 0.0)
      inflow_sum +=
          inflow_profile(problem.grid.y_centre(j)) * (problem.grid.y[j + 1] - problem.grid.y[j]);
  for (int i = 0; i < nx; ++i)
    if (std::abs(problem.grid.x_centre(i)) < 0.5 * W)
      slot_sum +=
          slot_profile(problem.grid.x_centre(i)) * (problem.grid.x[i + 1] - problem.grid.x[i]);
  const double inflow_scale = 1.0 / inflow_sum;
  const double slot_scale = W / slot_sum;
  SlotChannelProblem result;
  result.data = [=](const Eigen::Vector2d& p, const Eigen::Vector2d& normal, double channel,
                    double slot) {
    BoundaryCondition bc;
    if (p.x() < -Lu + tolerance && normal.x() < -0.5) {
      bc.kind = BoundaryKind::velocity;
      bc.velocity = {channel * inflow_scale * inflow_profile(p.y()), 0.0};
    } else if (p.x() > Ld - tolerance && normal.x() > 0.5) {
      bc.kind = BoundaryKind::outflow;
    } else if (p.y() < -D + tolerance && normal.y() < -0.5) {
      bc.kind = BoundaryKind::velocity;
      bc.velocity = {0.0, -slot * slot_scale * slot_profile(p.x())};
    }
    return bc;
  };
  const double ratio = spec.slot_velocity_ratio;
  problem.boundary = [data = result.data, ratio](const Eigen::Vector2d& p,
                                                 const Eigen::Vector2d& normal) {
    return data(p, normal, 1.0, ratio);
  };
  problem.density = 1.0;
  problem.stokes = spec.reynolds == 0.0;
  problem.viscosity = problem.stokes ? 1.0 : 1.0 / spec.reynolds;
  SolverSettings& settings = result.settings;
  if (spec.reynolds_steps > 0) {
    // Re/N, 2 Re/N, ..., Re: each stage's Newton starts from the last.
    settings.viscosity_factors.clear();
    for (int k = 1; k <= spec.reynolds_steps; ++k)
      settings.viscosity_factors.push_back(static_cast<double>(spec.reynolds_steps) / k);
  } else if (spec.reynolds > 50.0) {
    settings.viscosity_factors.clear();
    for (double factor = spec.reynolds / 50.0; factor > 1.0; factor /= 2.5)
      settings.viscosity_factors.push_back(factor);
    settings.viscosity_factors.push_back(1.0);
  }

  result.problem = std::move(problem);
  return result;
}

SlotChannelFlow solve_slot_channel(const SlotChannelSpec& spec) {
  const SlotChannelProblem slot_problem = slot_channel_problem(spec);
  const FlowProblem& problem = slot_problem.problem;
  SlotChannelFlow flow;
  flow.spec = spec;
  try {
    flow.solution = solve_steady_flow(problem, slot_problem.settings);
  } catch (const SolverFailure& failure) {
    throw SolverFailure(fmt::format(
        "slot channel flow at Re = {:g}: {}; set [flow] reynolds_steps (now {}) to reach Re in "
        "more, smaller continuation steps, or lower reynolds",
        spec.reynolds, failure.what(),
        spec.reynolds_steps > 0 ? std::to_string(spec.reynolds_steps) : "automatic"));
  }
  const FlowSolution& s = flow.solution;
  const int nx = problem.grid.nx(), ny = problem.grid.ny();
  const double H = spec.channel_height, W = spec.slot_width / H;

  // Fluxes (SI per unit depth).
  int slot_row = 0;
  while (problem.grid.y[slot_row] < -1e-12) ++slot_row;  // the edge y = 0
  int slot_lo = 0, slot_hi = 0;
  for (int i = 0; i < nx; ++i) {
    if (std::abs(problem.grid.x_centre(i)) < 0.5 * W) {
      if (slot_hi == 0) slot_lo = i;
      slot_hi = i + 1;
    }
  }
  const double flux_scale = spec.mean_velocity * H;
  int channel_lo = slot_row;
  flow.inflow_flux = flux_through_x_face(s, 0, channel_lo, ny) * flux_scale;
  flow.outflow_flux = flux_through_x_face(s, nx, channel_lo, ny) * flux_scale;
  flow.slot_flux = -flux_through_y_face(s, slot_row, slot_lo, slot_hi) * flux_scale;

  flow.field = slot_nodal_field(spec, problem, s, problem.boundary);
  flow.exit_layer_height = exit_layer_height(flow);
  return flow;
}

NodalField slot_nodal_field(const SlotChannelSpec& spec, const FlowProblem& problem,
                            const FlowSolution& s, const BoundaryFunction& boundary) {
  // Nodal field: nodes at the cell corners.
  const int nx = problem.grid.nx(), ny = problem.grid.ny();
  const double H = spec.channel_height;
  NodalField f;
  f.x.resize(nx + 1);
  f.y.resize(ny + 1);
  for (int i = 0; i <= nx; ++i) f.x[i] = problem.grid.x[i] * H;
  for (int j = 0; j <= ny; ++j) f.y[j] = problem.grid.y[j] * H;
  f.u = Eigen::ArrayXXd::Zero(nx + 1, ny + 1);
  f.v = Eigen::ArrayXXd::Zero(nx + 1, ny + 1);
  f.solid = Eigen::Array<char, Eigen::Dynamic, Eigen::Dynamic>::Zero(nx + 1, ny + 1);
  auto fluid = [&](int i, int j) {
    return i >= 0 && j >= 0 && i < nx && j < ny && problem.fluid[i + nx * j];
  };
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const int count = fluid(i - 1, j - 1) + fluid(i, j - 1) + fluid(i - 1, j) + fluid(i, j);
      if (count == 0) {
        f.solid(i, j) = 1;
        continue;
      }
      const Eigen::Vector2d node(problem.grid.x[i], problem.grid.y[j]);
      const bool on_inlet = i == 0, on_outlet = i == nx, on_slot_bottom = j == 0;
      const bool touches_wall = [&] {
        // A node is on a wall when a neighbouring cell is solid (or off the
        // grid) other than across the inlet, outlet or slot bottom.
        for (int dj = -1; dj <= 0; ++dj)
          for (int di = -1; di <= 0; ++di) {
            const int ci = i + di, cj = j + dj;
            if (fluid(ci, cj)) continue;
            const bool across_open =
                (ci < 0 && on_inlet) || (ci >= nx && on_outlet) || (cj < 0 && on_slot_bottom);
            if (!across_open) return true;
          }
        return false;
      }();
      if (touches_wall) continue;  // no slip: zero velocity
      if (on_inlet || on_slot_bottom) {
        const Eigen::Vector2d outward = on_inlet ? Eigen::Vector2d(-1, 0) : Eigen::Vector2d(0, -1);
        const BoundaryCondition bc = boundary(node, outward);
        f.u(i, j) = bc.velocity.x() * spec.mean_velocity;
        f.v(i, j) = bc.velocity.y() * spec.mean_velocity;
        continue;
      }
      // u between the faces below and above the node; v between left and right.
      const double yb = problem.grid.y_centre(j - 1), ya = problem.grid.y_centre(j);
      const double wy = (node.y() - yb) / (ya - yb);
      const double u_node = (1 - wy) * s.u(i, j - 1) + wy * s.u(i, j);
      double v_node;
      if (on_outlet) {
        v_node = s.v(nx - 1, j);  // zero gradient at the outlet
      } else {
        const double xl = problem.grid.x_centre(i - 1), xr = problem.grid.x_centre(i);
        const double wx = (node.x() - xl) / (xr - xl);
        v_node = (1 - wx) * s.v(i - 1, j) + wx * s.v(i, j);
      }
      f.u(i, j) = u_node * spec.mean_velocity;
      f.v(i, j) = v_node * spec.mean_velocity;
    }
  return f;
}

double exit_layer_height(const SlotChannelFlow& flow) {
  // Cumulative flux up the inlet column, linear within each cell.
  const FlowSolution& s = flow.solution;
  const double H = flow.spec.channel_height;
  const double target = flow.slot_flux / (flow.spec.mean_velocity * H);
  double cumulative = 0.0;
  for (int j = 0; j < s.grid.ny(); ++j) {
    if (s.grid.y[j] < -1e-12) continue;
    const double dy = s.grid.y[j + 1] - s.grid.y[j];
    const double cell = s.u(0, j) * dy;
    if (cumulative + cell >= target && cell > 0.0)
      return (s.grid.y[j] + dy * (target - cumulative) / cell) * H;
    cumulative += cell;
  }
  return H;
}

namespace {

constexpr const char* cache_signature_prefix = "fibreflow slot-channel ";

/// The second line (the VTK title) of a file, or "" if it has none.
std::string vtk_title(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string first, title;
  std::getline(in, first);
  std::getline(in, title);
  return title;
}

// FNV-1a over the bits of the field's coordinates, velocities and mask:
// the cache's title carries it, so that a field edited or damaged after it
// was written (its title left as it was) is solved again, not trusted.
std::uint64_t field_checksum(const NodalField& field) {
  std::uint64_t hash = 14695981039346656037ull;
  auto add = [&hash](const void* data, std::size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t k = 0; k < bytes; ++k) hash = (hash ^ p[k]) * 1099511628211ull;
  };
  add(field.x.data(), field.x.size() * sizeof(double));
  add(field.y.data(), field.y.size() * sizeof(double));
  add(field.u.data(), static_cast<std::size_t>(field.u.size()) * sizeof(double));
  add(field.v.data(), static_cast<std::size_t>(field.v.size()) * sizeof(double));
  add(field.solid.data(), static_cast<std::size_t>(field.solid.size()));
  return hash;
}

std::string cache_title(const std::string& signature, const NodalField& field) {
  return fmt::format("{} sum={:016x}", signature, field_checksum(field));
}

}  // namespace

bool is_replaceable_flow_cache(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::file_size(path, ec) == 0 && !ec) return true;
  return vtk_title(path).rfind(cache_signature_prefix, 0) == 0;
}

GriddedFlowField cached_slot_channel_field(const SlotChannelSpec& spec,
                                           const std::filesystem::path& cache, bool* reused) {
  namespace fs = std::filesystem;
  const std::string signature = spec.signature();
  if (reused) *reused = false;
  std::error_code ec;
  if (!cache.empty() && fs::is_directory(cache, ec))
    throw InputError(
        fmt::format("{}: [flow] cache_file names a folder; give a file name", cache.string()));
  if (!cache.empty() && fs::exists(cache, ec)) {
    // Only a fibreflow flow cache may be replaced: a user's own field or
    // case file of the same name is refused and left as it is.
    const std::string title = vtk_title(cache);
    const bool ours = title.rfind(cache_signature_prefix, 0) == 0;
    if (!ours && fs::file_size(cache, ec) > 0)
      throw InputError(fmt::format(
          "{}: [flow] cache_file names a file that is not a fibreflow flow cache (its title "
          "line does not start with \"{}\"); refusing to replace it: name another file",
          cache.string(), cache_signature_prefix));
    // The signature and a checksum; a cache written without one (an
    // earlier version) is solved again and rewritten.
    if (title.rfind(signature + " sum=", 0) == 0) {
      try {
        NodalField nodes = read_vtk_legacy(cache);
        if (cache_title(signature, nodes) != title)
          throw InputError(fmt::format(
              "{}: its values do not match the checksum of its title line (edited or damaged "
              "after it was written)",
              cache.string()));
        GriddedFlowField field(std::move(nodes),
                               "slot channel flow (cached " + cache.string() + ")");
        if (reused) *reused = true;
        return field;
      } catch (const InputError& error) {
        warn(
            fmt::format("the flow cache is unreadable ({}); solving the flow again and "
                        "rewriting it",
                        error.what()));
      }
    }
  }
  const SlotChannelFlow flow = solve_slot_channel(spec);
  if (!cache.empty()) {
    // A uniquely named temporary beside the target and a rename: a reader
    // never sees half a field, concurrent first runs never share a file.
    try {
      replace_file_atomically(cache, [&](const fs::path& temporary) {
        write_vtk_rectilinear(temporary, flow.field, cache_title(signature, flow.field));
      });
    } catch (const OutputError& error) {
      warn(
          fmt::format("cannot write the flow cache ({}); the flow was solved and is used, but "
                      "the next run will solve it again",
                      error.what()));
    }
  }
  return GriddedFlowField(flow.field, fmt::format("slot channel flow, Re = {:g}, U_s/U_c = {:g}",
                                                  spec.reynolds, spec.slot_velocity_ratio));
}

NodalField with_accept_chamber(const NodalField& field, const SlotChannelSpec& spec) {
  if (!(spec.chamber_depth > 0.0)) return field;
  const double outlet = field.y.front();
  // The flow in the chamber does not vary with y: a row every half slot
  // width is plenty (and keeps the cell search short).
  const int rows =
      std::clamp(static_cast<int>(std::ceil(spec.chamber_depth / (0.5 * spec.slot_width))), 1, 200);
  const Eigen::Index nx = static_cast<Eigen::Index>(field.x.size());
  const Eigen::Index ny = static_cast<Eigen::Index>(field.y.size());
  NodalField out;
  out.x = field.x;
  out.y.reserve(field.y.size() + rows);
  for (int k = rows; k >= 1; --k) out.y.push_back(outlet - spec.chamber_depth * k / rows);
  out.y.insert(out.y.end(), field.y.begin(), field.y.end());
  out.u.resize(nx, ny + rows);
  out.v.resize(nx, ny + rows);
  out.solid.resize(nx, ny + rows);
  for (int k = 0; k < rows; ++k) {
    out.u.col(k) = field.u.col(0);
    out.v.col(k) = field.v.col(0);
    out.solid.col(k) = field.solid.col(0);
  }
  out.u.rightCols(ny) = field.u;
  out.v.rightCols(ny) = field.v;
  out.solid.rightCols(ny) = field.solid;
  return out;
}

GriddedFlowField slot_channel_field(const SlotChannelSpec& spec, const std::filesystem::path& cache,
                                    GridInterpolation interpolation) {
  const GriddedFlowField solved = cached_slot_channel_field(spec, cache);
  if (!(spec.chamber_depth > 0.0) && interpolation == GridInterpolation::bilinear) return solved;
  return GriddedFlowField(with_accept_chamber(solved.field(), spec), solved.describe(),
                          interpolation);
}

Walls slot_channel_walls(const SlotChannelSpec& s) {
  using V = Eigen::Vector2d;
  const double H = s.channel_height, w = 0.5 * s.slot_width, D = s.slot_depth + s.chamber_depth;
  const double up = -s.upstream_length, down = s.downstream_length;
  Walls walls;
  walls.segments = {
      {V(up, 0.0), V(-w, 0.0), WallRole::channel_upstream},
      {V(-w, 0.0), V(-w, -D), WallRole::slot_upstream},
      {V(w, -D), V(w, 0.0), WallRole::slot_downstream},
      {V(w, 0.0), V(down, 0.0), WallRole::channel_downstream},
      {V(down, H), V(up, H), WallRole::channel_upper},
  };
  walls.has_corner = true;
  walls.corner = V(w, 0.0);
  walls.outlet_x = down;
  walls.inlet_x = up;
  walls.bottom_y = -D;  // the accept chamber's outlet
  // The channel's top is a wall (which the first-contact rule lets a fibre
  // graze): not an edge a fibre leaves through.
  return walls;
}

}  // namespace fibreflow
