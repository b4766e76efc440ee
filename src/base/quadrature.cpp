#include "fibreflow/base/quadrature.hpp"
#include "fibreflow/base/errors.hpp"

#include <cmath>
#include <map>
#include <mutex>
#include <numbers>
#include <stdexcept>

namespace fibreflow {

namespace {

// Newton iteration on P_n from the Chebyshev-like initial guess
// x_k = cos(pi (k - 1/4) / (n + 1/2)); converges to machine precision in a
// few iterations for every n used here (n <= a few hundred).
QuadratureRule solve_gauss_legendre(int n, double a, double b) {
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

// The rule on [-1, 1], solved once per n and kept (every fibre model of a
// population asks for the same few rules). Mapping it to [a, b] as
// centre + half width x node, half width x weight gives the same numbers
// as solving on [a, b].
const QuadratureRule& reference_rule(int n) {
  static std::mutex mutex;
  static std::map<int, QuadratureRule> rules;
  const std::lock_guard<std::mutex> lock(mutex);
  auto found = rules.find(n);
  if (found == rules.end()) found = rules.emplace(n, solve_gauss_legendre(n, -1.0, 1.0)).first;
  return found->second;  // map nodes never move
}

}  // namespace

QuadratureRule gauss_legendre(int n, double a, double b) {
  if (n < 1) throw InputError("gauss_legendre: need at least one node");
  if (!(a < b)) throw InputError("gauss_legendre: need a < b");
  if (n > 4096) return solve_gauss_legendre(n, a, b);
  const QuadratureRule& reference = reference_rule(n);
  const double half_width = 0.5 * (b - a);
  const double centre = 0.5 * (a + b);
  QuadratureRule rule{Eigen::VectorXd(n), Eigen::VectorXd(n)};
  for (int k = 0; k < n; ++k) {
    rule.nodes(k) = centre + half_width * reference.nodes(k);
    rule.weights(k) = half_width * reference.weights(k);
  }
  return rule;
}

QuadratureRule composite_gauss_legendre(int n, int panels, double a, double b) {
  if (panels < 1) throw InputError("composite_gauss_legendre: need at least one panel");
  if (!(a < b)) throw InputError("composite_gauss_legendre: need a < b");
  // The rule on [-1, 1], mapped to each panel as gauss_legendre maps it.
  const QuadratureRule reference = gauss_legendre(n, -1.0, 1.0);
  QuadratureRule rule{Eigen::VectorXd(n * panels), Eigen::VectorXd(n * panels)};
  const double width = (b - a) / panels;
  for (int p = 0; p < panels; ++p) {
    const double left = a + p * width;
    const double right = (p + 1 == panels) ? b : left + width;
    const double half_width = 0.5 * (right - left);
    const double centre = 0.5 * (left + right);
    for (int k = 0; k < n; ++k) {
      rule.nodes(p * n + k) = centre + half_width * reference.nodes(k);
      rule.weights(p * n + k) = half_width * reference.weights(k);
    }
  }
  return rule;
}

}  // namespace fibreflow
