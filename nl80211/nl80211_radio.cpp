#include "nl80211/nl80211_radio.h"

#include <errno.h>
#include <linux/nl80211.h>
#include <sys/epoll.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace rttloc::nl80211 {
namespace {

using core::ErrorCode;
using core::MakeError;
using core::RangeStatus;

constexpr int kScanWork = 0;
constexpr const char* kLookingReason = "looking for a Wi-Fi device";
constexpr double kDiscoveryTimeoutS = 10.0;  // a dump whose end was lost (receive overrun)
constexpr int kRangeWork = 1;

std::string KernelError(const char* what, int error, const std::string& extack) {
  std::string text =
      std::string(what) + ": " + std::strerror(-error) + " (" + std::to_string(error) + ")";
  if (!extack.empty()) text += ": " + extack;
  return text;
}

bool IsDeviceGone(int error) { return error == -ENODEV || error == -ENETDOWN; }

}  // namespace

Nl80211Radio::Nl80211Radio(std::unique_ptr<ChannelFactory> factory, Nl80211Options options,
                           double now_s)
    : factory_(std::move(factory)), options_(std::move(options)), backoff_(options_.backoff) {
  epoll_fd_ = epoll_create1(EPOLL_CLOEXEC);
  unavailable_reason_ = kLookingReason;
  OpenChannels(now_s);
}

Nl80211Radio::~Nl80211Radio() {
  CloseSession();
  if (epoll_fd_ >= 0) close(epoll_fd_);
}

void Nl80211Radio::OpenChannels(double now_s) {
  auto watch = [this](const std::unique_ptr<Channel>& channel) {
    if (epoll_fd_ < 0 || !channel || channel->Fd() < 0) return;
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = channel->Fd();
    epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, channel->Fd(), &ev);
  };
  auto fail = [&](const core::Error& e) {
    unavailable_reason_ = "nl80211 unavailable: " + e.message;
    last_error_ = unavailable_reason_;
    next_reprobe_s_ = now_s + options_.reprobe_interval_s;
  };
  auto requests = factory_->Open(ChannelKind::kRequests);
  if (!requests) return fail(requests.error());
  auto events = factory_->Open(ChannelKind::kEvents);
  if (!events) return fail(events.error());
  requests_ = std::move(*requests);
  events_ = std::move(*events);
  watch(requests_);
  watch(events_);
  Discover(now_s);
}

void Nl80211Radio::Submit(const GenlMessage& message, uint16_t flags, PendingRequest pending,
                          double now_s) {
  auto seq = requests_->Send(message, flags);
  if (!seq) {
    last_error_ = seq.error().message;
    pending.on_done(-(seq.error().sys_errno ? seq.error().sys_errno : EIO), seq.error().message,
                    now_s);
    return;
  }
  pending_[*seq] = std::move(pending);
}

void Nl80211Radio::Discover(double now_s) {
  if (discovering_ || !requests_) return;
  discovering_ = true;
  discovery_deadline_s_ = now_s + kDiscoveryTimeoutS;
  found_ifaces_.clear();
  found_wiphys_.clear();
  PendingRequest ifaces;
  ifaces.on_data = [this](const NetlinkFrame& frame) {
    auto info = ParseInterface(frame.message);
    if (info) {
      found_ifaces_.push_back(*info);
    } else {
      ++counters_.parse_errors;
      last_error_ = info.error().message;
    }
  };
  ifaces.on_done = [this](int error, const std::string& extack, double t) {
    if (error < 0) {
      discovering_ = false;
      DiscoveryFailed(KernelError("GET_INTERFACE", error, extack), t);
      return;
    }
    PendingRequest wiphys;
    wiphys.on_data = [this](const NetlinkFrame& frame) {
      if (auto merged = MergeWiphyMessage(frame.message, found_wiphys_); !merged) {
        ++counters_.parse_errors;
        last_error_ = merged.error().message;
      }
    };
    wiphys.on_done = [this](int err, const std::string& ext, double t2) {
      discovering_ = false;
      if (err < 0) {
        DiscoveryFailed(KernelError("GET_WIPHY", err, ext), t2);
        return;
      }
      ifaces_ = found_ifaces_;
      wiphys_ = found_wiphys_;
      SelectInterface(t2);
    };
    Submit(BuildGetWiphy(std::nullopt), kNlmFDump, std::move(wiphys), t);
  };
  Submit(BuildGetInterfaces(), kNlmFDump, std::move(ifaces), now_s);
}

