// Grid update and transition cost per cell (Google Benchmark). Run:
//   build/tests/bench/grid_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "core/grid_map.h"
#include "core/grid_posterior.h"
#include "core/observation_model.h"
#include "core/rate_vector.h"
#include "core/transition.h"

namespace rttloc::core {
namespace {

// A square single-level site of about `cells` cells of 0.5 m with shelves every 4 m, and `aps` APs.
Site MakeSquareSite(int64_t cells) {
  Site site;
  site.name = "bench";
  site.floors = {{0, 0.0, "ground"}};
  const double side_m = std::sqrt(static_cast<double>(cells)) * 0.5;
  site.bounds_max = {side_m, side_m};
  for (double x = 3.0; x + 1.2 < side_m; x += 4.0) {
    site.obstacles.push_back(
        {0, {{x, 2.0}, {x + 1.2, 2.0}, {x + 1.2, side_m - 2.0}, {x, side_m - 2.0}}, "shelf"});
  }
  return site;
}

std::vector<RateVector> MakeRates(const Site& site, int count) {
  const OneSidedModel model{OneSidedModelParams{}};
  std::mt19937 random(7);
  std::uniform_real_distribution<double> across(0.0, site.bounds_max.x());
  std::vector<RateVector> rates;
  const double diagonal = site.bounds_max.norm() + 10.0;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d ap(across(random), across(random), 6.5);
    rates.push_back(BuildRateVector(model, 10.0 + 40.0 * i / count, ap, diagonal, 0.1));
  }
  return rates;
}

void BM_GridUpdate(benchmark::State& state) {
  const Site site = MakeSquareSite(state.range(0));
  auto map = GridMap::Build(site, GridOptions{});
  GridPosterior posterior(*map);
  const auto rates = MakeRates(site, static_cast<int>(state.range(1)));
  for (auto _ : state) {
    posterior.Update(rates);
    benchmark::DoNotOptimize(posterior.values().data());
  }
  const double cell_aps = static_cast<double>(map->cell_count()) * rates.size();
  state.counters["cells"] = static_cast<double>(map->cell_count());
  state.counters["ns_per_cell_ap"] = benchmark::Counter(
      cell_aps * 1e-9, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_GridUpdate)
    ->Args({35'000, 10})
    ->Args({1'000'000, 10})
    ->Args({4'000'000, 10})
    ->Unit(benchmark::kMillisecond);

void BM_Transition(benchmark::State& state) {
  const Site site = MakeSquareSite(state.range(0));
  auto map = GridMap::Build(site, GridOptions{});
  GridPosterior posterior(*map);
  Transition transition(*map, MotionOptions{});
  for (auto _ : state) {
    transition.Predict(posterior, 0.25);
    benchmark::DoNotOptimize(posterior.values().data());
  }
  state.counters["cells"] = static_cast<double>(map->cell_count());
  state.counters["ns_per_cell"] = benchmark::Counter(
      static_cast<double>(map->cell_count()) * 1e-9,
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Transition)
    ->Arg(35'000)
    ->Arg(1'000'000)
    ->Arg(4'000'000)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rttloc::core

BENCHMARK_MAIN();
