// The nl80211 backend: a core::DeviceRadio over real Wi-Fi devices. It finds the station
// interface and its wiphy (split wiphy dump, FTM capability), scans (TRIGGER_SCAN, the "scan"
// group's events, the GET_SCAN dump), and ranges (PEER_MEASUREMENT_START on a socket of its own
// per session, results until COMPLETE matched by cookie, an own watchdog on top of the kernel's
// TIMEOUT). A radio queue runs one scan or one measurement at a time, so they never overlap; EBUSY
// and aborted scans back off; a device that goes away or down is reported and re-probed until it
// returns. Passive: the host watches Fds(), calls OnReadable and Poll, and wakes at NextEventTime.
// Time is CLOCK_BOOTTIME in seconds, the clock of HOST_TIME and LAST_SEEN_BOOTTIME.
#ifndef RTTLOC_NL80211_NL80211_RADIO_H_
#define RTTLOC_NL80211_NL80211_RADIO_H_

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/device.h"
#include "core/radio.h"
#include "nl80211/codec.h"
#include "nl80211/ftm_planner.h"
#include "nl80211/transport.h"

namespace rttloc::nl80211 {

struct Nl80211Options {
  std::string interface;            // empty: the first station interface, an FTM initiator if any
  bool active_scan = true;          // probe with the wildcard SSID
  std::vector<int> scan_freqs_mhz;  // empty: every allowed channel
  double scan_timeout_s = 15.0;     // trigger to results; then the cache is dumped anyway
  double busy_backoff_s = 0.25;     // first wait after EBUSY (doubles)
  int busy_attempts = 4;            // STARTs tried before a batch fails as busy
  double reprobe_interval_s = 2.0;  // while the device is missing or down
  double watchdog_margin_s = 1.0;   // on top of the kernel TIMEOUT before we abort
  std::optional<uint32_t> timeout_ms;  // NL80211_ATTR_TIMEOUT; nullopt = BatchTimeoutMs(peers)
  BackoffOptions backoff;
};

struct Nl80211Counters {
  int scans = 0;
  int scans_aborted = 0;
  int scan_busy = 0;
  int measurements = 0;
  int measurement_timeouts = 0;
  int start_busy = 0;
  int start_errors = 0;
  int parse_errors = 0;
  int device_lost = 0;
};

class Nl80211Radio final : public core::DeviceRadio {
 public:
  Nl80211Radio(std::unique_ptr<ChannelFactory> factory, Nl80211Options options, double now_s);
  ~Nl80211Radio() override;

  // core::Radio
  core::RadioCapabilities Capabilities() const override;
  core::Result<void> StartRanging(const core::RangeRequest& request, double now_s) override;
  core::Result<void> StartScan(double now_s) override;
  bool RangingInFlight() const override;
  std::optional<double> NextEventTime() const override;
  std::vector<core::RadioEvent> Poll(double now_s) override;
  bool Finished() const override { return false; }

  // core::DeviceRadio. Fds() is one epoll descriptor over all sockets, stable for the radio's life.
  std::vector<int> Fds() const override;
  void OnReadable(int fd, double now_s) override;
  std::vector<core::DeviceInfo> Devices() const override;
  core::RadioHealth Health() const override;
  std::optional<core::DeviceIdentity> Identity() const override;

  // For tools, logs and tests.
  const std::optional<InterfaceInfo>& Interface() const { return iface_; }
  std::optional<FtmCapabilities> FtmCaps() const;
  const std::string& LastError() const { return last_error_; }
  // The errno of the last TRIGGER_SCAN or PEER_MEASUREMENT_START the kernel refused (0: none
  // yet); EPERM means the process lacks CAP_NET_ADMIN.
  int LastRefusalErrno() const { return last_refusal_errno_; }
  bool ScanPending() const { return scan_.has_value(); }  // StartScan's work is not done yet
  const Nl80211Counters& counters() const { return counters_; }
  const BssLookup& Bss() const { return bss_; }
  // The raw request of the next ranging batch is built from this; tools may bypass the planner.
  core::Result<void> StartRawMeasurement(const PmsrStartRequest& request, double now_s);

