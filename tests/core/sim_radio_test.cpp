#include "core/sim/sim_radio.h"

#include <gtest/gtest.h>

#include <cmath>
#include <variant>

#include "core/band.h"
#include "core/sim/scenario.h"

namespace rttloc::core {
namespace {

// A target for BSSID `slot` of radio `radio` of AP `ap`, on the AP's own channel.
RangeTarget Target(const SimRadio& sim, int ap, int radio, int slot = 0,
                   RangingMode mode = RangingMode::kOneSided) {
  const Scenario& scenario = sim.world().scenario();
  const ApRadio& ap_radio = scenario.aps[ap].radios[radio];
  RangeTarget target;
  target.bssid = scenario.site.aps[ap].bssids[ap_radio.bssids[slot]];
  target.freq_mhz = ap_radio.freq_mhz;
  target.bw_mhz = 20;
  target.mode = mode;
  return target;
}

// The index of the first interior AP whose 5 GHz radio is (or is not) on a DFS channel.
int FindAp(const SimRadio& sim, bool dfs) {
  const Scenario& scenario = sim.world().scenario();
  for (size_t ap = 0; ap < scenario.aps.size(); ++ap) {
    if (IsDfs(*SubBandFromFrequency(scenario.aps[ap].radios[1].freq_mhz)) == dfs) {
      return static_cast<int>(ap);
    }
  }
  return -1;
}

RangeEvent RangeNow(SimRadio& sim, const RangeRequest& request, double now_s) {
  EXPECT_TRUE(sim.StartRanging(request, now_s).has_value());
  const double due_s = *sim.NextEventTime();
  auto events = sim.Poll(due_s);
  EXPECT_EQ(events.size(), 1u);
  return std::get<RangeEvent>(events.at(0));
}

TEST(SimRadioTest, CapabilitiesAreTheDocumentedOnes) {
  SimRadio sim(MakeBoxStore(), {});
  const RadioCapabilities capabilities = sim.Capabilities();
  EXPECT_EQ(capabilities.max_peers, 10);
  EXPECT_FALSE(capabilities.can_range_dfs);
  EXPECT_TRUE(capabilities.one_sided);
  EXPECT_TRUE(capabilities.two_sided);
  EXPECT_EQ(capabilities.bandwidths_mhz, (std::vector<int>{20, 40, 80}));
  EXPECT_FALSE(sim.Finished());
}

TEST(SimRadioTest, OneRequestAtATimeAndResultsArriveWhenDue) {
  SimRadio sim(MakeBoxStore(), {});
  RangeRequest request;
  request.targets = {Target(sim, 0, 0), Target(sim, 0, 1), Target(sim, 2, 0)};
  EXPECT_FALSE(sim.NextEventTime().has_value());
  ASSERT_TRUE(sim.StartRanging(request, 10.0).has_value());
  EXPECT_TRUE(sim.RangingInFlight());
  auto busy = sim.StartRanging(request, 10.001);
  ASSERT_FALSE(busy.has_value());
  EXPECT_EQ(busy.error().code, ErrorCode::kBusy);
  const double due_s = *sim.NextEventTime();
  EXPECT_GE(due_s, 10.0 + 0.002 + 3 * 0.015);
  EXPECT_LE(due_s, 10.0 + 0.002 + 3 * 0.025);
  EXPECT_TRUE(sim.Poll(due_s - 1e-6).empty());
  auto events = sim.Poll(due_s);
  ASSERT_EQ(events.size(), 1u);
  const RangeEvent& event = std::get<RangeEvent>(events[0]);
  EXPECT_DOUBLE_EQ(event.t_s, due_s);
  ASSERT_EQ(event.results.size(), 3u);
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(event.results[i].bssid, request.targets[i].bssid);
  EXPECT_FALSE(sim.RangingInFlight());
  EXPECT_FALSE(sim.NextEventTime().has_value());
  EXPECT_TRUE(sim.StartRanging(request, due_s).has_value());
}

TEST(SimRadioTest, LatencyGrowsByFifteenToTwentyFiveMillisecondsPerTarget) {
  SimRadio sim(MakeBoxStore(), {});
  double now_s = 0.0;
  for (int count : {1, 5, 10}) {
    RangeRequest request;
    for (int i = 0; i < count; ++i) request.targets.push_back(Target(sim, i, 0));
    double total_s = 0.0;
    for (int rep = 0; rep < 20; ++rep) {
      ASSERT_TRUE(sim.StartRanging(request, now_s).has_value());
      const double latency_s = *sim.NextEventTime() - now_s;
      EXPECT_GE(latency_s, 0.002 + count * 0.015);
      EXPECT_LE(latency_s, 0.002 + count * 0.025);
      total_s += latency_s;
      now_s += 0.25;
      sim.Poll(now_s);
    }
    EXPECT_NEAR(total_s / 20, 0.002 + count * 0.020, count * 0.003);
  }
}

TEST(SimRadioTest, DfsUnknownAndWrongChannelTargetsFailOrGoUnanswered) {
  SimRadio sim(MakeBoxStore(), {});
  const int dfs_ap = FindAp(sim, true);
  ASSERT_GE(dfs_ap, 0);
  RangeRequest request;
  request.targets.push_back(Target(sim, dfs_ap, 1));
  RangeTarget unknown = Target(sim, 0, 0);
  unknown.bssid = *ParseMac("02:00:00:00:00:01");
  request.targets.push_back(unknown);
  RangeTarget wrong_channel = Target(sim, 0, 0);
  wrong_channel.freq_mhz = wrong_channel.freq_mhz == 2412 ? 2437 : 2412;
  request.targets.push_back(wrong_channel);
  RangeTarget odd_bandwidth = Target(sim, 0, 1);
  odd_bandwidth.bw_mhz = 160;
  request.targets.push_back(odd_bandwidth);
  const RangeEvent event = RangeNow(sim, request, 1.0);
  ASSERT_EQ(event.results.size(), 4u);
  EXPECT_EQ(event.results[0].status, RangeStatus::kFailed);
  EXPECT_NE(event.results[0].reason.find("DFS"), std::string::npos);
  EXPECT_EQ(event.results[1].status, RangeStatus::kFailed);
  EXPECT_NE(event.results[1].reason.find("unknown"), std::string::npos);
  EXPECT_EQ(event.results[2].status, RangeStatus::kNoResponse);
  EXPECT_EQ(event.results[3].status, RangeStatus::kFailed);
}

TEST(SimRadioTest, BadRequestsAreRejectedWhole) {
  SimRadio sim(MakeBoxStore(), {});
  RangeRequest empty;
  EXPECT_EQ(sim.StartRanging(empty, 0.0).error().code, ErrorCode::kInvalidArgument);
  RangeRequest too_many;
  for (int i = 0; i < 11; ++i) too_many.targets.push_back(Target(sim, i, 0));
  EXPECT_EQ(sim.StartRanging(too_many, 0.0).error().code, ErrorCode::kInvalidArgument);
  RangeRequest bad_burst;
  bad_burst.targets.push_back(Target(sim, 0, 0));
  bad_burst.burst_size = 0;
  EXPECT_EQ(sim.StartRanging(bad_burst, 0.0).error().code, ErrorCode::kInvalidArgument);
  EXPECT_FALSE(sim.RangingInFlight());
}

TEST(SimRadioTest, NearbyApsAnswerWithOffsetRangesForTheWalkersPosition) {
  SimRadio sim(MakeBoxStore(), {});
  int answered = 0, tried = 0;
  double now_s = 0.0;
  for (int rep = 0; rep < 200; ++rep, now_s += 0.25) {
    const auto truth = sim.TruthAt(now_s);
    ASSERT_TRUE(truth.has_value());
    // The nearest AP whose 5 GHz radio is not on DFS.
    const Scenario& scenario = sim.world().scenario();
    int best = -1;
    double best_m = INFINITY;
    for (size_t ap = 0; ap < scenario.aps.size(); ++ap) {
      if (IsDfs(*SubBandFromFrequency(scenario.aps[ap].radios[1].freq_mhz))) continue;
      const double d =
          (scenario.site.aps[ap].position.head<2>() - truth->position.head<2>()).norm();
      if (d < best_m) {
        best_m = d;
        best = static_cast<int>(ap);
      }
    }
    RangeRequest request;
    request.targets = {Target(sim, best, 1)};
    const RangeEvent event = RangeNow(sim, request, now_s);
    const RangeResult& result = event.results[0];
    ++tried;
    if (result.status != RangeStatus::kSuccess) continue;
    ++answered;
    const Eigen::Vector3d ap_position = scenario.site.aps[best].position;
    const double x_m = (ap_position - sim.TruthAt(event.t_s)->position).norm();
    const double y_m = result.dist_m - sim.world().OffsetM(best, 1, RangingMode::kOneSided);
    EXPECT_GT(y_m, 0.96 * x_m - 6.0);
    EXPECT_LT(y_m, 3.5 * x_m + 6.0);
    EXPECT_EQ(result.attempts, 2);
  }
  EXPECT_GT(answered, tried * 9 / 10);
}

TEST(SimRadioTest, BssidsOfOneRadioInOneRequestRangeWithinAFewCentimetres) {
  SimRadio sim(MakeBoxStore(), {});
  int compared = 0;
  for (int rep = 0; rep < 40; ++rep) {
    RangeRequest request;
    request.targets = {Target(sim, 0, 1, 0), Target(sim, 0, 1, 1), Target(sim, 0, 1, 2)};
    const RangeEvent event = RangeNow(sim, request, rep * 0.25);
    if (event.results[0].status != RangeStatus::kSuccess) continue;
    ++compared;
    for (const RangeResult& result : event.results) {
      ASSERT_EQ(result.status, RangeStatus::kSuccess);
      EXPECT_NEAR(result.dist_m, event.results[0].dist_m, 0.15);
      EXPECT_EQ(result.successes, event.results[0].successes);
    }
  }
  EXPECT_GT(compared, 20);
}

TEST(SimRadioTest, ScansAreDueTwoAndAHalfToThreeAndAHalfSecondsLater) {
  SimRadio sim(MakeBoxStore(), {});
  double now_s = 100.0;
  for (int rep = 0; rep < 10; ++rep) {
    ASSERT_TRUE(sim.StartScan(now_s).has_value());
    EXPECT_EQ(sim.StartScan(now_s).error().code, ErrorCode::kBusy);
    const double due_s = *sim.NextEventTime();
    EXPECT_GE(due_s - now_s, 2.5);
    EXPECT_LE(due_s - now_s, 3.5);
    auto events = sim.Poll(due_s);
    ASSERT_EQ(events.size(), 1u);
    const ScanEvent& scan = std::get<ScanEvent>(events[0]);
    EXPECT_DOUBLE_EQ(scan.t_s, due_s);
    EXPECT_GT(scan.bss.size(), 20u);
    now_s = due_s;
  }
}

TEST(SimRadioTest, PollReturnsDueEventsInTimeOrder) {
  SimRadio sim(MakeBoxStore(), {});
  ASSERT_TRUE(sim.StartScan(0.0).has_value());
  const double scan_due_s = *sim.NextEventTime();
  RangeRequest request;
  request.targets = {Target(sim, 0, 0)};
  ASSERT_TRUE(sim.StartRanging(request, scan_due_s - 0.01).has_value());
  EXPECT_DOUBLE_EQ(*sim.NextEventTime(), scan_due_s);
  auto events = sim.Poll(scan_due_s + 1.0);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_TRUE(std::holds_alternative<ScanEvent>(events[0]));
  EXPECT_TRUE(std::holds_alternative<RangeEvent>(events[1]));
}

TEST(SimRadioTest, TwoSidedRequestsFailWhenApsAreNotResponders) {
  SimRadioOptions options;
  options.ftm_responders = false;
  SimRadio legacy(MakeBoxStore(), options);
  RangeRequest request;
  request.targets = {Target(legacy, 0, 0, 0, RangingMode::kTwoSided)};
  EXPECT_EQ(RangeNow(legacy, request, 0.0).results[0].status, RangeStatus::kFailed);
  SimRadio responders(MakeBoxStore(), {});
  request.targets = {Target(responders, 0, 0, 0, RangingMode::kTwoSided)};
  const RangeResult result = RangeNow(responders, request, 0.0).results[0];
  EXPECT_NE(result.status, RangeStatus::kFailed);
  EXPECT_EQ(result.mode, RangingMode::kTwoSided);
}

TEST(SimRadioTest, RunsForeverAndRemembersAnHourOfTruth) {
  SimRadioOptions options;
  options.start_time_s = 500.0;
  SimRadio sim(MakeBoxStore(), options);
  // Before the start the walker waits at its first node.
  EXPECT_EQ(sim.TruthAt(0.0)->position, sim.TruthAt(500.0)->position);
  double previous_s = 500.0;
  Eigen::Vector3d previous = sim.TruthAt(previous_s)->position;
  for (double t_s = 600.0; t_s < 12.0 * 3600.0; t_s += 600.0) {
    sim.Poll(t_s);
    const Eigen::Vector3d here = sim.TruthAt(t_s)->position;
    EXPECT_LE((here - previous).norm(), 1.15 * (t_s - previous_s));
    EXPECT_DOUBLE_EQ(here.z(), 1.2);
    previous = here;
    previous_s = t_s;
  }
  EXPECT_FALSE(sim.Finished());
  EXPECT_TRUE(sim.TruthAt(previous_s - 1800.0).has_value());
  EXPECT_FALSE(sim.TruthAt(previous_s - 7200.0).has_value());
  // Still ranging half a day later.
  RangeRequest request;
  for (int ap = 0; ap < 10; ++ap) request.targets.push_back(Target(sim, ap, 0));
  const RangeEvent event = RangeNow(sim, request, previous_s);
  int answered = 0;
  for (const RangeResult& result : event.results)
    answered += result.status == RangeStatus::kSuccess;
  EXPECT_GE(answered, 5);
}

TEST(SimRadioTest, DeterministicForASeedAndCallSequence) {
  auto run = [](uint64_t seed) {
    SimRadioOptions options;
    options.seed = seed;
    SimRadio sim(MakeBoxStore(), options);
    std::vector<double> values;
    double now_s = 0.0;
    EXPECT_TRUE(sim.StartScan(now_s).has_value());
    for (int rep = 0; rep < 40; ++rep, now_s += 0.25) {
      RangeRequest request;
      for (int ap = 0; ap < 8; ++ap) request.targets.push_back(Target(sim, ap, rep % 2));
      EXPECT_TRUE(sim.StartRanging(request, now_s).has_value());
      for (const RadioEvent& event : sim.Poll(now_s + 0.24)) {
        if (const auto* range = std::get_if<RangeEvent>(&event)) {
          values.push_back(range->t_s);
          for (const RangeResult& r : range->results) values.push_back(r.dist_m);
        } else {
          for (const ScanBss& bss : std::get<ScanEvent>(event).bss)
            values.push_back(bss.signal_dbm);
        }
      }
    }
    return values;
  };
  const auto a = run(1);
  EXPECT_EQ(a, run(1));
  EXPECT_NE(a, run(2));
  EXPECT_GT(a.size(), 300u);
}

TEST(SimRadioTest, MakeSimRadioBuildsNamedScenarios) {
  auto hotel = MakeSimRadio("hotel", {}, {});
  ASSERT_TRUE(hotel.has_value());
  EXPECT_EQ((*hotel)->world().scenario().name, "hotel");
  EXPECT_FALSE(MakeSimRadio("castle", {}, {}).has_value());
}

}  // namespace
}  // namespace rttloc::core
