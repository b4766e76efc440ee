// A velocity field sampled at the nodes of a rectilinear grid, with a mask
// of solid nodes (docs/flows.md#gridded-fields). Computed flows (the slot
// flow) and imported ones (CSV, VTK legacy) both become a GriddedFlowField.
//
// Velocity is interpolated bilinearly in the cell that holds the point, so
// it is continuous everywhere; the gradient is the interpolant's own
// derivative in that cell (it jumps across cell edges), so the Jacobian of
// the fibre's equations of motion is exact for the field it moves in.
// Solid nodes carry zero velocity (walls at rest); points outside the grid
// see zero velocity and `contains` is false there. The fluid's acceleration
// (U . grad) U, wanted by fibres with inertia, is formed at the nodes by
// second-order differences and interpolated like the velocity, so it is
// continuous (the interpolant's own would jump across cell edges, and the
// integrator would pay for every jump).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "fibreflow/flow/flow.hpp"
#include "fibreflow/geometry/walls.hpp"

namespace fibreflow {

struct NodalField {
  std::vector<double> x;  // node coordinates, strictly increasing (m)
  std::vector<double> y;
  Eigen::ArrayXXd u;  // x.size() x y.size() (m/s)
  Eigen::ArrayXXd v;
  Eigen::Array<char, Eigen::Dynamic, Eigen::Dynamic> solid;  // nonzero: solid node
};

/// How the nodal velocities are interpolated inside a cell.
enum class GridInterpolation {
  bilinear,  // continuous; its gradient jumps across cell edges
  bicubic,   // bicubic Hermite from nodal slopes: velocity and gradient continuous (C1)
};

class GriddedFlowField final : public FlowField {
 public:
  /// Throws InputError naming what is wrong: sizes, ordering, NaN, no fluid.
  /// `bicubic`: Hermite interpolation from nodal slopes made by three-point
  /// differences on the uneven grid (second order, exact for quadratics),
  /// one-sided toward the fluid at a solid node next to it; the gradient is
  /// then continuous across cell edges.
  explicit GriddedFlowField(NodalField field, std::string description = "gridded flow",
                            GridInterpolation interpolation = GridInterpolation::bilinear);
  GridInterpolation interpolation() const { return interpolation_; }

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

  /// (U . grad) U at the nodes (three-point differences; 0 at solid
  /// nodes): what accelerations() interpolates.
  const Eigen::Matrix2Xd& convection_nodes() const { return acceleration_nodes_; }
  /// (A . grad) B + (B . grad) A at the nodes, A this field and B `other`
  /// on the same grid: the cross term of a superposition's (U . grad) U.
  /// Throws std::invalid_argument when the grids differ.
  Eigen::Matrix2Xd cross_convection_nodes(const GriddedFlowField& other) const;
  /// Values at the nodes (2 x nodes, node i + nx j) at `points`, as
  /// accelerations() interpolates (U . grad) U (bilinearly: continuous).
  void interpolate_node_values(const Eigen::Matrix2Xd& node_values, const Eigen::Matrix2Xd& points,
                               Eigen::Matrix2Xd& out) const;

  bool contains(const Vec2& x) const;
  /// True when every node of the cell holding x is fluid.
  bool in_fluid(const Vec2& x) const;
  const NodalField& field() const { return field_; }

 private:
  // Cell index and local coordinates of x, searched from the cell (i, j)
  // given; false outside the grid.
  bool locate(const Vec2& x, int& i, int& j, double& s, double& t) const;
  FlowSample sample_in_cell(int i, int j, double s, double t) const;
  Vec2 interpolate(int i, int j, double s, double t) const;
  NodalField field_;
  std::vector<double> inverse_dx_, inverse_dy_;  // 1 / cell widths
  Eigen::Matrix2Xd nodes_;                       // (u, v) of node (i, j) in column i + nx j
  Eigen::Matrix2Xd acceleration_nodes_;          // (U . grad) U there, 0 at solid nodes
  Eigen::Matrix4Xd gradient_nodes_;  // grad U there (column by column), 0 at solid nodes
  /// Bicubic: at node i + nx j, (u, v, du/dx, dv/dx, du/dy, dv/dy,
  /// d2u/dxdy, d2v/dxdy).
  Eigen::Matrix<double, 8, Eigen::Dynamic> hermite_nodes_;
  GridInterpolation interpolation_ = GridInterpolation::bilinear;
  std::string description_;
  /// Bicubic value and gradient (columns d/dx, d/dy) in cell (i, j) at
  /// local coordinates (s, t).
  void hermite_in_cell(int i, int j, double s, double t, Vec2& velocity, Mat2* gradient) const;
};

/// VTK legacy (ASCII): RECTILINEAR_GRID with POINT_DATA VECTORS velocity
/// and SCALARS solid. Written with round-trip precision.
void write_vtk_rectilinear(const std::filesystem::path& path, const NodalField& field,
                           const std::string& title);

/// Reads a VTK legacy ASCII file holding a 2-D RECTILINEAR_GRID or
/// STRUCTURED_POINTS (Z dimension 1) with point data: a vector field (the
/// first VECTORS, or one named `vector_name`) and optionally a SCALARS
/// mask named `mask_name` (nonzero = solid; with `mask_required` the file
/// must have it). Throws InputError with the file and line for anything
/// malformed, truncated or non-finite.
NodalField read_vtk_legacy(const std::filesystem::path& path, const std::string& vector_name = "",
                           const std::string& mask_name = "solid", bool mask_required = false);

/// Reads a CSV file with a header naming columns x, y, u, v and optionally
/// the solid flags `mask_name` (nonzero = solid; with `mask_required` the
/// file must have it), one row per node of a rectilinear grid, any order;
/// units m and m/s. Other columns are not read and are warned of, except
/// one whose name holds "solid" or "mask" in any case, which is refused (a
/// mask under another name). Throws InputError with the file and line on
/// any problem.
NodalField read_csv_field(const std::filesystem::path& path, const std::string& mask_name = "solid",
                          bool mask_required = false);

/// Checks that the walls close the fluid region of a gridded field: every
/// wall end meets another wall's end or lies on the grid's edge, and every
/// piece of the boundary between fluid and solid nodes lies within one
/// cell of a wall (else a fibre could reach the solid unseen). Returns an
/// empty string when they do, else what is wrong and where.
std::string walls_closure_problem(const Walls& walls, const NodalField& field);

}  // namespace fibreflow