void Nl80211Radio::DiscoveryFailed(const std::string& error, double now_s) {
  last_error_ = error;
  // A device already known stays as it is; a lost one keeps the reason it was lost for.
  if (!iface_ && (unavailable_reason_.empty() || unavailable_reason_ == kLookingReason)) {
    unavailable_reason_ = error;
  }
  next_reprobe_s_ = now_s + options_.reprobe_interval_s;
}

void Nl80211Radio::SelectInterface(double now_s) {
  const InterfaceInfo* chosen = nullptr;
  auto has_ftm = [this](const InterfaceInfo& i) {
    auto w = wiphys_.find(i.wiphy);
    return w != wiphys_.end() && w->second.ftm.has_value();
  };
  for (const InterfaceInfo& i : ifaces_) {
    if (i.iftype != NL80211_IFTYPE_STATION) continue;
    if (!options_.interface.empty()) {
      if (i.kernel_name == options_.interface || i.name == options_.interface) chosen = &i;
      continue;
    }
    if (!chosen || (has_ftm(i) && !has_ftm(*chosen))) chosen = &i;
  }
  const bool changed = !chosen || !iface_ || iface_->ifindex != chosen->ifindex;
  if (!chosen) {
    iface_.reset();
    unavailable_reason_ = options_.interface.empty() ? "no Wi-Fi station interface"
                                                     : "no Wi-Fi station interface named " +
                                                           EscapeText(options_.interface);
    next_reprobe_s_ = now_s + options_.reprobe_interval_s;
    return;
  }
  iface_ = *chosen;
  if (changed) {
    bss_.clear();
    // Unreadable (a driver without ethtool support) leaves it empty: offsets are then not tied
    // to a device.
    auto info = factory_->ReadDriverInfo(iface_->kernel_name);
    identity_ = info ? core::DeviceIdentity{EscapeText(info->driver + " " + info->firmware), ""}
                     : core::DeviceIdentity{"", info.error().message};
  }
  unavailable_reason_.clear();
  if (down_) {
    // Only a command that needs the interface up tells whether it is: scan to find out.
    next_reprobe_s_.reset();
    if (!scan_) {
      scan_ = ScanWork{};
      scan_->probe = true;
      queue_.push_front(kScanWork);
    }
  } else {
    next_reprobe_s_.reset();
  }
}

void Nl80211Radio::LoseDevice(const std::string& reason, bool down, double now_s) {
  ++counters_.device_lost;
  last_error_ = reason;
  unavailable_reason_ = reason;
  down_ = down;
  if (!down) iface_.reset();
  next_reprobe_s_ = now_s + options_.reprobe_interval_s;
  if (scan_) {
    scan_.reset();
    scan_active_ = false;
  }
  queue_.erase(std::remove(queue_.begin(), queue_.end(), kScanWork), queue_.end());
  if (range_) {
    queue_.erase(std::remove(queue_.begin(), queue_.end(), kRangeWork), queue_.end());
    range_active_ = true;
    FailBatch(RangeStatus::kFailed, reason, now_s);
  }
}

std::optional<core::DeviceIdentity> Nl80211Radio::Identity() const {
  if (!iface_) return std::nullopt;
  return identity_;
}

core::RadioHealth Nl80211Radio::Health() const {
  if (!iface_) return {core::RadioAvailability::kNoDevice, unavailable_reason_};
  if (down_) return {core::RadioAvailability::kNoDevice, unavailable_reason_};
  auto w = wiphys_.find(iface_->wiphy);
  if (w == wiphys_.end() || !w->second.ftm) {
    const std::string phy =
        w == wiphys_.end() ? "phy" + std::to_string(iface_->wiphy) : w->second.name;
    std::string reason = iface_->name + " (" + phy + "): the driver offers no FTM initiator (";
    reason += w != wiphys_.end() && w->second.pmsr
                  ? "peer measurement without the FTM type"
                  : "no peer-measurement capability in the wiphy dump";
    return {core::RadioAvailability::kUnsupported, reason + ")"};
  }
  return {core::RadioAvailability::kAvailable, ""};
}

