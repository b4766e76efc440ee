#include "fibreflow/flow/stokes_ns_solver.hpp"

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/interrupt.hpp"

#include <fmt/format.h>

#include <Eigen/SparseCore>
#include <Eigen/SparseLU>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace fibreflow {

std::vector<double> graded_edges(double a, double b, double fine, double coarse, double growth,
                                 bool refine_at_a, bool refine_at_b) {
  if (!(b > a) || !(fine > 0.0) || !(coarse >= fine) || !(growth >= 1.0))
    throw InputError("graded_edges: need a < b, 0 < fine <= coarse, growth >= 1");
  // Spacing at distance r from a refined end: min(coarse, fine * growth^(r/fine)),
  // approximated cell by cell; marched from both ends toward the middle.
  auto spacing = [&](double position) {
    double distance = std::numeric_limits<double>::infinity();
    if (refine_at_a) distance = std::min(distance, position - a);
    if (refine_at_b) distance = std::min(distance, b - position);
    if (!std::isfinite(distance)) return coarse;
    return std::min(coarse, fine + (growth - 1.0) * distance);
  };
  std::vector<double> edges = {a};
  while (edges.back() < b) {
    const double h = spacing(edges.back() + 0.5 * spacing(edges.back()));
    edges.push_back(edges.back() + h);
  }
  // Stretch uniformly so the last edge is exactly b.
  const double scale = (b - a) / (edges.back() - a);
  for (double& e : edges) e = a + (e - a) * scale;
  // Drop a sliver: merge a last cell under half its neighbour.
  if (edges.size() > 2) {
    const std::size_t n = edges.size();
    if (edges[n - 1] - edges[n - 2] < 0.5 * (edges[n - 2] - edges[n - 3])) {
      edges.erase(edges.end() - 2);
    }
  }
  edges.back() = b;
  return edges;
}

namespace {

using Vec2 = Eigen::Vector2d;

enum FaceKind : char { inactive = 0, unknown = 1, dirichlet = 2, outflow = 3 };

struct FaceSet {
  int ni = 0, nj = 0;
  std::vector<char> kind;
  std::vector<int> index;
  std::vector<double> value;
  int at(int i, int j) const { return i + ni * j; }
};

/// c + sum coefficient_k x[index_k]
struct LinearForm {
  double constant = 0.0;
  std::vector<std::pair<int, double>> terms;
  double evaluate(const Eigen::VectorXd& x) const {
    double value = constant;
    for (const auto& [index, coefficient] : terms) value += coefficient * x(index);
    return value;
  }
  LinearForm& operator+=(const LinearForm& other) {
    constant += other.constant;
    terms.insert(terms.end(), other.terms.begin(), other.terms.end());
    return *this;
  }
  LinearForm scaled(double factor) const {
    LinearForm result = *this;
    result.constant *= factor;
    for (auto& term : result.terms) term.second *= factor;
    return result;
  }
};

LinearForm combine(const LinearForm& a, double wa, const LinearForm& b, double wb) {
  LinearForm result = a.scaled(wa);
  result += b.scaled(wb);
  return result;
}

/// Residual and Jacobian built term by term.
class System {
 public:
  System(const Eigen::VectorXd& x, int n) : x_(x), residual_(Eigen::VectorXd::Zero(n)) {
    triplets_.reserve(static_cast<std::size_t>(n) * 24);
  }
  void linear(int row, double c, const LinearForm& f) {
    residual_(row) += c * f.evaluate(x_);
    for (const auto& [index, coefficient] : f.terms)
      triplets_.emplace_back(row, index, c * coefficient);
  }
  // c f g, linearised for Newton: d(fg) = g df + f dg.
  void product(int row, double c, const LinearForm& f, const LinearForm& g) {
    const double fv = f.evaluate(x_);
    const double gv = g.evaluate(x_);
    residual_(row) += c * fv * gv;
    for (const auto& [index, coefficient] : f.terms)
      triplets_.emplace_back(row, index, c * gv * coefficient);
    for (const auto& [index, coefficient] : g.terms)
      triplets_.emplace_back(row, index, c * fv * coefficient);
  }
  void constant(int row, double c) { residual_(row) += c; }
  Eigen::VectorXd& residual() { return residual_; }
  std::vector<Eigen::Triplet<double>>& triplets() { return triplets_; }

