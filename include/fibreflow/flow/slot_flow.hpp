// The screen-slot flow (docs/model.md 8): a channel of height H over a slot of
// width W and depth D in its lower wall, computed by the steady flow solver
// (docs/flow-solver.md).
//
// Coordinates: x along the channel with the slot centreline at x = 0, y up
// from the slotted (lower) wall; the channel is 0 < y < H from x = -L_up to
// x = L_down, the slot |x| < W/2, -D < y < 0. Fluid enters at x = -L_up
// (plug or fully developed profile of mean U_c), leaves through the slot's
// bottom with mean velocity U_s = ratio U_c (a developed profile across the
// slot), and through the channel's end traction-free.
#pragma once

#include <functional>
#include <string>

#include "fibreflow/flow/gridded_flow.hpp"
#include "fibreflow/flow/stokes_ns_solver.hpp"
#include "fibreflow/geometry/walls.hpp"

namespace fibreflow {

struct SlotChannelSpec {
  double channel_height = 2.0e-3;      // H (m)
  double slot_width = 0.5e-3;          // W (m)
  double slot_depth = 1.0e-3;          // D (m)
  double upstream_length = 15.0e-3;    // L_up, inlet to slot centreline (m)
  double downstream_length = 10.0e-3;  // L_down, slot centreline to outlet (m)
  double mean_velocity = 1.0;          // U_c, mean inflow velocity (m/s)
  double slot_velocity_ratio = 0.67;   // U_s / U_c
  double reynolds = 0.0;               // rho U_c H / mu of the flow; 0: Stokes flow
  std::string inflow = "developed";    // "developed" (parabolic) or "plug"
  double fine_spacing = 0.0125e-3;     // grid spacing at the slot (m): 40 cells across W
  double coarse_spacing = 0.1e-3;      // largest grid spacing (m)
  double grading = 1.25;               // spacing growth: h = fine + (grading - 1) distance
  /// Reynolds continuation: solve at Re/N, 2 Re/N, ..., Re, each from the
  /// last; 0: automatic (from Re = 50 up by factors of 2.5). Not part of the
  /// signature: every path converges to the same steady flow.
  int reynolds_steps = 0;
  /// The accept chamber: the slot continued this far below its outlet
  /// (y = -D) with the outlet's developed flow, so that a fibre of any
  /// length fits wholly inside the slot and is never frozen at the grid's
  /// edge (docs/passage.md#the-domain). Not part of the signature: the
  /// solved field is the same; the chamber is added after it is solved or
  /// read. Set by the case reader (the fibre's length plus the slot width,
  /// or the population's longest fibre's).
  double chamber_depth = 0.0;
  bool chamber_depth_given = false;  // set in the case, not derived from the fibre

  /// One line naming every parameter, used to recognise a cached field.
  std::string signature() const;
};

/// Throws InputError for a non-physical geometry or flow, or a grid of more
/// than max_cells cells.
void validate(const SlotChannelSpec& spec);
inline constexpr double max_cells = 2.5e5;
/// The number of grid cells the spec's spacings make (within a few %).
double estimated_cells(const SlotChannelSpec& spec);

struct SlotChannelFlow {
  SlotChannelSpec spec;
  FlowSolution solution;           // in units of H and U_c
  NodalField field;                // SI, at the grid's nodes
  double inflow_flux = 0.0;        // m^2/s per unit depth
  double slot_flux = 0.0;          // through the slot entrance y = 0, downward positive
  double outflow_flux = 0.0;       // through the channel's end
  double exit_layer_height = 0.0;  // H_EL (m), see exit_layer_height()
};

/// The slot flow's problem for the solver, in units of H and U_c: grid,
/// fluid cells, the steady boundary data (problem.boundary) and the
/// solver's continuation; `data` gives the boundary data for a channel
/// inflow of `channel` U_c and a slot through-flow of `slot` U_c (the
/// steady data: channel 1, slot slot_velocity_ratio). Throws InputError
/// for a bad spec.
struct SlotChannelProblem {
  FlowProblem problem;
  SolverSettings settings;
  std::function<BoundaryCondition(const Eigen::Vector2d& point, const Eigen::Vector2d& normal,
                                  double channel, double slot)>
      data;
};
SlotChannelProblem slot_channel_problem(const SlotChannelSpec& spec);

/// The solver's solution `s` of the slot problem as a nodal field (SI, at
/// the cell corners; the inlet's and slot bottom's nodes from `boundary`,
/// the data s was solved with).
NodalField slot_nodal_field(const SlotChannelSpec& spec, const FlowProblem& problem,
                            const FlowSolution& s, const BoundaryFunction& boundary);

/// Solves the slot flow. Throws InputError for a bad spec, SolverFailure
/// (exit status 3) when the solver fails.
SlotChannelFlow solve_slot_channel(const SlotChannelSpec& spec);

/// H_EL: the height below which the inflow carries the slot's flux, i.e.
/// where the dividing streamline starts: int_0^H_EL u(x_in, y) dy = Q_slot.
double exit_layer_height(const SlotChannelFlow& flow);

/// True for an empty file or a fibreflow flow cache (its VTK title starts
/// "fibreflow slot-channel "): the only files a cache may replace.
bool is_replaceable_flow_cache(const std::filesystem::path& path);

/// The slot flow from `cache` if it holds a field of the same spec
/// (signature in its title), else solved and written there. `cache` empty:
/// solve without caching.
GriddedFlowField cached_slot_channel_field(const SlotChannelSpec& spec,
                                           const std::filesystem::path& cache,
                                           bool* reused = nullptr);

/// The channel-and-slot outline of docs/model.md 8 (coordinates above), the
/// slot's walls continued through the accept chamber to y = -(D +
/// chamber_depth), the domain's bottom (the accepted fibres' outlet).
Walls slot_channel_walls(const SlotChannelSpec& spec);

/// The solved field with the accept chamber below the slot's outlet: rows
/// down to y = -(D + chamber_depth) that repeat the outlet row (the slot's
/// developed flow, which does not change along a straight slot), solid
/// beside the slot. Bilinear interpolation across the outlet row is then
/// the same field continued.
NodalField with_accept_chamber(const NodalField& field, const SlotChannelSpec& spec);

/// The slot-channel flow a case sees: the cached (or solved) field with
/// its accept chamber.
GriddedFlowField slot_channel_field(const SlotChannelSpec& spec, const std::filesystem::path& cache,
                                    GridInterpolation interpolation = GridInterpolation::bilinear);

}  // namespace fibreflow