std::optional<FtmCapabilities> Nl80211Radio::FtmCaps() const {
  if (!iface_) return std::nullopt;
  auto w = wiphys_.find(iface_->wiphy);
  if (w == wiphys_.end()) return std::nullopt;
  return w->second.ftm;
}

core::RadioCapabilities Nl80211Radio::Capabilities() const {
  core::RadioCapabilities caps;
  const std::optional<FtmCapabilities> ftm = FtmCaps();
  caps.can_range_dfs = false;
  caps.one_sided = ftm && ftm->one_sided;
  caps.two_sided = ftm.has_value();
  caps.max_peers = ftm ? static_cast<int>(std::max<uint32_t>(1, ftm->max_peers)) : 0;
  caps.bandwidths_mhz.clear();
  if (ftm) {
    for (ChanWidth w : {ChanWidth::k20, ChanWidth::k40, ChanWidth::k80, ChanWidth::k160}) {
      if (ftm->HasBandwidth(w) || (w == ChanWidth::k20 && ftm->HasBandwidth(ChanWidth::k20NoHt))) {
        caps.bandwidths_mhz.push_back(ChanWidthMhz(w));
      }
    }
  }
  return caps;
}

std::vector<core::DeviceInfo> Nl80211Radio::Devices() const {
  std::vector<core::DeviceInfo> out;
  for (const InterfaceInfo& i : ifaces_) {
    if (i.iftype != NL80211_IFTYPE_STATION) continue;
    core::DeviceInfo d;
    d.ifindex = static_cast<int>(i.ifindex);
    d.name = i.name;
    d.address = i.address;
    d.wiphy = i.wiphy;
    auto w = wiphys_.find(i.wiphy);
    if (w != wiphys_.end() && w->second.ftm) {
      d.ftm_initiator = true;
      d.max_peers = w->second.ftm->max_peers;
      d.bandwidths = w->second.ftm->BandwidthNames();
      d.ranging_modes = {std::string(core::RangingModeName(core::RangingMode::kTwoSided))};
      if (w->second.ftm->one_sided) {
        d.ranging_modes.push_back(std::string(core::RangingModeName(core::RangingMode::kOneSided)));
      }
    }
    const bool chosen = iface_ && iface_->ifindex == i.ifindex;
    if (chosen && down_) {
      d.state = core::DeviceState::kDown;
    } else if (!d.ftm_initiator) {
      d.state = core::DeviceState::kUnsupported;
    } else if (chosen && range_active_) {
      d.state = core::DeviceState::kRanging;
    } else {
      d.state = core::DeviceState::kIdle;
    }
    out.push_back(std::move(d));
  }
  return out;
}

std::vector<int> Nl80211Radio::Fds() const {
  if (epoll_fd_ >= 0) return {epoll_fd_};
  return {};
}

bool Nl80211Radio::RangingInFlight() const { return range_.has_value(); }

core::Result<void> Nl80211Radio::StartScan(double now_s) {
  if (!iface_ || down_) {
    return MakeError(ErrorCode::kUnsupported, "cannot scan: " + unavailable_reason_);
  }
  if (!scan_) {
    scan_ = ScanWork{};
    queue_.push_back(kScanWork);
  }
  Pump(now_s);
  return core::Ok();
}

core::Result<void> Nl80211Radio::StartRanging(const core::RangeRequest& request, double now_s) {
  const core::RadioHealth health = Health();
  if (health.availability != core::RadioAvailability::kAvailable) {
    return MakeError(ErrorCode::kUnsupported, "cannot range: " + health.reason);
  }
  if (range_) return MakeError(ErrorCode::kBusy, "a ranging request is in flight");
  RangeWork work;
  work.request = request;
  work.plan = PlanFtm(request, *FtmCaps(), bss_, backoff_, now_s);
  range_ = std::move(work);
  queue_.push_back(kRangeWork);
  Pump(now_s);
  return core::Ok();
}

