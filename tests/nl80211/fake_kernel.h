// A scripted nl80211 for the backend tests: channels record what the backend sends, and the fake
// answers dumps and commands the way net/wireless/nl80211.c does (replies on the sending socket,
// scan and interface events on the event socket, PMSR results on the measurement socket).
#ifndef RTTLOC_TESTS_NL80211_FAKE_KERNEL_H_
#define RTTLOC_TESTS_NL80211_FAKE_KERNEL_H_

#include <linux/nl80211.h>

#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "nl80211/transport.h"
#include "tests/nl80211/kernel_messages.h"

namespace rttloc::nl80211::testing {

struct Sent {
  ChannelKind kind;
  GenlMessage message;
  uint16_t flags;
  uint32_t seq;
};

class FakeKernel;

class FakeChannel final : public Channel {
 public:
  FakeChannel(FakeKernel* kernel, ChannelKind kind, int id)
      : kernel_(kernel), kind_(kind), id_(id) {}
  ~FakeChannel() override;
  int Fd() const override { return -1; }
  core::Result<uint32_t> Send(const GenlMessage& message, uint16_t flags) override;
  core::Result<std::vector<NetlinkFrame>> Receive() override {
    if (overrun_) {
      overrun_ = false;
      return core::MakeError(core::ErrorCode::kIo, "overrun", ENOBUFS);
    }
    std::vector<NetlinkFrame> out(inbox_.begin(), inbox_.end());
    inbox_.clear();
    return out;
  }
  void Deliver(NetlinkFrame frame) { inbox_.push_back(std::move(frame)); }
  void Overrun() { overrun_ = true; }
  ChannelKind kind() const { return kind_; }
  int id() const { return id_; }

 private:
  FakeKernel* kernel_;
  ChannelKind kind_;
  int id_;
  uint32_t seq_ = 1;
  std::deque<NetlinkFrame> inbox_;
  bool overrun_ = false;
};

inline NetlinkFrame DataFrame(const GenlMessage& m, uint32_t seq = 0) {
  NetlinkFrame f;
  f.kind = NetlinkFrame::Kind::kData;
  f.seq = seq;
  f.message = m;
  return f;
}
inline NetlinkFrame AckFrame(uint32_t seq, std::optional<uint64_t> cookie = std::nullopt) {
  NetlinkFrame f;
  f.kind = NetlinkFrame::Kind::kAck;
  f.seq = seq;
  f.extack_cookie = cookie;
  return f;
}
inline NetlinkFrame ErrorFrame(uint32_t seq, int error, std::string extack = {}) {
  NetlinkFrame f;
  f.kind = NetlinkFrame::Kind::kError;
  f.seq = seq;
  f.error = error;
  f.extack_msg = std::move(extack);
  return f;
}
inline NetlinkFrame DoneFrame(uint32_t seq, int error = 0) {
  NetlinkFrame f;
  f.kind = NetlinkFrame::Kind::kDone;
  f.seq = seq;
  f.error = error;
  return f;
}

class FakeKernel {
 public:
  // The world.
  std::vector<GenlMessage> interfaces;
  std::vector<GenlMessage> wiphy_parts;
  std::vector<GenlMessage> scan_results;
  int trigger_error = 0;         // TRIGGER_SCAN's answer
  int dump_error = 0;            // GET_INTERFACE's answer instead of the dump
  bool drop_dumps = false;       // GET_INTERFACE gets no answer at all
  std::deque<int> start_errors;  // PEER_MEASUREMENT_START answers in order (then 0)
  std::string start_extack;
  bool up = true;  // false: NEED_WDEV_UP commands get -ENETDOWN
  // Not 0: an accepted TRIGGER_SCAN is followed by NEW_SCAN_RESULTS for this ifindex.
  uint32_t finish_scans_on = 0;
  // Called after an accepted PEER_MEASUREMENT_START's ACK, with its cookie (to answer it).
  std::function<void(FakeKernel&, uint64_t cookie)> on_start;
  uint64_t next_cookie = 1;

  // What happened.
  std::vector<Sent> sent;
  int opened = 0;
  int open_sessions = 0;
  std::optional<DriverInfo> driver_info = DriverInfo{"fakewifi", "1.0"};  // nullopt: refused
  int driver_info_reads = 0;
  std::string driver_info_name;  // the interface name the last read was for
  std::map<int, FakeChannel*> channels;

