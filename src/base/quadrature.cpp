#include "fibreflow/base/quadrature.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace fibreflow {

// Newton iteration on P_n from the Chebyshev-like initial guess
// x_k = cos(pi (k - 1/4) / (n + 1/2)); converges to machine precision in a
// few iterations for every n used here (n <= a few hundred).
QuadratureRule gauss_legendre(int n, double a, double b) {
  if (n < 1) throw std::invalid_argument("gauss_legendre: need at least one node");
  if (!(a < b)) throw std::invalid_argument("gauss_legendre: need a < b");
  QuadratureRule rule{Eigen::VectorXd(n), Eigen::VectorXd(n)};
  const double half_width = 0.5 * (b - a);
  const double centre = 0.5 * (a + b);
  for (int k = 0; k < (n + 1) / 2; ++k) {
    double x = std::cos(std::numbers::pi * (k + 0.75) / (n + 0.5));
    double derivative = 1.0;
    for (int iteration = 0; iteration < 100; ++iteration) {
      // Three-term recurrence for P_n(x) and P_{n-1}(x).
      double previous = 1.0;
      double current = x;
      for (int j = 2; j <= n; ++j) {
        const double next = ((2.0 * j - 1.0) * x * current - (j - 1.0) * previous) / j;
        previous = current;
        current = next;
      }
      derivative = n * (x * current - previous) / (x * x - 1.0);
      const double dx = current / derivative;
      x -= dx;
      if (std::abs(dx) <= 4e-16) break;
    }
    const double w = 2.0 / ((1.0 - x * x) * derivative * derivative);
    // Ascending order: the negative node first.
    rule.nodes(k) = centre - half_width * x;
    rule.nodes(n - 1 - k) = centre + half_width * x;
    rule.weights(k) = half_width * w;
    rule.weights(n - 1 - k) = half_width * w;
  }
  return rule;
}

QuadratureRule composite_gauss_legendre(int n, int panels, double a, double b) {
  if (panels < 1) throw std::invalid_argument("composite_gauss_legendre: need at least one panel");
  if (!(a < b)) throw std::invalid_argument("composite_gauss_legendre: need a < b");
  QuadratureRule rule{Eigen::VectorXd(n * panels), Eigen::VectorXd(n * panels)};
  const double width = (b - a) / panels;
  for (int p = 0; p < panels; ++p) {
    const double left = a + p * width;
    const double right = (p + 1 == panels) ? b : left + width;
    const QuadratureRule panel = gauss_legendre(n, left, right);
    rule.nodes.segment(p * n, n) = panel.nodes;
    rule.weights.segment(p * n, n) = panel.weights;
  }
  return rule;
}

}  // namespace fibreflow