core::Result<void> Nl80211Radio::StartRawMeasurement(const PmsrStartRequest& request,
                                                     double now_s) {
  if (!iface_ || down_)
    return MakeError(ErrorCode::kUnsupported, "cannot range: " + unavailable_reason_);
  if (range_) return MakeError(ErrorCode::kBusy, "a ranging request is in flight");
  RangeWork work;
  work.raw = request;
  work.raw->ifindex = iface_->ifindex;
  std::vector<PlannedPeer> batch;
  for (const FtmPeerRequest& peer : request.peers) {
    PlannedPeer planned;
    planned.target.bssid = peer.addr;
    planned.target.freq_mhz = peer.freq_mhz;
    planned.target.bw_mhz = ChanWidthMhz(peer.width);
    planned.request = peer;
    batch.push_back(planned);
    work.request.targets.push_back(planned.target);
  }
  work.request.burst_size =
      request.peers.empty() ? 2 : std::max<int>(1, request.peers[0].ftms_per_burst);
  work.plan.batches.push_back(std::move(batch));
  range_ = std::move(work);
  queue_.push_back(kRangeWork);
  Pump(now_s);
  return core::Ok();
}

std::optional<double> Nl80211Radio::NextEventTime() const {
  std::optional<double> next;
  auto consider = [&next](double t) { next = next ? std::min(*next, t) : t; };
  for (const core::RadioEvent& event : ready_) {
    std::visit([&](const auto& e) { consider(e.t_s); }, event);
  }
  if (scan_ && scan_active_) consider(scan_->deadline_s);
  if (range_ && range_active_) consider(range_->deadline_s);
  if (next_reprobe_s_) consider(*next_reprobe_s_);
  if (discovering_) consider(discovery_deadline_s_);
  return next;
}

std::vector<core::RadioEvent> Nl80211Radio::Poll(double now_s) {
  Process(now_s);
  std::vector<core::RadioEvent> out;
  out.swap(ready_);
  return out;
}

void Nl80211Radio::OnReadable(int /*fd*/, double now_s) { Process(now_s); }

void Nl80211Radio::Process(double now_s) {
  // Work started by a reply or a deadline may already have its answer: read again (bounded).
  Drain(now_s);
  Pump(now_s);
  for (int i = 0; i < 8 && Drain(now_s); ++i) Pump(now_s);
}

bool Nl80211Radio::Drain(double now_s) {
  if (epoll_fd_ >= 0) {
    epoll_event evs[8];
    while (epoll_wait(epoll_fd_, evs, 8, 0) == 8) {
    }
  }
  // Handling a reply may send the next request; read again while anything arrives (bounded).
  bool any = false;
  for (int pass = 0; pass < 16 && DrainOnce(now_s); ++pass) any = true;
  return any;
}

bool Nl80211Radio::DrainOnce(double now_s) {
  bool any = false;
  if (requests_) {
    auto frames = requests_->Receive();
    if (!frames) {
      last_error_ = frames.error().message;
    } else {
      any |= !frames->empty();
      for (const NetlinkFrame& f : *frames) HandleRequestFrame(f, now_s);
    }
  }
  if (events_) {
    auto frames = events_->Receive();
    if (!frames) {
      last_error_ = frames.error().message;
      any = true;
      // Events were lost: a scan waiting for its end might never hear it; read the cache now.
      if (frames.error().sys_errno == ENOBUFS && scan_ && scan_active_ &&
          (scan_->state == ScanState::kWaitingResults ||
           scan_->state == ScanState::kWaitingOtherScan)) {
        DumpScan(now_s);
      }
    } else {
      any |= !frames->empty();
      for (const NetlinkFrame& f : *frames) HandleEventFrame(f, now_s);
    }
  }
  if (session_) {
    const uint32_t generation = session_generation_;
    auto frames = session_->Receive();
    if (!frames) {
      last_error_ = frames.error().message;
    } else {
      any |= !frames->empty();
      for (const NetlinkFrame& f : *frames) {
        if (!session_ || generation != session_generation_) break;  // closed while handling
        HandleSessionFrame(f, now_s);
      }
    }
  }
  return any;
}

void Nl80211Radio::HandleRequestFrame(const NetlinkFrame& frame, double now_s) {
  auto it = pending_.find(frame.seq);
  if (it == pending_.end()) return;
  if (frame.kind == NetlinkFrame::Kind::kData) {
    if (it->second.on_data) it->second.on_data(frame);
    return;
  }
  PendingRequest done = std::move(it->second);
  pending_.erase(it);
  const int error = frame.kind == NetlinkFrame::Kind::kAck ? 0 : frame.error;
  done.on_done(error, frame.extack_msg, now_s);
}

