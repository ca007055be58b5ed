// The kernel test's probe: drives the nl80211 backend inside the qemu guest and prints what it
// sees, one greppable line per fact. `locate` runs the whole pipeline (core::Locator) on the
// backend, as rttlocd does, and compares its fixes with the hwsim medium's truth log.
#include <poll.h>
#include <signal.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "core/locator.h"
#include "core/pipeline.h"
#include "core/site.h"
#include "nl80211/nl80211_radio.h"
#include "nl80211/range_tool.h"

namespace {

using namespace rttloc;

volatile sig_atomic_t g_stop = 0;

int Usage() {
  std::fprintf(stderr,
               "usage: rttloc-kprobe [--iface NAME] device | scan | range BSSID... |\n"
               "       raw BSSID FREQ_MHZ WIDTH_MHZ [CF1_MHZ] | locate SITE SECONDS [TRUTH_LOG]\n");
  return 2;
}

void PrintScan(const core::ScanEvent& scan) {
  for (const core::ScanBss& b : scan.bss) {
    std::printf("bss %s freq %d signal %.1f bw %d ftm %d ssid %s\n", b.bssid.ToString().c_str(),
                b.freq_mhz, b.signal_dbm, b.bw_mhz, b.ftm_responder ? 1 : 0, b.ssid.c_str());
  }
}

// Truth lines of the medium: "truth <boottime s> <x> <y> <z>".
std::vector<std::pair<double, Eigen::Vector3d>> ReadTruth(const std::string& path) {
  std::vector<std::pair<double, Eigen::Vector3d>> truth;
  std::ifstream in(path);
  std::string word;
  double t, x, y, z;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    if (s >> word && word == "truth" && s >> t >> x >> y >> z) truth.push_back({t, {x, y, z}});
  }
  return truth;
}

