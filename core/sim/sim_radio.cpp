#include "core/sim/sim_radio.h"

#include <algorithm>
#include <map>
#include <tuple>

#include "core/band.h"

namespace rttloc::core {
namespace {

constexpr int kMaxPeers = 10;
constexpr double kRangingBaseS = 0.002;

bool SupportedBandwidth(int bw_mhz) { return bw_mhz == 20 || bw_mhz == 40 || bw_mhz == 80; }

}  // namespace

SimRadio::SimRadio(Scenario scenario, const SimRadioOptions& options)
    : world_(std::move(scenario), options.seed),
      options_(options),
      walker_(world_.scenario().walk_graph, world_.scenario().walker,
              MixSeed(MixSeed(options.seed, static_cast<uint64_t>(options.walk)), 1),
              options.start_time_s),
      range_rng_(MixSeed(MixSeed(options.seed, static_cast<uint64_t>(options.walk)), 12)),
      scan_rng_(MixSeed(MixSeed(options.seed, static_cast<uint64_t>(options.walk)), 13)) {}

RadioCapabilities SimRadio::Capabilities() const {
  RadioCapabilities capabilities;
  capabilities.max_peers = kMaxPeers;
  capabilities.can_range_dfs = false;
  capabilities.one_sided = true;
  capabilities.two_sided = true;
  capabilities.bandwidths_mhz = {20, 40, 80};
  return capabilities;
}

RangeResult SimRadio::ResultTemplate(const RangeTarget& target) const {
  RangeResult result;
  result.bssid = target.bssid;
  result.mode = target.mode;
  result.freq_mhz = target.freq_mhz;
  result.bw_mhz = target.bw_mhz;
  return result;
}

Result<void> SimRadio::StartRanging(const RangeRequest& request, double now_s) {
  if (pending_range_) return MakeError(ErrorCode::kBusy, "a ranging request is in flight");
  if (request.targets.empty()) return MakeError(ErrorCode::kInvalidArgument, "no targets");
  if (request.targets.size() > static_cast<size_t>(kMaxPeers)) {
    return MakeError(ErrorCode::kInvalidArgument, std::to_string(request.targets.size()) +
                                                      " targets: at most " +
                                                      std::to_string(kMaxPeers) + " per request");
  }
  if (request.burst_size < 1 || request.burst_size > 31) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "burst size " + std::to_string(request.burst_size) + ": want 1..31");
  }
  double latency_s = kRangingBaseS;
  for (size_t i = 0; i < request.targets.size(); ++i) latency_s += range_rng_.Uniform(0.015, 0.025);
  RangeEvent event;
  event.t_s = now_s + latency_s;
  const Eigen::Vector2d xy = walker_.PositionAt(event.t_s);
  // BSSIDs of one radio ranged in one request share its burst (same radio, same channel).
  std::map<std::tuple<int, int, RangingMode, int>, BurstOutcome> bursts;
  for (const RangeTarget& target : request.targets) {
    RangeResult result = ResultTemplate(target);
    const auto ref = world_.FindBssid(target.bssid);
    if (!ref) {
      result.status = RangeStatus::kFailed;
      result.reason = "unknown BSSID";
      event.results.push_back(std::move(result));
      continue;
    }
    const ApRadio& radio = world_.RadioOf(*ref);
    const auto sub_band = SubBandFromFrequency(radio.freq_mhz);
    if (sub_band && IsDfs(*sub_band)) {
      result.status = RangeStatus::kFailed;
      result.reason = "DFS channel: the initiator cannot range on DFS";
      event.results.push_back(std::move(result));
      continue;
    }
    if (!SupportedBandwidth(target.bw_mhz)) {
      result.status = RangeStatus::kFailed;
      result.reason = "unsupported bandwidth " + std::to_string(target.bw_mhz) + " MHz";
      event.results.push_back(std::move(result));
      continue;
    }
    if (target.mode == RangingMode::kTwoSided && !options_.ftm_responders) {
      result.status = RangeStatus::kFailed;
      result.reason = "AP is not an FTM responder";
      event.results.push_back(std::move(result));
      continue;
    }
    result.attempts = request.burst_size;
    if (target.freq_mhz != radio.freq_mhz) {
      result.status = RangeStatus::kNoResponse;  // nobody answers on that channel
      event.results.push_back(std::move(result));
      continue;
    }
    const int bw_mhz = std::min(target.bw_mhz, radio.bw_mhz);
    const auto key = std::make_tuple(ref->ap, ref->radio, target.mode, bw_mhz);
    auto it = bursts.find(key);
    if (it == bursts.end()) {
      const LinkState link = world_.Link(ref->ap, ref->radio, xy);
      it =
          bursts
              .emplace(key, world_.Burst(link, target.mode, bw_mhz, request.burst_size, range_rng_))
              .first;
    }
    event.results.push_back(world_.ResultFor(*ref, it->second, target.mode, bw_mhz, range_rng_));
  }
  pending_range_ = std::move(event);
  return Ok();
}

Result<void> SimRadio::StartScan(double now_s) {
  if (pending_scan_) return MakeError(ErrorCode::kBusy, "a scan is in progress");
  ScanEvent scan;
  scan.t_s = now_s + scan_rng_.Uniform(2.5, 3.5);
  scan.bss = world_.Scan(walker_.PositionAt(scan.t_s), options_.ftm_responders, scan_rng_);
  pending_scan_ = std::move(scan);
  return Ok();
}

std::optional<double> SimRadio::NextEventTime() const {
  std::optional<double> next;
  if (pending_range_) next = pending_range_->t_s;
  if (pending_scan_ && (!next || pending_scan_->t_s < *next)) next = pending_scan_->t_s;
  return next;
}

std::vector<RadioEvent> SimRadio::Poll(double now_s) {
  std::vector<RadioEvent> events;
  const bool range_due = pending_range_ && pending_range_->t_s <= now_s;
  const bool scan_due = pending_scan_ && pending_scan_->t_s <= now_s;
  const bool scan_first = scan_due && (!range_due || pending_scan_->t_s < pending_range_->t_s);
  if (scan_first) {
    events.emplace_back(std::move(*pending_scan_));
    pending_scan_.reset();
  }
  if (range_due) {
    events.emplace_back(std::move(*pending_range_));
    pending_range_.reset();
  }
  if (scan_due && !scan_first) {
    events.emplace_back(std::move(*pending_scan_));
    pending_scan_.reset();
  }
  walker_.ForgetBefore(now_s - options_.history_s);
  return events;
}

std::optional<TruthEvent> SimRadio::TruthAt(double t_s) const {
  if (t_s >= options_.start_time_s && t_s < walker_.EarliestKnownS()) return std::nullopt;
  const Eigen::Vector2d xy = walker_.PositionAt(t_s);
  TruthEvent truth;
  truth.t_s = t_s;
  truth.position = {xy.x(), xy.y(), world_.scenario().device_height_m};
  truth.level = world_.scenario().level;
  truth.has_z = true;
  return truth;
}

Result<std::unique_ptr<SimRadio>> MakeSimRadio(std::string_view scenario,
                                               const ScenarioOptions& scenario_options,
                                               const SimRadioOptions& options) {
  RTTLOC_ASSIGN_OR_RETURN(Scenario built, MakeScenario(scenario, scenario_options));
  if (options.walk < 1) return MakeError(ErrorCode::kInvalidArgument, "walk: want 1 or more");
  return std::make_unique<SimRadio>(std::move(built), options);
}

}  // namespace rttloc::core