void Nl80211Radio::HandleEventFrame(const NetlinkFrame& frame, double now_s) {
  if (frame.kind != NetlinkFrame::Kind::kData) return;
  const uint8_t cmd = frame.message.cmd;
  if (cmd == NL80211_CMD_NEW_INTERFACE || cmd == NL80211_CMD_DEL_INTERFACE) {
    auto info = ParseInterface(frame.message);
    if (!info) {
      ++counters_.parse_errors;
      return;
    }
    if (cmd == NL80211_CMD_DEL_INTERFACE && iface_ && info->ifindex == iface_->ifindex) {
      LoseDevice(iface_->name + " was removed", false, now_s);
    }
    Discover(now_s);  // the list of devices changed
    return;
  }
  if (cmd != NL80211_CMD_NEW_SCAN_RESULTS && cmd != NL80211_CMD_SCAN_ABORTED) return;
  auto notice = ParseScanNotice(frame.message);
  if (!notice) {
    ++counters_.parse_errors;
    return;
  }
  if (!iface_ || !notice->ifindex || *notice->ifindex != iface_->ifindex || !scan_ || !scan_active_)
    return;
  if (cmd == NL80211_CMD_SCAN_ABORTED) {
    ++counters_.scans_aborted;
    last_error_ = "scan on " + iface_->name + " was aborted";
  }
  switch (scan_->state) {
    case ScanState::kTriggering:
      scan_->results_seen = true;
      break;
    case ScanState::kWaitingResults:
    case ScanState::kWaitingOtherScan:
      DumpScan(now_s);  // an aborted scan may still have partial results
      break;
    default:
      break;
  }
}

void Nl80211Radio::Pump(double now_s) {
  if (discovering_ && now_s >= discovery_deadline_s_) {
    discovering_ = false;
    DiscoveryFailed("device discovery got no answer within 10 s", now_s);
  }
  if (next_reprobe_s_ && now_s >= *next_reprobe_s_) {
    next_reprobe_s_.reset();
    if (!requests_) {
      OpenChannels(now_s);
    } else {
      Discover(now_s);
    }
  }
  // Deadlines of the active work.
  if (scan_active_ && scan_ && now_s >= scan_->deadline_s) {
    if (scan_->state == ScanState::kWaitingOtherScan && scan_->attempts < 3) {
      StartScanWork(now_s);  // the other scan never ended for us: try ours again
    } else if (scan_->state == ScanState::kTriggering ||
               scan_->state == ScanState::kWaitingResults ||
               scan_->state == ScanState::kWaitingOtherScan) {
      last_error_ =
          "scan on " + (iface_ ? iface_->name : std::string("?")) + " timed out; reading the cache";
      DumpScan(now_s);
    } else if (scan_->state == ScanState::kDumping) {
      FinishScan(now_s);
    }
  }
  if (range_active_ && range_ && now_s >= range_->deadline_s) {
    if (range_->state == RangeState::kWaitingToStart) {
      StartBatch(now_s);
    } else if (range_->state == RangeState::kStarting || range_->state == RangeState::kMeasuring) {
      ++counters_.measurement_timeouts;
      char text[160];
      std::snprintf(text, sizeof(text),
                    "measurement timed out: no PEER_MEASUREMENT_COMPLETE %.1f s after the %u ms "
                    "kernel timeout; "
                    "aborted",
                    options_.watchdog_margin_s, range_->timeout_ms);
      last_error_ = text;
      CloseSession();  // closing the socket is how a measurement is aborted
      FinishBatch(text, now_s);
    }
  }
  // Start the next work item when the radio is free.
  while (!scan_active_ && !range_active_ && !queue_.empty()) {
    const int next = queue_.front();
    queue_.pop_front();
    if (next == kScanWork && scan_) {
      scan_active_ = true;
      StartScanWork(now_s);
    } else if (next == kRangeWork && range_) {
      range_active_ = true;
      StartBatch(now_s);
    }
  }
}

