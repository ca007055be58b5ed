#include "core/nelder_mead.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

namespace rttloc::core {

NelderMeadResult MinimizeNelderMead(const std::function<double(const Eigen::VectorXd&)>& f,
                                    const Eigen::VectorXd& start, const Eigen::VectorXd& step,
                                    const NelderMeadOptions& options) {
  const int n = static_cast<int>(start.size());
  NelderMeadResult result;
  auto evaluate = [&](const Eigen::VectorXd& x) {
    ++result.evaluations;
    const double value = f(x);
    return std::isfinite(value) ? value : INFINITY;
  };
  std::vector<Eigen::VectorXd> points(n + 1, start);
  std::vector<double> values(n + 1);
  for (int i = 0; i < n; ++i) points[i + 1][i] += step[i];
  for (int i = 0; i <= n; ++i) values[i] = evaluate(points[i]);
  std::vector<int> order(n + 1);
  while (result.evaluations < options.max_evaluations) {
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return values[a] < values[b]; });
    const int best = order.front(), worst = order.back(), second = order[n - 1];
    if (std::fabs(values[worst] - values[best]) <=
        options.tolerance * (1.0 + std::fabs(values[best]))) {
      result.converged = true;
      break;
    }
    Eigen::VectorXd centroid = Eigen::VectorXd::Zero(n);
    for (int i = 0; i <= n; ++i) {
      if (i != worst) centroid += points[i];
    }
    centroid /= n;
    const Eigen::VectorXd reflected = centroid + (centroid - points[worst]);
    const double reflected_value = evaluate(reflected);
    if (reflected_value < values[best]) {
      const Eigen::VectorXd expanded = centroid + 2.0 * (centroid - points[worst]);
      const double expanded_value = evaluate(expanded);
      if (expanded_value < reflected_value) {
        points[worst] = expanded, values[worst] = expanded_value;
      } else {
        points[worst] = reflected, values[worst] = reflected_value;
      }
      continue;
    }
    if (reflected_value < values[second]) {
      points[worst] = reflected, values[worst] = reflected_value;
      continue;
    }
    const bool outside = reflected_value < values[worst];
    const Eigen::VectorXd contracted = outside ? centroid + 0.5 * (reflected - centroid)
                                               : centroid + 0.5 * (points[worst] - centroid);
    const double contracted_value = evaluate(contracted);
    if (contracted_value < (outside ? reflected_value : values[worst])) {
      points[worst] = contracted, values[worst] = contracted_value;
      continue;
    }
    for (int i = 0; i <= n; ++i) {
      if (i == best) continue;
      points[i] = points[best] + 0.5 * (points[i] - points[best]);
      values[i] = evaluate(points[i]);
    }
  }
  const int best =
      static_cast<int>(std::min_element(values.begin(), values.end()) - values.begin());
  result.x = points[best];
  result.value = values[best];
  return result;
}

double MinimizeScan(const std::function<double(double)>& f, double low, double high,
                    double coarse_step) {
  double best = low, best_value = f(low);
  for (double x = low + coarse_step; x <= high; x += coarse_step) {
    const double value = f(x);
    if (value < best_value) best = x, best_value = value;
  }
  double a_end = std::max(low, best - coarse_step), b_end = std::min(high, best + coarse_step);
  const double ratio = 0.5 * (std::sqrt(5.0) - 1.0);
  double a = b_end - ratio * (b_end - a_end), b = a_end + ratio * (b_end - a_end);
  double value_a = f(a), value_b = f(b);
  // Down to a thousandth of the scan's step: finer than any caller resolves.
  while (b_end - a_end > 1e-3 * coarse_step) {
    if (value_a < value_b) {
      b_end = b, b = a, value_b = value_a, a = b_end - ratio * (b_end - a_end), value_a = f(a);
    } else {
      a_end = a, a = b, value_a = value_b, b = a_end + ratio * (b_end - a_end), value_b = f(b);
    }
  }
  const double middle = 0.5 * (a_end + b_end);
  return f(middle) <= best_value ? middle : best;
}

}  // namespace rttloc::core