int Locate(nl80211::Nl80211Radio& radio, const std::string& site_path, double seconds,
           const std::string& truth_path) {
  auto site = core::LoadSite(site_path);
  if (!site) {
    std::printf("error %s\n", site.error().ToString().c_str());
    return 1;
  }
  core::PipelineOptions options;
  options.ftm = core::FtmUse::kYes;  // the kernel's ranging path, not positions from scan levels
  auto pipeline = core::Pipeline::Create(*site, options);
  if (!pipeline) {
    std::printf("error %s\n", pipeline.error().ToString().c_str());
    return 1;
  }
  core::LocatorOptions locator_options;
  core::Locator locator(**pipeline, radio, locator_options);
  std::string last_health, last_error;
  std::vector<core::Fix> fixes;
  const double end = nl80211::BoottimeSeconds() + seconds;
  while (!g_stop && nl80211::BoottimeSeconds() < end) {
    const double now = nl80211::BoottimeSeconds();
    core::LocatorStep step = locator.Advance(now);
    for (const core::Fix& fix : step.fixes) {
      std::printf("fix %.3f %.2f %.2f acc %.2f used %zu\n", fix.t_s, fix.position_m.x(),
                  fix.position_m.y(), fix.accuracy_m, fix.used.size());
      fixes.push_back(fix);
    }
    for (const core::Error& e : step.errors) std::printf("refused %s\n", e.message.c_str());
    std::string health = nl80211::FormatDevice(radio);
    // Ranging and idle alternate every request: report the other changes.
    for (size_t at; (at = health.find(" state ranging")) != std::string::npos;)
      health.replace(at, 14, " state idle");
    if (health != last_health) {
      std::printf("state t=%.3f\n%s", now, health.c_str());
      last_health = health;
    }
    if (radio.LastError() != last_error) {
      last_error = radio.LastError();
      std::printf("last_error t=%.3f %s\n", now, last_error.c_str());
    }
    std::fflush(stdout);
    double wait_s = 0.25;
    if (auto next = locator.NextWakeup())
      wait_s = std::clamp(*next - nl80211::BoottimeSeconds(), 0.0, 0.25);
    std::vector<pollfd> fds;
    for (int fd : radio.Fds()) fds.push_back({fd, POLLIN, 0});
    if (poll(fds.data(), fds.size(), static_cast<int>(wait_s * 1000)) > 0) {
      radio.OnReadable(fds[0].fd, nl80211::BoottimeSeconds());
    }
  }
  const auto& c = radio.counters();
  std::printf(
      "counters scans %d measurements %d timeouts %d start_busy %d start_errors %d device_lost %d "
      "parse_errors %d\n",
      c.scans, c.measurements, c.measurement_timeouts, c.start_busy, c.start_errors, c.device_lost,
      c.parse_errors);
  if (!truth_path.empty()) {
    auto truth = ReadTruth(truth_path);
    int compared = 0;
    double last_err = -1, max_err = -1;
    for (const core::Fix& fix : fixes) {
      // The truth entry closest in time to the fix (the medium logs one per measurement).
      const std::pair<double, Eigen::Vector3d>* best = nullptr;
      for (const auto& entry : truth) {
        if (!best || std::abs(entry.first - fix.t_s) < std::abs(best->first - fix.t_s))
          best = &entry;
      }
      if (!best || std::abs(best->first - fix.t_s) > 1.0) continue;
      const double err = (fix.position_m - best->second.head<2>()).norm();
      std::printf("error %.3f %.2f\n", fix.t_s, err);
      last_err = err;
      max_err = std::max(max_err, err);
      ++compared;
    }
    std::printf("compared %d last_error_m %.2f max_error_m %.2f\n", compared, last_err, max_err);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  signal(SIGTERM, [](int) { g_stop = 1; });
  signal(SIGINT, [](int) { g_stop = 1; });
  setvbuf(stdout, nullptr, _IOLBF, 0);
  std::vector<std::string> args(argv + 1, argv + argc);
  nl80211::Nl80211Options options;
  if (args.size() >= 2 && args[0] == "--iface") {
    options.interface = args[1];
    args.erase(args.begin(), args.begin() + 2);
  }
  if (args.empty()) return Usage();
  nl80211::Nl80211Radio radio(nl80211::MakeNetlinkChannelFactory(), options,
                              nl80211::BoottimeSeconds());
  nl80211::WaitForDevice(radio, 5.0);
  std::printf("%s", nl80211::FormatDevice(radio).c_str());
  const std::string& cmd = args[0];
  if (cmd == "device") return 0;
  if (cmd == "scan" || cmd == "range") {
    auto scan = nl80211::ScanOnce(radio, 20.0);
    if (!scan) {
      std::printf("error %s\n", scan.error().message.c_str());
      return 1;
    }
    if (cmd == "scan") {
      PrintScan(*scan);
      return 0;
    }
    core::RangeRequest request;
    request.burst_size = 2;
    for (size_t i = 1; i < args.size(); ++i) {
      auto mac = core::ParseMac(args[i]);
      if (!mac) return Usage();
      request.targets.push_back({*mac, 0, 20, core::RangingMode::kTwoSided});
    }
    auto range = nl80211::RangeOnce(radio, request, 15.0);
    if (!range) {
      std::printf("error %s\n", range.error().message.c_str());
      return 1;
    }
    std::printf("%s", nl80211::FormatRangeEvent(*range).c_str());
    return 0;
  }
  if (cmd == "raw" && args.size() >= 4) {
    nl80211::PmsrStartRequest request;
    nl80211::FtmPeerRequest peer;
    auto mac = core::ParseMac(args[1]);
    if (!mac) return Usage();
    peer.addr = *mac;
    peer.freq_mhz = std::atoi(args[2].c_str());
    const int width = std::atoi(args[3].c_str());
    peer.width = width == 40   ? nl80211::ChanWidth::k40
                 : width == 80 ? nl80211::ChanWidth::k80
                               : nl80211::ChanWidth::k20;
    peer.preamble = width == 80 ? nl80211::Preamble::kVht : nl80211::Preamble::kHt;
    if (args.size() >= 5) peer.center_freq1_mhz = std::atoi(args[4].c_str());
    peer.ftms_per_burst = 2;
    request.peers = {peer};
    request.timeout_ms = 2000;
    auto range = nl80211::RawRangeOnce(radio, request, 10.0);
    if (!range) {
      std::printf("error %s\n", range.error().message.c_str());
      return 1;
    }
    std::printf("%s", nl80211::FormatRangeEvent(*range).c_str());
    std::printf("last_error %s\n", radio.LastError().c_str());
    return 0;
  }
  if (cmd == "locate" && args.size() >= 3) {
    return Locate(radio, args[1], std::atof(args[2].c_str()), args.size() >= 4 ? args[3] : "");
  }
  return Usage();
}