void Nl80211Radio::StartScanWork(double now_s) {
  if (!iface_ || !requests_) {
    scan_.reset();
    scan_active_ = false;
    return;
  }
  ++scan_->attempts;
  scan_->state = ScanState::kTriggering;
  scan_->started_s = now_s;
  scan_->deadline_s = now_s + options_.scan_timeout_s;
  scan_->results_seen = false;
  PendingRequest trigger;
  trigger.on_done = [this](int error, const std::string& extack, double t) {
    OnScanTriggered(error, extack, t);
  };
  Submit(BuildTriggerScan(iface_->ifindex, options_.scan_freqs_mhz, options_.active_scan), kNlmFAck,
         std::move(trigger), now_s);
}

void Nl80211Radio::OnScanTriggered(int error, const std::string& extack, double now_s) {
  if (!scan_ || !scan_active_) return;
  if (error == 0) {
    if (scan_->probe) {
      down_ = false;  // TRIGGER_SCAN needs the interface up: it is back
      unavailable_reason_.clear();
      scan_->probe = false;
    }
    if (scan_->results_seen) {
      DumpScan(now_s);
    } else {
      scan_->state = ScanState::kWaitingResults;
    }
    return;
  }
  if (IsDeviceGone(error)) {
    const std::string name = iface_ ? iface_->name : "the interface";
    LoseDevice(error == -ENETDOWN ? name + " is down (ENETDOWN)" : name + " went away (ENODEV)",
               error == -ENETDOWN, now_s);
    return;
  }
  if (error == -EBUSY && scan_->attempts <= 3) {
    // Another scan is running (ours from another process, or the driver's): its end serves us.
    ++counters_.scan_busy;
    scan_->state = ScanState::kWaitingOtherScan;
    scan_->deadline_s = now_s + std::min(options_.scan_timeout_s, 5.0 * scan_->attempts);
    return;
  }
  last_error_ = KernelError("TRIGGER_SCAN", error, extack);
  last_refusal_errno_ = -error;
  scan_.reset();
  scan_active_ = false;
  Pump(now_s);
}

void Nl80211Radio::DumpScan(double now_s) {
  if (!scan_ || !iface_) return;
  scan_->state = ScanState::kDumping;
  scan_->deadline_s = now_s + 5.0;
  scan_->found.clear();
  PendingRequest dump;
  dump.on_data = [this](const NetlinkFrame& frame) {
    if (!scan_) return;
    auto bss = ParseScanResult(frame.message);
    if (!bss) {
      ++counters_.parse_errors;
      last_error_ = bss.error().message;
      return;
    }
    scan_->found.push_back(std::move(*bss));
  };
  dump.on_done = [this](int error, const std::string& extack, double t) {
    if (!scan_ || scan_->state != ScanState::kDumping) return;
    if (error < 0) {
      if (IsDeviceGone(error)) {
        LoseDevice(KernelError("GET_SCAN", error, extack), error == -ENETDOWN, t);
        return;
      }
      last_error_ = KernelError("GET_SCAN", error, extack);
    }
    FinishScan(t);
  };
  Submit(BuildGetScan(iface_->ifindex), kNlmFDump, std::move(dump), now_s);
}

void Nl80211Radio::FinishScan(double now_s) {
  core::ScanEvent event;
  event.t_s = now_s;
  // The cache keeps BSSs for a while: report the ones this scan (or the one we joined) saw.
  const double window_ms = (now_s - scan_->started_s) * 1000.0 + 2000.0;
  for (BssInfo& bss : scan_->found) {
    if (bss.seen_ms_ago && *bss.seen_ms_ago > window_ms) continue;
    event.bss.push_back(bss.bss);
    bss_[bss.bss.bssid] = bss;
    // When its level was measured (CLOCK_BOOTTIME, our clock): a cached level is not news.
    event.seen_s.push_back(bss.last_seen_boottime_ns ? *bss.last_seen_boottime_ns / 1e9
                           : bss.seen_ms_ago         ? now_s - *bss.seen_ms_ago / 1000.0
                                                     : now_s);
  }
  ++counters_.scans;
  scan_.reset();
  scan_active_ = false;
  ready_.push_back(std::move(event));
  Pump(now_s);
}

const std::vector<PlannedPeer>& Nl80211Radio::CurrentBatch() const {
  return range_->plan.batches[range_->batch];
}