 private:
  const Eigen::VectorXd& x_;
  Eigen::VectorXd residual_;
  std::vector<Eigen::Triplet<double>> triplets_;
};

class Discretisation {
 public:
  explicit Discretisation(const FlowProblem& problem) : p_(problem) {
    const int nx = grid().nx(), ny = grid().ny();
    if (nx < 1 || ny < 1) throw InputError("flow solver: grid needs cells");
    for (int i = 0; i < nx; ++i)
      if (!(grid().x[i + 1] > grid().x[i])) throw InputError("flow solver: x edges not increasing");
    for (int j = 0; j < ny; ++j)
      if (!(grid().y[j + 1] > grid().y[j])) throw InputError("flow solver: y edges not increasing");
    if (static_cast<int>(problem.fluid.size()) != nx * ny)
      throw InputError("flow solver: mask size does not match the grid");
    if (!problem.boundary) throw InputError("flow solver: no boundary function");
    boundary_ = problem.boundary;
    classify();
  }

  /// New boundary data (a time-dependent problem's at the next time):
  /// every boundary face must keep the kind it was classified with.
  void set_boundary(BoundaryFunction boundary) {
    boundary_ = std::move(boundary);
    for (int d = 0; d < 2; ++d) {
      FaceSet& f = faces_[d];
      for (int j = 0; j < f.nj; ++j)
        for (int i = 0; i < f.ni; ++i) {
          const int at = f.at(i, j);
          if (f.kind[at] != dirichlet && f.kind[at] != outflow) continue;
          Vec2 point;
          const BoundaryCondition bc = face_condition(d, i, j, point);
          if ((bc.kind == BoundaryKind::outflow) != (f.kind[at] == outflow))
            throw InputError(fmt::format(
                "flow solver: the boundary face at ({:g}, {:g}) changes between outflow and a "
                "prescribed velocity in time; a face must keep its kind",
                point.x(), point.y()));
          if (f.kind[at] == dirichlet) f.value[at] = bc.velocity(d);
        }
    }
  }

  /// The condition on the boundary d-face (i, j) (fluid on one side only),
  /// and its centre in `point`.
  BoundaryCondition face_condition(int d, int i, int j, Vec2& point) const {
    const bool behind = d == 0 ? fluid(i - 1, j) : fluid(i, j - 1);
    point = d == 0 ? Vec2(grid().x[i], grid().y_centre(j)) : Vec2(grid().x_centre(i), grid().y[j]);
    Vec2 normal = Vec2::Zero();
    normal(d) = behind ? 1.0 : -1.0;
    return boundary_(point, normal);
  }

  /// The control volume (area per unit depth) of each velocity unknown's
  /// momentum equation; 0 for the pressures.
  Eigen::VectorXd momentum_volumes() const {
    Eigen::VectorXd volumes = Eigen::VectorXd::Zero(count_);
    for (int d = 0; d < 2; ++d) {
      const FaceSet& f = faces_[d];
      for (int j = 0; j < f.nj; ++j)
        for (int i = 0; i < f.ni; ++i) {
          const int at = f.at(i, j);
          if (f.kind[at] != unknown && f.kind[at] != outflow) continue;
          const auto [k, l] = global(d, i, j);
          const std::vector<double>& B = across(d);
          volumes(f.index[at]) = control_width(d, k, l) * (B[l + 1] - B[l]);
        }
    }
    return volumes;
  }

  const RectilinearGrid& grid() const { return p_.grid; }
  int unknowns() const { return count_; }
  bool pinned() const { return pin_row_ >= 0; }

  bool fluid(int i, int j) const {
    return i >= 0 && j >= 0 && i < grid().nx() && j < grid().ny() && p_.fluid[i + grid().nx() * j];
  }

