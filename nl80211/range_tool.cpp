#include "nl80211/range_tool.h"

#include <poll.h>
#include <time.h>

#include <cerrno>
#include <cmath>
#include <cstdio>

namespace rttloc::nl80211 {

using core::ErrorCode;
using core::MakeError;

double BoottimeSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_BOOTTIME, &ts);
  return static_cast<double>(ts.tv_sec) + ts.tv_nsec * 1e-9;
}

std::vector<core::RadioEvent> RunUntil(
    Nl80211Radio& radio, double timeout_s,
    const std::function<bool(const std::vector<core::RadioEvent>&)>& done) {
  std::vector<core::RadioEvent> seen;
  const double end_s = BoottimeSeconds() + timeout_s;
  for (;;) {
    for (core::RadioEvent& e : radio.Poll(BoottimeSeconds())) seen.push_back(std::move(e));
    if (done(seen)) break;
    const double now = BoottimeSeconds();
    if (now >= end_s) break;
    double wait_s = end_s - now;
    if (auto next = radio.NextEventTime()) wait_s = std::min(wait_s, std::max(0.0, *next - now));
    std::vector<pollfd> fds;
    for (int fd : radio.Fds()) fds.push_back({fd, POLLIN, 0});
    poll(fds.data(), fds.size(), static_cast<int>(std::ceil(std::min(wait_s, 0.5) * 1000)));
  }
  return seen;
}

bool WaitForDevice(Nl80211Radio& radio, double timeout_s) {
  RunUntil(radio, timeout_s, [&](const auto&) {
    const auto health = radio.Health();
    return health.availability != core::RadioAvailability::kNoDevice ||
           health.reason != "looking for a Wi-Fi device";
  });
  return radio.Interface().has_value();
}

core::Result<core::ScanEvent> ScanOnce(Nl80211Radio& radio, double timeout_s) {
  RTTLOC_RETURN_IF_ERROR(radio.StartScan(BoottimeSeconds()));
  // Done at the results, or when the radio dropped the scan (the kernel refused TRIGGER_SCAN).
  auto events = RunUntil(radio, timeout_s, [&](const auto& seen) {
    for (const auto& e : seen) {
      if (std::holds_alternative<core::ScanEvent>(e)) return true;
    }
    return !radio.ScanPending();
  });
  for (auto& e : events) {
    if (auto* scan = std::get_if<core::ScanEvent>(&e)) return *scan;
  }
  if (!radio.ScanPending()) {
    return MakeError(ErrorCode::kKernel, radio.LastError(), radio.LastRefusalErrno());
  }
  return MakeError(ErrorCode::kIo,
                   "no scan results within the timeout" +
                       (radio.LastError().empty() ? std::string() : ": " + radio.LastError()));
}

namespace {
core::Result<core::RangeEvent> WaitRange(Nl80211Radio& radio, double timeout_s) {
  auto events = RunUntil(radio, timeout_s, [](const auto& seen) {
    for (const auto& e : seen) {
      if (std::holds_alternative<core::RangeEvent>(e)) return true;
    }
    return false;
  });
  for (auto& e : events) {
    if (auto* range = std::get_if<core::RangeEvent>(&e)) return *range;
  }
  return MakeError(ErrorCode::kIo, "no ranging results within the timeout");
}
}  // namespace

core::Result<core::RangeEvent> RangeOnce(Nl80211Radio& radio, const core::RangeRequest& request,
                                         double timeout_s) {
  RTTLOC_RETURN_IF_ERROR(radio.StartRanging(request, BoottimeSeconds()));
  return WaitRange(radio, timeout_s);
}

core::Result<core::RangeEvent> RawRangeOnce(Nl80211Radio& radio, const PmsrStartRequest& request,
                                            double timeout_s) {
  RTTLOC_RETURN_IF_ERROR(radio.StartRawMeasurement(request, BoottimeSeconds()));
  return WaitRange(radio, timeout_s);
}

std::string FormatRangeEvent(const core::RangeEvent& event) {
  std::string out;
  char line[512];
  for (const core::RangeResult& r : event.results) {
    std::snprintf(line, sizeof(line), "Peer %s: status=%s @%.6f s [boottime]%s%s\n",
                  r.bssid.ToString().c_str(), std::string(core::RangeStatusName(r.status)).c_str(),
                  event.t_s, r.reason.empty() ? "" : " reason: ", r.reason.c_str());
    out += line;
    std::snprintf(line, sizeof(line),
                  "    freq %d MHz, bw %d MHz, mode %s, attempts %d, successes %d", r.freq_mhz,
                  r.bw_mhz, std::string(core::RangingModeName(r.mode)).c_str(), r.attempts,
                  r.successes);
    out += line;
    if (r.status == core::RangeStatus::kSuccess) {
      std::snprintf(line, sizeof(line), ", distance %.3f m", r.dist_m);
      out += line;
      if (r.dist_sd_m) {
        std::snprintf(line, sizeof(line), " (sd %.3f m)", *r.dist_sd_m);
        out += line;
      }
    }
    if (r.rssi_dbm) {
      std::snprintf(line, sizeof(line), ", rssi %.1f dBm", *r.rssi_dbm);
      out += line;
    }
    out += "\n";
  }
  return out;
}

