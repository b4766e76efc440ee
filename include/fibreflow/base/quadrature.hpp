// Gauss-Legendre quadrature (docs/numerics.md#quadrature).
#pragma once

#include <Eigen/Core>

namespace fibreflow {

/// Nodes and weights of the n-point Gauss-Legendre rule mapped to [a, b]:
/// exact for polynomials of degree 2n - 1.
struct QuadratureRule {
  Eigen::VectorXd nodes;
  Eigen::VectorXd weights;
};

/// Throws InputError for n < 1 or a >= b.
QuadratureRule gauss_legendre(int n, double a, double b);

/// Composite rule: [a, b] split into `panels` equal panels of `n` Gauss
/// points each (n x panels nodes in ascending order). A panel boundary at a
/// kink of the integrand (the midpoint of a symmetric load) restores the
/// rule's spectral accuracy there.
QuadratureRule composite_gauss_legendre(int n, int panels, double a, double b);

}  // namespace fibreflow