void Nl80211Radio::StartBatch(double now_s) {
  RangeWork& work = *range_;
  if (work.batch >= work.plan.batches.size()) {
    EmitRange(now_s);
    return;
  }
  if (!iface_ || down_) {
    FailBatch(RangeStatus::kFailed, unavailable_reason_, now_s);
    return;
  }
  PmsrStartRequest request;
  if (work.raw) {
    request = *work.raw;
  } else {
    request.ifindex = iface_->ifindex;
    for (const PlannedPeer& peer : CurrentBatch()) request.peers.push_back(peer.request);
    request.timeout_ms = options_.timeout_ms.value_or(BatchTimeoutMs(request.peers.size()));
  }
  work.timeout_ms = request.timeout_ms.value_or(BatchTimeoutMs(request.peers.size()));
  CloseSession();
  auto session = factory_->Open(ChannelKind::kMeasurement);
  if (!session) {
    FailBatch(RangeStatus::kFailed, "cannot open a measurement socket: " + session.error().message,
              now_s);
    return;
  }
  session_ = std::move(*session);
  ++session_generation_;
  if (epoll_fd_ >= 0 && session_->Fd() >= 0) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = session_->Fd();
    epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, session_->Fd(), &ev);
  }
  auto seq = session_->Send(BuildPmsrStart(request), kNlmFAck);
  if (!seq) {
    CloseSession();
    FailBatch(RangeStatus::kFailed, seq.error().message, now_s);
    return;
  }
  ++counters_.measurements;
  work.seq = *seq;
  work.cookie.reset();
  work.state = RangeState::kStarting;
  work.deadline_s = now_s + work.timeout_ms / 1000.0 + options_.watchdog_margin_s;
}

void Nl80211Radio::HandleSessionFrame(const NetlinkFrame& frame, double now_s) {
  if (!range_ || !range_active_) return;
  RangeWork& work = *range_;
  if (frame.kind == NetlinkFrame::Kind::kAck && frame.seq == work.seq) {
    work.cookie = frame.extack_cookie;
    if (work.state == RangeState::kStarting) work.state = RangeState::kMeasuring;
    return;
  }
  if (frame.kind == NetlinkFrame::Kind::kError && frame.seq == work.seq) {
    CloseSession();
    const int error = frame.error;
    if (error == -EBUSY && ++work.busy_attempts < options_.busy_attempts) {
      ++counters_.start_busy;
      work.state = RangeState::kWaitingToStart;
      work.deadline_s = now_s + options_.busy_backoff_s * std::pow(2.0, work.busy_attempts - 1);
      last_error_ = KernelError("PEER_MEASUREMENT_START", error, frame.extack_msg);
      return;
    }
    ++counters_.start_errors;
    const std::string reason = KernelError("PEER_MEASUREMENT_START", error, frame.extack_msg);
    last_error_ = reason;
    last_refusal_errno_ = -error;
    if (IsDeviceGone(error)) {
      const std::string name = iface_ ? iface_->name : "the interface";
      LoseDevice(error == -ENETDOWN ? name + " is down (ENETDOWN)" : name + " went away (ENODEV)",
                 error == -ENETDOWN, now_s);
      return;
    }
    FailBatch(RangeStatus::kFailed, reason, now_s);
    return;
  }
  if (frame.kind != NetlinkFrame::Kind::kData) return;
  if (frame.message.cmd == NL80211_CMD_PEER_MEASUREMENT_RESULT) {
    auto result = ParsePmsrResult(frame.message);
    if (!result) {
      ++counters_.parse_errors;
      last_error_ = result.error().message;
      return;
    }
    if (work.cookie && result->cookie != *work.cookie) return;
    for (const PmsrPeerResult& peer : result->peers) {
      const auto& batch = CurrentBatch();
      auto planned = std::find_if(batch.begin(), batch.end(), [&](const PlannedPeer& p) {
        return p.target.bssid == peer.addr;
      });
      if (planned == batch.end()) continue;
      core::RangeResult converted = ToRangeResult(peer, *planned, work.request.burst_size);
      if (converted.status == RangeStatus::kSuccess) {
        backoff_.OnSuccess(peer.addr);
      } else if (peer.status == NL80211_PMSR_STATUS_FAILURE) {
        backoff_.OnFailure(peer.addr,
                           peer.fail_reason.value_or(NL80211_PMSR_FTM_FAILURE_UNSPECIFIED),
                           peer.busy_retry_s, now_s);
      } else if (peer.status == NL80211_PMSR_STATUS_TIMEOUT) {
        backoff_.OnFailure(peer.addr, std::nullopt, std::nullopt, now_s);
      }
      // Bursts after the first replace it; a failed later burst keeps an earlier success.
      auto& slot = work.results[peer.addr];
      if (slot.status != RangeStatus::kSuccess || converted.status == RangeStatus::kSuccess)
        slot = converted;
      if (peer.host_time_ns) {
        work.latest_host_time_ns =
            std::max(work.latest_host_time_ns.value_or(0), *peer.host_time_ns);
      }
    }
    return;
  }
  if (frame.message.cmd == NL80211_CMD_PEER_MEASUREMENT_COMPLETE) {
    auto complete = ParsePmsrComplete(frame.message);
    if (!complete) {
      ++counters_.parse_errors;
      last_error_ = complete.error().message;
      return;
    }
    if (work.cookie && complete->cookie != *work.cookie) return;
    CloseSession();
    FinishBatch("no result for this peer before PEER_MEASUREMENT_COMPLETE", now_s);
  }
}