std::string FormatDevice(const Nl80211Radio& radio) {
  std::string out;
  char line[512];
  for (const core::DeviceInfo& d : radio.Devices()) {
    std::string bws;
    for (const std::string& b : d.bandwidths) bws += (bws.empty() ? "" : ",") + b;
    std::snprintf(line, sizeof(line),
                  "device %s ifindex %d address %s wiphy %u ftm_initiator %s max_peers %u "
                  "bandwidths %s state %s\n",
                  d.name.c_str(), d.ifindex, d.address.ToString().c_str(), d.wiphy,
                  d.ftm_initiator ? "yes" : "no", d.max_peers, bws.empty() ? "-" : bws.c_str(),
                  std::string(core::DeviceStateName(d.state)).c_str());
    out += line;
  }
  const core::RadioHealth health = radio.Health();
  const char* availability =
      health.availability == core::RadioAvailability::kAvailable     ? "available"
      : health.availability == core::RadioAvailability::kUnsupported ? "unsupported"
                                                                     : "no-device";
  std::snprintf(line, sizeof(line), "health %s%s%s\n", availability,
                health.reason.empty() ? "" : ": ", health.reason.c_str());
  out += line;
  if (auto caps = radio.FtmCaps()) {
    std::snprintf(
        line, sizeof(line),
        "ftm max_peers %u asap %d non_asap %d lci %d civic %d tb %d ntb %d preambles 0x%x "
        "bandwidths 0x%x "
        "max_bursts_exp %s max_ftms_per_burst %s\n",
        caps->max_peers, caps->asap, caps->non_asap, caps->request_lci, caps->request_civic,
        caps->trigger_based, caps->non_trigger_based, caps->preambles, caps->bandwidths,
        caps->max_bursts_exponent ? std::to_string(*caps->max_bursts_exponent).c_str() : "any",
        caps->max_ftms_per_burst ? std::to_string(*caps->max_ftms_per_burst).c_str() : "any");
    out += line;
  }
  return out;
}

namespace {
int NeedsAdmin(const Nl80211Radio& radio, FILE* err) {
  std::fprintf(err,
               "rttlocctl range: needs CAP_NET_ADMIN (run as root): the kernel refused with "
               "EPERM (%s)\n",
               radio.LastError().c_str());
  return kRangeExitNeedsAdmin;
}
}  // namespace

int RangeCommand(const std::string& interface, const std::vector<std::string>& bssids,
                 int burst_size, FILE* out, FILE* err) {
  return RangeCommand(MakeNetlinkChannelFactory(), interface, bssids, burst_size, out, err);
}

int RangeCommand(std::unique_ptr<ChannelFactory> factory, const std::string& interface,
                 const std::vector<std::string>& bssids, int burst_size, FILE* out, FILE* err) {
  core::RangeRequest request;
  request.burst_size = burst_size;
  for (const std::string& text : bssids) {
    auto mac = core::ParseMac(text);
    if (!mac) {
      std::fprintf(err, "rttlocctl: %s\n", mac.error().message.c_str());
      return kRangeExitBadBssid;
    }
    request.targets.push_back({*mac, 0, 20, core::RangingMode::kTwoSided});
  }
  Nl80211Options options;
  options.interface = interface;
  Nl80211Radio radio(std::move(factory), options, BoottimeSeconds());
  if (!WaitForDevice(radio, 5.0)) {
    std::fprintf(err, "rttlocctl: %s\n", radio.Health().reason.c_str());
    return kRangeExitNoRequest;
  }
  const core::RadioHealth health = radio.Health();
  if (health.availability != core::RadioAvailability::kAvailable) {
    std::fprintf(err, "rttlocctl: %s\n", health.reason.c_str());
    return kRangeExitNoRequest;
  }
  // The scan gives each AP's channel (width and centre frequency for ranging above 20 MHz).
  if (auto scan = ScanOnce(radio, 20.0); !scan) {
    // TRIGGER_SCAN and PEER_MEASUREMENT_START need the same capability: no point ranging.
    if (scan.error().sys_errno == EPERM) return NeedsAdmin(radio, err);
    std::fprintf(err, "rttlocctl: scan: %s (ranging at 20 MHz on the frequencies given)\n",
                 scan.error().message.c_str());
  }
  auto range = RangeOnce(radio, request, 30.0);
  if (!range) {
    std::fprintf(err, "rttlocctl: %s\n", range.error().message.c_str());
    return kRangeExitNoRequest;
  }
  size_t measured = 0;
  for (const core::RangeResult& r : range->results) {
    if (r.status == core::RangeStatus::kSuccess) ++measured;
  }
  if (measured == 0 && radio.LastRefusalErrno() == EPERM) return NeedsAdmin(radio, err);
  std::fprintf(out, "Peer measurements on %s:\n%s", radio.Interface()->name.c_str(),
               FormatRangeEvent(*range).c_str());
  if (measured == 0) {
    std::fprintf(err, "rttlocctl range: no peer was measured (%zu asked)\n", range->results.size());
    return kRangeExitAllFailed;
  }
  return kRangeExitMeasured;
}

}  // namespace rttloc::nl80211