  std::vector<Sent> SentCommands(uint8_t cmd) const {
    std::vector<Sent> out;
    for (const Sent& s : sent) {
      if (s.message.cmd == cmd) out.push_back(s);
    }
    return out;
  }
  FakeChannel* Channel(ChannelKind kind) {
    FakeChannel* last = nullptr;
    for (auto& [id, c] : channels) {
      if (c->kind() == kind) last = c;
    }
    return last;
  }
  void Event(const GenlMessage& m) {
    if (FakeChannel* c = Channel(ChannelKind::kEvents)) c->Deliver(DataFrame(m));
  }
  void FinishScan(uint32_t ifindex, uint8_t cmd = NL80211_CMD_NEW_SCAN_RESULTS) {
    Event(ScanNoticeMessage(cmd, ifindex));
  }
  void PmsrResult(uint64_t cookie, const PeerSpec& peer) {
    if (FakeChannel* c = Channel(ChannelKind::kMeasurement))
      c->Deliver(DataFrame(PmsrResultMessage(cookie, peer)));
  }
  void PmsrComplete(uint64_t cookie) {
    if (FakeChannel* c = Channel(ChannelKind::kMeasurement))
      c->Deliver(DataFrame(PmsrCompleteMessage(cookie)));
  }

  void OnSend(FakeChannel* channel, const GenlMessage& m, uint16_t flags, uint32_t seq) {
    sent.push_back({channel->kind(), m, flags, seq});
    switch (m.cmd) {
      case NL80211_CMD_GET_INTERFACE:
        if (dump_error) {
          channel->Deliver(ErrorFrame(seq, dump_error));
          break;
        }
        if (drop_dumps) break;  // the answer is lost (a receive overrun)
        for (const GenlMessage& i : interfaces) channel->Deliver(DataFrame(i, seq));
        channel->Deliver(DoneFrame(seq));
        break;
      case NL80211_CMD_GET_WIPHY:
        for (const GenlMessage& w : wiphy_parts) channel->Deliver(DataFrame(w, seq));
        channel->Deliver(DoneFrame(seq));
        break;
      case NL80211_CMD_GET_SCAN:
        for (const GenlMessage& b : scan_results) channel->Deliver(DataFrame(b, seq));
        channel->Deliver(DoneFrame(seq));
        break;
      case NL80211_CMD_TRIGGER_SCAN:
        if (!up) {
          channel->Deliver(ErrorFrame(seq, -ENETDOWN));
        } else if (trigger_error) {
          channel->Deliver(ErrorFrame(seq, trigger_error));
        } else {
          channel->Deliver(AckFrame(seq));
          if (finish_scans_on) FinishScan(finish_scans_on);
        }
        break;
      case NL80211_CMD_PEER_MEASUREMENT_START: {
        int error = 0;
        if (!up) {
          error = -ENETDOWN;
        } else if (!start_errors.empty()) {
          error = start_errors.front();
          start_errors.pop_front();
        }
        if (error) {
          channel->Deliver(ErrorFrame(seq, error, start_extack));
        } else {
          const uint64_t cookie = next_cookie++;
          channel->Deliver(AckFrame(seq, cookie));
          if (on_start) on_start(*this, cookie);
        }
        break;
      }
      default:
        channel->Deliver(ErrorFrame(seq, -EOPNOTSUPP));
    }
  }
};

class FakeFactory final : public ChannelFactory {
 public:
  explicit FakeFactory(FakeKernel* kernel) : kernel_(kernel) {}
  core::Result<std::unique_ptr<Channel>> Open(ChannelKind kind) override {
    const int id = ++kernel_->opened;
    auto channel = std::make_unique<FakeChannel>(kernel_, kind, id);
    kernel_->channels[id] = channel.get();
    if (kind == ChannelKind::kMeasurement) ++kernel_->open_sessions;
    return std::unique_ptr<Channel>(std::move(channel));
  }
  core::Result<DriverInfo> ReadDriverInfo(const std::string& name) override {
    ++kernel_->driver_info_reads;
    kernel_->driver_info_name = name;
    if (!kernel_->driver_info) {
      return core::MakeError(core::ErrorCode::kIo, "ETHTOOL_GDRVINFO on " + name + ": refused");
    }
    return *kernel_->driver_info;
  }

 private:
  FakeKernel* kernel_;
};

inline FakeChannel::~FakeChannel() {
  kernel_->channels.erase(id_);
  if (kind_ == ChannelKind::kMeasurement) --kernel_->open_sessions;
}

inline core::Result<uint32_t> FakeChannel::Send(const GenlMessage& message, uint16_t flags) {
  const uint32_t seq = seq_++;
  kernel_->OnSend(this, message, flags, seq);
  return seq;
}

}  // namespace rttloc::nl80211::testing

#endif  // RTTLOC_TESTS_NL80211_FAKE_KERNEL_H_