  // ---- classification and numbering -------------------------------------
  void classify() {
    const int nx = grid().nx(), ny = grid().ny();
    faces_[0] = FaceSet{nx + 1, ny, {}, {}, {}};
    faces_[1] = FaceSet{nx, ny + 1, {}, {}, {}};
    for (int d = 0; d < 2; ++d) {
      FaceSet& f = faces_[d];
      f.kind.assign(f.ni * f.nj, inactive);
      f.index.assign(f.ni * f.nj, -1);
      f.value.assign(f.ni * f.nj, 0.0);
      for (int j = 0; j < f.nj; ++j)
        for (int i = 0; i < f.ni; ++i) {
          const bool behind = d == 0 ? fluid(i - 1, j) : fluid(i, j - 1);
          const bool ahead = d == 0 ? fluid(i, j) : fluid(i, j);
          const int at = f.at(i, j);
          if (behind && ahead) {
            f.kind[at] = unknown;
          } else if (behind || ahead) {
            Vec2 point;
            const BoundaryCondition bc = face_condition(d, i, j, point);
            if (bc.kind == BoundaryKind::outflow) {
              f.kind[at] = outflow;
              has_outflow_ = true;
            } else {
              f.kind[at] = dirichlet;
              f.value[at] = bc.velocity(d);
            }
          }
        }
    }
    count_ = 0;
    for (int d = 0; d < 2; ++d)
      for (std::size_t k = 0; k < faces_[d].kind.size(); ++k)
        if (faces_[d].kind[k] == unknown || faces_[d].kind[k] == outflow)
          faces_[d].index[k] = count_++;
    pressure_index_.assign(nx * ny, -1);
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        if (fluid(i, j)) pressure_index_[i + nx * j] = count_++;
    if (!has_outflow_) {
      for (int k = 0; k < nx * ny && pin_row_ < 0; ++k)
        if (pressure_index_[k] >= 0) pin_row_ = pressure_index_[k];
    }
    if (count_ == 0) throw InputError("flow solver: no fluid cells");
  }

  // Local indexing for component d: (k along d, l across) <-> global (i, j).
  static std::pair<int, int> global(int d, int k, int l) {
    return d == 0 ? std::pair{k, l} : std::pair{l, k};
  }
  const std::vector<double>& along(int d) const { return d == 0 ? grid().x : grid().y; }
  const std::vector<double>& across(int d) const { return d == 0 ? grid().y : grid().x; }
  bool fluid_local(int d, int k, int l) const {
    const auto [i, j] = global(d, k, l);
    return fluid(i, j);
  }
  char kind(int comp, int i, int j) const {
    const FaceSet& f = faces_[comp];
    if (i < 0 || j < 0 || i >= f.ni || j >= f.nj) return inactive;
    return f.kind[f.at(i, j)];
  }
  // Face of component `comp` at local (k, l) of the frame of component d.
  char kind_local(int d, int comp, int k, int l) const {
    const auto [i, j] = global(d, k, l);
    return kind(comp, i, j);
  }
  LinearForm form(int comp, int i, int j) const {
    const FaceSet& f = faces_[comp];
    const int at = f.at(i, j);
    LinearForm result;
    if (f.kind[at] == dirichlet) {
      result.constant = f.value[at];
    } else if (f.kind[at] == unknown || f.kind[at] == outflow) {
      result.terms.emplace_back(f.index[at], 1.0);
    } else {
      throw std::logic_error("flow solver: inactive face used");
    }
    return result;
  }
  LinearForm form_local(int d, int comp, int k, int l) const {
    const auto [i, j] = global(d, k, l);
    return form(comp, i, j);
  }
  LinearForm pressure_local(int d, int k, int l) const {
    const auto [i, j] = global(d, k, l);
    LinearForm result;
    result.terms.emplace_back(pressure_index_[i + grid().nx() * j], 1.0);
    return result;
  }
  BoundaryCondition boundary_local(int d, double a, double b, double normal_across) const {
    Vec2 point, normal = Vec2::Zero();
    if (d == 0) {
      point = Vec2(a, b);
      normal(1) = normal_across;
    } else {
      point = Vec2(b, a);
      normal(0) = normal_across;
    }
    return boundary_(point, normal);
  }

