#include "core/nelder_mead.h"

#include <gtest/gtest.h>

namespace rttloc::core {
namespace {

TEST(NelderMeadTest, FindsTheRosenbrockMinimum) {
  auto rosenbrock = [](const Eigen::VectorXd& v) {
    return 100.0 * std::pow(v[1] - v[0] * v[0], 2) + std::pow(1.0 - v[0], 2);
  };
  const NelderMeadResult result = MinimizeNelderMead(rosenbrock, Eigen::Vector2d(-1.2, 1.0),
                                                     Eigen::Vector2d(0.5, 0.5), {10000, 1e-14});
  EXPECT_TRUE(result.converged);
  EXPECT_NEAR(result.x[0], 1.0, 1e-3);
  EXPECT_NEAR(result.x[1], 1.0, 2e-3);
  EXPECT_LT(result.value, 1e-6);
}

TEST(NelderMeadTest, NonFiniteValuesAreTreatedAsWorstAndTheBudgetIsKept) {
  auto bowl = [](const Eigen::VectorXd& v) {
    return v[0] < -2.0 ? std::nan("") : (v[0] - 3.0) * (v[0] - 3.0);
  };
  Eigen::VectorXd start(1), step(1);
  start << 0.0;
  step << 1.0;
  NelderMeadResult result = MinimizeNelderMead(bowl, start, step);
  EXPECT_NEAR(result.x[0], 3.0, 1e-3);
  result = MinimizeNelderMead(bowl, start, step, {5, 0.0});
  EXPECT_LE(result.evaluations, 7);
  EXPECT_FALSE(result.converged);
}

}  // namespace
}  // namespace rttloc::core