void Nl80211Radio::FailBatch(RangeStatus status, const std::string& reason, double now_s) {
  if (!range_) return;
  CloseSession();
  RangeWork& work = *range_;
  // Every peer of this and the later batches fails with the reason.
  for (size_t b = work.batch; b < work.plan.batches.size(); ++b) {
    for (const PlannedPeer& peer : work.plan.batches[b]) {
      if (work.results.count(peer.target.bssid)) continue;
      core::RangeResult r;
      r.bssid = peer.target.bssid;
      r.status = status;
      r.reason = reason;
      r.mode = peer.target.mode;
      r.freq_mhz = peer.target.freq_mhz;
      r.bw_mhz = peer.target.bw_mhz;
      work.results[peer.target.bssid] = r;
    }
  }
  work.batch = work.plan.batches.size();
  EmitRange(now_s);
}

void Nl80211Radio::FinishBatch(const std::string& missing_reason, double now_s) {
  RangeWork& work = *range_;
  const bool timed_out = missing_reason.rfind("measurement timed out", 0) == 0;
  for (const PlannedPeer& peer : CurrentBatch()) {
    if (work.results.count(peer.target.bssid)) continue;
    core::RangeResult r;
    r.bssid = peer.target.bssid;
    r.status = timed_out ? RangeStatus::kFailed : RangeStatus::kNoResponse;
    r.reason = missing_reason;
    r.mode = peer.target.mode;
    r.freq_mhz = peer.target.freq_mhz;
    r.bw_mhz = peer.target.bw_mhz;
    work.results[peer.target.bssid] = r;
  }
  ++work.batch;
  work.busy_attempts = 0;
  if (work.batch < work.plan.batches.size()) {
    work.state = RangeState::kWaitingToStart;
    work.deadline_s = now_s;
    StartBatch(now_s);
  } else {
    EmitRange(now_s);
  }
}

void Nl80211Radio::EmitRange(double now_s) {
  RangeWork& work = *range_;
  core::RangeEvent event;
  event.t_s = now_s;
  if (work.latest_host_time_ns) {
    const double host_s = *work.latest_host_time_ns * 1e-9;
    if (std::abs(host_s - now_s) < 10.0) event.t_s = std::min(host_s, now_s);
  }
  for (const core::RangeTarget& target : work.request.targets) {
    auto answered =
        std::find_if(work.plan.answered.begin(), work.plan.answered.end(),
                     [&](const core::RangeResult& r) { return r.bssid == target.bssid; });
    if (answered != work.plan.answered.end()) {
      event.results.push_back(*answered);
    } else if (auto it = work.results.find(target.bssid); it != work.results.end()) {
      event.results.push_back(it->second);
    }
  }
  range_.reset();
  range_active_ = false;
  ready_.push_back(std::move(event));
  Pump(now_s);
}

void Nl80211Radio::CloseSession() {
  if (!session_) return;
  if (epoll_fd_ >= 0 && session_->Fd() >= 0)
    epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, session_->Fd(), nullptr);
  session_.reset();
  ++session_generation_;
}

}  // namespace rttloc::nl80211