  /// The extent along d of the d-face (k, l)'s control volume: between the
  /// two cells' centres, or half the one cell at an outflow face.
  double control_width(int d, int k, int l) const {
    const std::vector<double>& A = along(d);
    const int n_along = static_cast<int>(A.size()) - 1;
    const bool has_behind = fluid_local(d, k - 1, l);
    const bool has_ahead = k < n_along && fluid_local(d, k, l);
    if (has_behind && has_ahead) return 0.5 * ((A[k] - A[k - 1]) + (A[k + 1] - A[k]));
    const int cell = has_behind ? k - 1 : k;
    return 0.5 * (A[cell + 1] - A[cell]);
  }

  // ---- equations ---------------------------------------------------------
  void assemble(System& system, double viscosity, bool convection) const {
    for (int d = 0; d < 2; ++d) {
      const FaceSet& f = faces_[d];
      for (int j = 0; j < f.nj; ++j)
        for (int i = 0; i < f.ni; ++i) {
          const char k = f.kind[f.at(i, j)];
          if (k != unknown && k != outflow) continue;
          const auto [kk, ll] = global(d, i, j);  // global->local is the same swap
          momentum(system, d, kk, ll, k == outflow, viscosity, convection);
        }
    }
    continuity(system);
  }

  // Momentum for the d-face at local (k, l): x-momentum for d = 0, y for 1.
  void momentum(System& s, int d, int k, int l, bool is_outflow, double mu, bool convection) const {
    const int o = 1 - d;
    const std::vector<double>& A = along(d);
    const std::vector<double>& B = across(d);
    const int n_along = static_cast<int>(A.size()) - 1;
    const int n_across = static_cast<int>(B.size()) - 1;
    auto hA = [&](int c) { return A[c + 1] - A[c]; };
    auto hB = [&](int c) { return B[c + 1] - B[c]; };
    auto cB = [&](int c) { return 0.5 * (B[c] + B[c + 1]); };
    const auto [gi, gj] = global(d, k, l);
    const int row = faces_[d].index[faces_[d].at(gi, gj)];
    const LinearForm UP = form_local(d, d, k, l);
    const double rho = p_.density;
    const double hb = hB(l);

    // Along direction: cells behind (k-1) and ahead (k); an outflow face has
    // only one of them.
    const bool has_behind = fluid_local(d, k - 1, l);
    const bool has_ahead = k < n_along && fluid_local(d, k, l);
    const double width = control_width(d, k, l);
    if (has_behind && has_ahead) {
      const LinearForm UW = form_local(d, d, k - 1, l);
      const LinearForm UE = form_local(d, d, k + 1, l);
      s.linear(row, hb, pressure_local(d, k, l));
      s.linear(row, -hb, pressure_local(d, k - 1, l));
      s.linear(row, -mu * hb / hA(k), combine(UE, 1.0, UP, -1.0));
      s.linear(row, mu * hb / hA(k - 1), combine(UP, 1.0, UW, -1.0));
      if (convection) {
        const LinearForm ue = combine(UP, 0.5, UE, 0.5);
        const LinearForm uw = combine(UW, 0.5, UP, 0.5);
        s.product(row, rho * hb, ue, ue);
        s.product(row, -rho * hb, uw, uw);
      }
    } else {
      // Traction-free outflow: p = 0 and dU/dn = 0 on the boundary; half a
      // control volume between the boundary and the cell centre.
      const int cell = has_behind ? k - 1 : k;
      const double sign = has_behind ? 1.0 : -1.0;  // outward direction along d
      const LinearForm Uin = form_local(d, d, has_behind ? k - 1 : k + 1, l);
      // sign (p_b - p_cell) hb with p_b = 0
      s.linear(row, -sign * hb, pressure_local(d, cell, l));
      s.linear(row, mu * hb / hA(cell), combine(UP, 1.0, Uin, -1.0));
      if (convection) {
        const LinearForm centre = combine(UP, 0.5, Uin, 0.5);
        s.product(row, sign * rho * hb, UP, UP);
        s.product(row, -sign * rho * hb, centre, centre);
      }
    }

    // Across direction, on the sides l + 1 (side = +1) and l - 1 (side = -1).
    for (const int side : {+1, -1}) {
      const int neighbour = l + side;
      const double position = side > 0 ? B[l + 1] : B[l];  // the CV's side
      const bool inside = neighbour >= 0 && neighbour < n_across;
      const char neighbour_kind = inside ? kind_local(d, d, k, neighbour) : char{inactive};
      LinearForm normal_derivative;  // dU/dn at the side, n its outward normal
      LinearForm side_velocity;      // U at the side
      LinearForm normal_velocity;    // V (component o) at the side
      bool have_convection = false;
      if (neighbour_kind != inactive) {
        const double distance = std::abs(cB(neighbour) - cB(l));
        const LinearForm UN = form_local(d, d, k, neighbour);
        normal_derivative = combine(UN, 1.0 / distance, UP, -1.0 / distance);
        const double wl = hB(l), wn = hB(neighbour);
        side_velocity = combine(UP, wn / (wl + wn), UN, wl / (wl + wn));
        if (!is_outflow) {
          const int face_across = side > 0 ? l + 1 : l;
          const char behind_kind = kind_local(d, o, k - 1, face_across);
          const char ahead_kind = kind_local(d, o, k, face_across);
          if (behind_kind != inactive && ahead_kind != inactive) {
            const double wb = hA(k - 1), wa = hA(k);
            normal_velocity = combine(form_local(d, o, k - 1, face_across), wa / (wa + wb),
                                      form_local(d, o, k, face_across), wb / (wa + wb));
            have_convection = true;
          }
        }
      } else {
        // A wall (or the grid's edge) along the side: ghost value from the
        // boundary velocity there, half a cell away.
        const BoundaryCondition bc = boundary_local(d, A[k], position, side);
        if (bc.kind == BoundaryKind::outflow) continue;  // zero shear
        // Quadratic through the wall value, U_P (half a cell in) and the
        // next value inward, when there is one: exact for the parabolic
        // profile of channel flow; linear otherwise.
        const double d1 = 0.5 * hB(l);
        LinearForm wall;
        wall.constant = bc.velocity(d);
        const int inward = l - side;
        const bool has_inward =
            inward >= 0 && inward < n_across && kind_local(d, d, k, inward) != inactive;
        if (has_inward) {
          const double d2 = d1 + std::abs(cB(l) - cB(inward));
          const LinearForm UI = form_local(d, d, k, inward);
          // dU/d(inward distance) at the wall = [(UP - Uw) d2^2 - (UI - Uw) d1^2] / (d1 d2 (d2 -
          // d1))
          const double q = 1.0 / (d1 * d2 * (d2 - d1));
          LinearForm slope = UP.scaled(d2 * d2 * q);
          slope += UI.scaled(-d1 * d1 * q);
          slope.constant += wall.constant * (d1 * d1 - d2 * d2) * q;
          normal_derivative = slope.scaled(-1.0);  // outward normal points into the wall
        } else {
          normal_derivative = combine(wall, 1.0 / d1, UP, -1.0 / d1);
        }
        side_velocity = wall;
        normal_velocity.constant = bc.velocity(o);
        have_convection = !is_outflow;
      }
      // Viscous force on the CV through this side, mu width dU/dn, and the
      // momentum carried out through it, rho width (V . n) U.
      s.linear(row, -mu * width, normal_derivative);
      if (convection && have_convection)
        s.product(row, rho * width * side, normal_velocity, side_velocity);
    }
  }

