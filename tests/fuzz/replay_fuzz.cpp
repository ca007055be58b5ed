// Replay files: any input parses or is refused; one that parses, spans at most a minute and names
// the simulated box store's BSSIDs, runs through the pipeline on that site (what `rttloc evaluate`
// and rttlocd's replay backend do with it) without a crash, a NaN fix or a fix outside the site.
#include <cmath>

#include "core/replay.h"
#include "core/replay_session.h"
#include "core/sim/scenario.h"
#include "tests/fuzz/fuzz.h"

namespace {

const rttloc::core::Site& BoxStore() {
  static const rttloc::core::Site site = [] {
    auto scenario = rttloc::core::MakeScenario("boxstore");
    if (!scenario) rttloc::fuzz::Fail("the box store builds", scenario.error().ToString());
    return scenario->site;
  }();
  return site;
}

constexpr double kMaxSpanS = 60.0;
constexpr size_t kMaxEvents = 400;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rttloc::core;
  auto replay = ParseReplay(rttloc::fuzz::AsText(data, size), "fuzz.replay.jsonl");
  if (!replay) return 0;
  rttloc::fuzz::ExpectRoundTrip(
      "a written replay reads back the same", *replay,
      [](const std::string& text) { return ParseReplay(text, "written.replay.jsonl"); },
      ReplayToText);

  if (replay->scans.size() + replay->ranges.size() > kMaxEvents) return 0;
  double first_s = INFINITY, last_s = -INFINITY;
  for (const ScanEvent& e : replay->scans)
    first_s = std::min(first_s, e.t_s), last_s = std::max(last_s, e.t_s);
  for (const RangeEvent& e : replay->ranges)
    first_s = std::min(first_s, e.t_s), last_s = std::max(last_s, e.t_s);
  if (!(last_s - first_s <= kMaxSpanS)) return 0;
  auto session =
      ReplaySession::Create(BoxStore(), std::move(*replay), PipelineOptions{}, LocatorOptions{});
  if (!session) return 0;
  (*session)->RunToEnd();
  const Site& site = BoxStore();
  for (const ScoredFix& scored : (*session)->fixes()) {
    const Fix& fix = scored.fix;
    if (!std::isfinite(fix.position_m.x()) || !std::isfinite(fix.position_m.y()) ||
        !std::isfinite(fix.accuracy_m)) {
      rttloc::fuzz::Fail("a fix is finite", std::to_string(fix.t_s));
    }
    if (fix.position_m.x() < site.bounds_min.x() - 1e-6 ||
        fix.position_m.x() > site.bounds_max.x() + 1e-6 ||
        fix.position_m.y() < site.bounds_min.y() - 1e-6 ||
        fix.position_m.y() > site.bounds_max.y() + 1e-6) {
      rttloc::fuzz::Fail("a fix is inside the site", std::to_string(fix.t_s));
    }
  }
  return 0;
}