 private:
  struct PendingRequest {
    std::function<void(const NetlinkFrame&)> on_data;
    std::function<void(int error, const std::string& extack, double now_s)> on_done;
  };
  enum class ScanState { kQueued, kTriggering, kWaitingResults, kWaitingOtherScan, kDumping };
  struct ScanWork {
    ScanState state = ScanState::kQueued;
    double started_s = 0.0;
    double deadline_s = 0.0;
    bool results_seen = false;  // NEW_SCAN_RESULTS arrived before the trigger's ACK
    bool probe = false;         // a re-probe of a device that was down
    int attempts = 0;
    std::vector<BssInfo> found;
  };
  enum class RangeState { kQueued, kWaitingToStart, kStarting, kMeasuring };
  struct RangeWork {
    RangeState state = RangeState::kQueued;
    core::RangeRequest request;
    FtmPlan plan;
    std::optional<PmsrStartRequest> raw;  // StartRawMeasurement: sent as is
    size_t batch = 0;
    int busy_attempts = 0;
    double deadline_s = 0.0;
    uint32_t seq = 0;
    std::optional<uint64_t> cookie;
    uint32_t timeout_ms = 0;
    std::unordered_map<core::MacAddress, core::RangeResult, core::MacHash> results;
    std::optional<uint64_t> latest_host_time_ns;
  };

  void Submit(const GenlMessage& message, uint16_t flags, PendingRequest pending, double now_s);
  void Process(double now_s);
  bool Drain(double now_s);
  bool DrainOnce(double now_s);
  void HandleRequestFrame(const NetlinkFrame& frame, double now_s);
  void HandleEventFrame(const NetlinkFrame& frame, double now_s);
  void HandleSessionFrame(const NetlinkFrame& frame, double now_s);
  void Pump(double now_s);

  void OpenChannels(double now_s);
  void Discover(double now_s);
  void SelectInterface(double now_s);
  void DiscoveryFailed(const std::string& error, double now_s);
  void LoseDevice(const std::string& reason, bool down, double now_s);

  void StartScanWork(double now_s);
  void OnScanTriggered(int error, const std::string& extack, double now_s);
  void DumpScan(double now_s);
  void FinishScan(double now_s);

  void StartBatch(double now_s);
  void FinishBatch(const std::string& missing_reason, double now_s);
  void FailBatch(core::RangeStatus status, const std::string& reason, double now_s);
  void EmitRange(double now_s);
  void CloseSession();
  const std::vector<PlannedPeer>& CurrentBatch() const;

  std::unique_ptr<ChannelFactory> factory_;
  Nl80211Options options_;
  std::unique_ptr<Channel> requests_, events_, session_;
  int epoll_fd_ = -1;
  std::map<uint32_t, PendingRequest> pending_;
  uint32_t session_generation_ = 0;

  bool discovering_ = false;
  double discovery_deadline_s_ = 0.0;
  std::vector<InterfaceInfo> found_ifaces_;
  std::map<uint32_t, WiphyInfo> found_wiphys_;
  std::vector<InterfaceInfo> ifaces_;
  std::map<uint32_t, WiphyInfo> wiphys_;
  std::optional<InterfaceInfo> iface_;
  core::DeviceIdentity identity_;  // of iface_
  bool down_ = false;
  std::string unavailable_reason_;
  std::optional<double> next_reprobe_s_;

  std::deque<int> queue_;  // 0 = scan, 1 = range: FIFO, so neither starves the other
  std::optional<ScanWork> scan_;
  std::optional<RangeWork> range_;
  bool scan_active_ = false, range_active_ = false;

  BssLookup bss_;
  PeerBackoff backoff_;
  std::vector<core::RadioEvent> ready_;
  std::string last_error_;
  int last_refusal_errno_ = 0;
  Nl80211Counters counters_;
};

}  // namespace rttloc::nl80211

#endif  // RTTLOC_NL80211_NL80211_RADIO_H_