  void continuity(System& s) const {
    const int nx = grid().nx(), ny = grid().ny();
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const int row = pressure_index_[i + nx * j];
        if (row < 0) continue;
        if (row == pin_row_) {
          LinearForm pressure;
          pressure.terms.emplace_back(row, 1.0);
          s.linear(row, 1.0, pressure);
          continue;
        }
        const double dx = grid().x[i + 1] - grid().x[i];
        const double dy = grid().y[j + 1] - grid().y[j];
        s.linear(row, dy, form(0, i + 1, j));
        s.linear(row, -dy, form(0, i, j));
        s.linear(row, dx, form(1, i, j + 1));
        s.linear(row, -dx, form(1, i, j));
      }
  }

  void extract(const Eigen::VectorXd& x, FlowSolution& out) const {
    const int nx = grid().nx(), ny = grid().ny();
    out.u = Eigen::ArrayXXd::Zero(nx + 1, ny);
    out.v = Eigen::ArrayXXd::Zero(nx, ny + 1);
    out.p = Eigen::ArrayXXd::Zero(nx, ny);
    for (int d = 0; d < 2; ++d) {
      const FaceSet& f = faces_[d];
      Eigen::ArrayXXd& target = d == 0 ? out.u : out.v;
      for (int j = 0; j < f.nj; ++j)
        for (int i = 0; i < f.ni; ++i) {
          const int at = f.at(i, j);
          if (f.kind[at] == dirichlet) target(i, j) = f.value[at];
          if (f.kind[at] == unknown || f.kind[at] == outflow) target(i, j) = x(f.index[at]);
        }
    }
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        if (pressure_index_[i + nx * j] >= 0) out.p(i, j) = x(pressure_index_[i + nx * j]);
  }

