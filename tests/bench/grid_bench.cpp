// Grid update and transition cost per cell (Google Benchmark). Run:
//   build/tests/bench/grid_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include <set>
#include <sstream>

#include "core/grid_map.h"
#include "core/grid_posterior.h"
#include "core/observation_model.h"
#include "core/pipeline.h"
#include "core/rate_vector.h"
#include "core/replay.h"
#include "core/sim/dense_replay.h"
#include "core/sim/scenario.h"
#include "core/sim/sim_world.h"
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

// One full epoch on the simulated box store (0.5 m cells, one-sided, 10 targets): predict, grid
// update, estimate, exactly as Pipeline::OnRange does for the daemon.
void BM_BoxStoreEpoch(benchmark::State& state) {
  const Scenario scenario = MakeBoxStore();
  const SimWorld world(scenario, 1);
  std::ostringstream text;
  DenseReplayOptions options;
  options.seconds = 60.0;
  if (!WriteDenseReplay(world, options, text)) state.SkipWithError("could not simulate");
  auto replay = ParseReplay(text.str(), "boxstore");
  auto pipeline = Pipeline::Create(scenario.site, PipelineOptions{});
  if (!replay || !pipeline) {
    state.SkipWithError("no replay or pipeline");
    return;
  }
  // What a 10-target request gets back: the first success of 10 different APs per event.
  std::vector<RangeEvent> epochs;
  for (const RangeEvent& event : replay->ranges) {
    RangeEvent epoch{event.t_s, {}};
    std::set<std::string> aps;
    for (const RangeResult& result : event.results) {
      const std::string ap = result.bssid.ToString().substr(0, 14);
      if (epoch.results.size() < 10 && aps.insert(ap).second) epoch.results.push_back(result);
    }
    epochs.push_back(std::move(epoch));
  }
  size_t next = 0;
  double t_offset = 0.0;
  for (auto _ : state) {
    RangeEvent epoch = epochs[next];
    epoch.t_s += t_offset;
    benchmark::DoNotOptimize((*pipeline)->OnRange(epoch));
    if (++next == epochs.size()) next = 0, t_offset += epochs.back().t_s + 0.25;
  }
  state.counters["cells"] = static_cast<double>((*pipeline)->grid().cell_count());
  state.counters["aps_per_epoch"] = 10;
}
BENCHMARK(BM_BoxStoreEpoch)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rttloc::core

BENCHMARK_MAIN();