 private:
  const FlowProblem& p_;
  BoundaryFunction boundary_;
  FaceSet faces_[2];
  std::vector<int> pressure_index_;
  int count_ = 0;
  bool has_outflow_ = false;
  int pin_row_ = -1;
};

}  // namespace

namespace {

using LU = Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>>;

/// Newton's method for the steady equations over the settings' viscosity
/// stages, from x; the steps and final residual in `info`.
void steady_newton(const Discretisation& discretisation, const FlowProblem& problem,
                   const SolverSettings& settings, Eigen::VectorXd& x, FlowSolution& info) {
  const int n = discretisation.unknowns();
  std::vector<double> factors = settings.viscosity_factors;
  if (factors.empty() || factors.back() != 1.0) factors.push_back(1.0);
  if (problem.stokes) factors = {1.0};
  LU lu;
  bool pattern_known = false;
  double scale = 0.0;
  for (const double factor : factors) {
    const double mu = problem.viscosity * factor;
    bool converged = false;
    for (int step = 0; step <= settings.max_newton_steps; ++step) {
      check_interrupt("while solving the flow");
      System system(x, n);
      discretisation.assemble(system, mu, !problem.stokes);
      const double size = system.residual().lpNorm<Eigen::Infinity>();
      if (scale == 0.0) scale = std::max(size, 1e-300);
      info.residual = size / scale;
      if (info.residual < settings.tolerance) {
        converged = true;
        break;
      }
      if (step == settings.max_newton_steps) break;
      Eigen::SparseMatrix<double> jacobian(n, n);
      jacobian.setFromTriplets(system.triplets().begin(), system.triplets().end());
      jacobian.makeCompressed();
      if (!pattern_known) {
        lu.analyzePattern(jacobian);
        pattern_known = true;
      }
      lu.factorize(jacobian);
      if (lu.info() != Eigen::Success)
        throw SolverFailure("flow solver: singular linear system (check the boundary conditions)");
      x -= lu.solve(system.residual());
      ++info.newton_steps;
      if (!x.allFinite()) throw SolverFailure("flow solver: Newton iteration diverged");
    }
    if (!converged)
      throw SolverFailure(fmt::format(
          "flow solver: Newton did not converge in {} steps at viscosity factor {:g} (the stage "
          "at Re / {:g}; residual {:.3g})",
          settings.max_newton_steps, factor, factor, info.residual));
  }
}

}  // namespace

FlowSolution solve_steady_flow(const FlowProblem& problem, const SolverSettings& settings) {
  const Discretisation discretisation(problem);
  const int n = discretisation.unknowns();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  FlowSolution solution;
  solution.grid = problem.grid;
  solution.fluid = problem.fluid;
  solution.unknowns = n;
  steady_newton(discretisation, problem, settings, x, solution);
  discretisation.extract(x, solution);
  return solution;
}

PeriodicFlowSolution solve_periodic_flow(const FlowProblem& problem,
                                         const TimeBoundaryFunction& boundary,
                                         const PeriodicFlowSettings& settings) {
  const PeriodicFlowSettings& c = settings;
  if (!(c.period > 0.0) || !std::isfinite(c.period))
    throw InputError(fmt::format("periodic flow: the period must be positive, got {:g}", c.period));
  if (c.steps_per_period < 4)
    throw InputError(
        fmt::format("periodic flow: at least 4 steps per period, got {}", c.steps_per_period));
  if (c.min_periods < 1 || c.max_periods < c.min_periods)
    throw InputError(
        fmt::format("periodic flow: need 1 <= min_periods <= max_periods, got {} and {}",
                    c.min_periods, c.max_periods));
  if (!(c.periodicity > 0.0) || !(c.tolerance > 0.0) || c.max_newton_steps < 1)
    throw InputError(
        "periodic flow: periodicity and tolerance must be positive, Newton steps >= 1");
  if (!boundary) throw InputError("periodic flow: no boundary function");

  FlowProblem start = problem;
  start.boundary = [&boundary](const Vec2& point, const Vec2& normal) {
    return boundary(point, normal, 0.0);
  };
  Discretisation discretisation(start);
  const int n = discretisation.unknowns();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  FlowSolution info;
  steady_newton(discretisation, start, c.start, x, info);

  PeriodicFlowSolution result;
  result.period = c.period;
  result.newton_steps = info.newton_steps;
  const Eigen::VectorXd mass = problem.density * discretisation.momentum_volumes();
  const Eigen::ArrayXd is_velocity = (mass.array() > 0.0).cast<double>();
  auto velocity_size = [&](const Eigen::VectorXd& y) {
    return (y.array() * is_velocity).abs().maxCoeff();
  };
  const int steps = c.steps_per_period;
  const double dt = c.period / steps;
  const bool convection = !problem.stokes;
  double scale = std::max(velocity_size(x), 1e-300);

  LU lu;
  bool analysed = false;
  double factored_a0 = 0.0;  // the BDF leading coefficient of the factored matrix
  Eigen::VectorXd previous = x;
  std::vector<Eigen::VectorXd> this_period(steps), last_period;
  long step_count = 0;
  for (int period = 1; period <= c.max_periods; ++period) {
    for (int k = 0; k < steps; ++k) {
      this_period[static_cast<std::size_t>(k)] = x;
      ++step_count;
      const double t = static_cast<double>(step_count) * dt;
      discretisation.set_boundary([&boundary, t](const Vec2& point, const Vec2& normal) {
        return boundary(point, normal, t);
      });
      // BDF1 for the first step, BDF2 after: (a0 y + a1 x + a2 previous) / dt.
      const bool first = step_count == 1;
      const double a0 = first ? 1.0 : 1.5, a1 = first ? -1.0 : -2.0, a2 = first ? 0.0 : 0.5;
      const Eigen::VectorXd history = mass.cwiseProduct(a1 * x + a2 * previous) / dt;
      const Eigen::VectorXd diagonal = mass * (a0 / dt);
      Eigen::VectorXd y = first ? x : Eigen::VectorXd(2.0 * x - previous);
      // Stokes: the matrix is constant while a0 is. Navier-Stokes: the
      // last Jacobian is reused, across steps too, while the iteration
      // contracts fast (the time term, rho / dt, dominates it at small
      // steps), and made afresh when it does not.
      bool refresh = factored_a0 != a0;
      bool converged = false;
      double last_update = std::numeric_limits<double>::infinity();
      for (int iteration = 0; iteration < c.max_newton_steps; ++iteration) {
        check_interrupt("while solving the time-periodic flow");
        System system(y, n);
        discretisation.assemble(system, problem.viscosity, convection);
        const Eigen::VectorXd residual = system.residual() + diagonal.cwiseProduct(y) + history;
        if (refresh) {
          std::vector<Eigen::Triplet<double>>& triplets = system.triplets();
          for (int r = 0; r < n; ++r)
            if (diagonal(r) != 0.0) triplets.emplace_back(r, r, diagonal(r));
          Eigen::SparseMatrix<double> jacobian(n, n);
          jacobian.setFromTriplets(triplets.begin(), triplets.end());
          jacobian.makeCompressed();
          if (!analysed) {
            lu.analyzePattern(jacobian);
            analysed = true;
          }
          lu.factorize(jacobian);
          if (lu.info() != Eigen::Success)
            throw SolverFailure(
                "flow solver: singular linear system in time stepping (check the boundary "
                "conditions)");
          factored_a0 = a0;
          ++result.factorisations;
          refresh = false;
        }
        const Eigen::VectorXd update = lu.solve(residual);
        y -= update;
        ++result.newton_steps;
        if (!y.allFinite())
          throw SolverFailure(
              fmt::format("flow solver: Newton diverged in the time step to t = {:g}", t));
        const double size = velocity_size(update);
        scale = std::max(scale, velocity_size(y));
        // Stokes: the matrix is the exact one, so one solve is the step.
        if (!convection || size <= c.tolerance * scale) {
          converged = true;
          break;
        }
        // A reused Jacobian that contracts slowly is made afresh.
        if (size > 0.2 * last_update || iteration >= 3) refresh = true;
        last_update = size;
      }
      if (!converged)
        throw SolverFailure(fmt::format(
            "flow solver: Newton did not converge in {} iterations in the time step to t = {:g} "
            "(period {}); take more steps_per_period",
            c.max_newton_steps, t, period));
      previous = x;
      x = y;
    }
    result.periods = period;
    if (!last_period.empty()) {
      double change = 0.0, size = 0.0;
      for (int k = 0; k < steps; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        change = std::max(change, velocity_size(this_period[kk] - last_period[kk]));
        size = std::max(size, velocity_size(this_period[kk]));
      }
      result.periodicity = change / std::max(size, 1e-300);
    }
    last_period = this_period;
    if (period >= std::max(c.min_periods, 2) && result.periodicity <= c.periodicity) {
      result.periodic = true;
      break;
    }
  }
  result.snapshots.resize(static_cast<std::size_t>(steps));
  for (int k = 0; k < steps; ++k) {
    // The boundary values at the snapshot's time (for the Dirichlet faces).
    const double t = static_cast<double>(step_count - steps + k) * dt;
    discretisation.set_boundary([&boundary, t](const Vec2& point, const Vec2& normal) {
      return boundary(point, normal, t);
    });
    FlowSolution& snapshot = result.snapshots[static_cast<std::size_t>(k)];
    snapshot.grid = problem.grid;
    snapshot.fluid = problem.fluid;
    snapshot.unknowns = n;
    discretisation.extract(last_period[static_cast<std::size_t>(k)], snapshot);
  }
  return result;
}

double flux_through_x_face(const FlowSolution& s, int i, int j0, int j1) {
  double flux = 0.0;
  for (int j = j0; j < j1; ++j) flux += s.u(i, j) * (s.grid.y[j + 1] - s.grid.y[j]);
  return flux;
}

double flux_through_y_face(const FlowSolution& s, int j, int i0, int i1) {
  double flux = 0.0;
  for (int i = i0; i < i1; ++i) flux += s.v(i, j) * (s.grid.x[i + 1] - s.grid.x[i]);
  return flux;
}

}  // namespace fibreflow
