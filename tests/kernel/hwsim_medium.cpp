// A test medium for mac80211_hwsim (Linux >= 6.4): creates radios with the peer-measurement (FTM)
// capability, and as the registered medium relays frames between radios (so scans keep working)
// and answers HWSIM_CMD_START_PMSR with HWSIM_CMD_REPORT_PMSR from a scenario: APs at known
// positions, a device walking back and forth, RTT = 2 d / c plus Gaussian noise. hwsim sends no
// FTM frames itself: the numbers are ours, the plumbing (nl80211, cfg80211, hwsim) is the kernel's.
//
//   hwsim-medium new-radio            prints the new radio's index
//   hwsim-medium del-radio IDX
//   hwsim-medium medium SCENARIO RADIOS [--hang-after N]
//     RADIOS: comma-separated radio indices to relay frames between (addresses 42:00:00:00:ii:00)
//     --hang-after N: stop answering after N measurements (the next one stays pending)
//   Scenario lines: "ap BSSID X Y Z", "walk X0 Y0 X1 Y1 Z SPEED_MPS", "noise_m SD", "seed N".
//   Each answered measurement logs "truth <boottime s> x y z" on stdout.
#include <errno.h>
#include <linux/nl80211.h>
#include <netlink/genl/ctrl.h>
#include <netlink/genl/genl.h>
#include <netlink/netlink.h>
#include <netlink/socket.h>
#include <signal.h>
#include <sys/socket.h>
#include <time.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/mac.h"
#include "nl80211/attr.h"
#include "nl80211/codec.h"
#include "nl80211/netlink.h"

namespace {

using namespace rttloc;
using nl80211::AttrWriter;
using nl80211::Bytes;
using nl80211::ByteView;

// drivers/net/wireless/virtual/mac80211_hwsim.h (Linux 6.6).
enum : uint8_t {
  HWSIM_CMD_REGISTER = 1,
  HWSIM_CMD_FRAME = 2,
  HWSIM_CMD_TX_INFO_FRAME = 3,
  HWSIM_CMD_NEW_RADIO = 4,
  HWSIM_CMD_DEL_RADIO = 5,
  HWSIM_CMD_START_PMSR = 9,
  HWSIM_CMD_ABORT_PMSR = 10,
  HWSIM_CMD_REPORT_PMSR = 11,
};
enum : uint16_t {
  HWSIM_ATTR_ADDR_RECEIVER = 1,
  HWSIM_ATTR_ADDR_TRANSMITTER = 2,
  HWSIM_ATTR_FRAME = 3,
  HWSIM_ATTR_FLAGS = 4,
  HWSIM_ATTR_RX_RATE = 5,
  HWSIM_ATTR_SIGNAL = 6,
  HWSIM_ATTR_TX_INFO = 7,
  HWSIM_ATTR_COOKIE = 8,
  HWSIM_ATTR_RADIO_ID = 10,
  HWSIM_ATTR_FREQ = 19,
  HWSIM_ATTR_PMSR_SUPPORT = 26,
  HWSIM_ATTR_PMSR_REQUEST = 27,
  HWSIM_ATTR_PMSR_RESULT = 28,
};
constexpr uint32_t HWSIM_TX_CTL_NO_ACK = 1 << 1;
constexpr uint32_t HWSIM_TX_STAT_ACK = 1 << 2;

volatile sig_atomic_t g_stop = 0;

double Boottime() {
  timespec ts{};
  clock_gettime(CLOCK_BOOTTIME, &ts);
  return static_cast<double>(ts.tv_sec) + ts.tv_nsec * 1e-9;
}

struct Socket {
  nl_sock* sk = nullptr;
  int family = -1;
  uint32_t seq = 1;
  ~Socket() {
    if (sk) nl_socket_free(sk);
  }
  bool Open() {
    sk = nl_socket_alloc();
    if (!sk || genl_connect(sk) < 0) return false;
    family = genl_ctrl_resolve(sk, "MAC80211_HWSIM");
    if (family < 0) {
      std::fprintf(stderr, "hwsim-medium: generic netlink family MAC80211_HWSIM not found\n");
      return false;
    }
    nl_socket_set_buffer_size(sk, 4 << 20, 4 << 20);
    return true;
  }
  int Send(uint8_t cmd, const Bytes& attrs, uint16_t flags = 0) {
    const Bytes d =
        nl80211::EncodeRequest(static_cast<uint16_t>(family), flags, seq++, 0, {cmd, attrs});
    return static_cast<int>(::send(nl_socket_get_fd(sk), d.data(), d.size(), 0));
  }
  // Waits for the ACK / error of the last request: returns its error field (hwsim puts the new
  // radio's index there).
  int Ack() {
    Bytes buffer(65536);
    for (;;) {
      const ssize_t got = ::recv(nl_socket_get_fd(sk), buffer.data(), buffer.size(), 0);
      if (got < 0) return -errno;
      auto frames = nl80211::DecodeDatagram(ByteView(buffer.data(), static_cast<size_t>(got)));
      if (!frames) return -EBADMSG;
      for (const auto& f : *frames) {
        if (f.kind == nl80211::NetlinkFrame::Kind::kAck) return 0;
        if (f.kind == nl80211::NetlinkFrame::Kind::kError) {
          if (!f.extack_msg.empty())
            std::fprintf(stderr, "hwsim-medium: kernel: %s\n", f.extack_msg.c_str());
          return f.error;
        }
      }
    }
  }
};

int NewRadio() {
  Socket s;
  if (!s.Open()) return 1;
  AttrWriter w;
  const size_t pmsr = w.BeginNested(HWSIM_ATTR_PMSR_SUPPORT);
  w.PutU32(NL80211_PMSR_ATTR_MAX_PEERS, 4);
  const size_t types = w.BeginNested(NL80211_PMSR_ATTR_TYPE_CAPA);
  const size_t ftm = w.BeginNested(NL80211_PMSR_TYPE_FTM);
  w.PutFlag(NL80211_PMSR_FTM_CAPA_ATTR_ASAP);
  w.PutFlag(NL80211_PMSR_FTM_CAPA_ATTR_NON_ASAP);
  w.PutU32(NL80211_PMSR_FTM_CAPA_ATTR_PREAMBLES,
           (1 << NL80211_PREAMBLE_LEGACY) | (1 << NL80211_PREAMBLE_HT) |
               (1 << NL80211_PREAMBLE_VHT) | (1 << NL80211_PREAMBLE_HE));
  w.PutU32(NL80211_PMSR_FTM_CAPA_ATTR_BANDWIDTHS,
           (1 << NL80211_CHAN_WIDTH_20_NOHT) | (1 << NL80211_CHAN_WIDTH_20) |
               (1 << NL80211_CHAN_WIDTH_40) | (1 << NL80211_CHAN_WIDTH_80));
  w.EndNested(ftm);
  w.EndNested(types);
  w.EndNested(pmsr);
  s.Send(HWSIM_CMD_NEW_RADIO, w.bytes(), nl80211::kNlmFAck);
  const int idx = s.Ack();
  if (idx < 0) {
    std::fprintf(stderr, "hwsim-medium: HWSIM_CMD_NEW_RADIO failed: %s\n", std::strerror(-idx));
    return 1;
  }
  std::printf("%d\n", idx);
  return 0;
}

int DelRadio(int idx) {
  Socket s;
  if (!s.Open()) return 1;
  AttrWriter w;
  w.PutU32(HWSIM_ATTR_RADIO_ID, static_cast<uint32_t>(idx));
  s.Send(HWSIM_CMD_DEL_RADIO, w.bytes(), nl80211::kNlmFAck);
  const int err = s.Ack();
  if (err < 0) {
    std::fprintf(stderr, "hwsim-medium: HWSIM_CMD_DEL_RADIO failed: %s\n", std::strerror(-err));
    return 1;
  }
  return 0;
}

struct Scenario {
  std::map<core::MacAddress, Eigen::Vector3d> aps;
  Eigen::Vector2d from{0, 0}, to{0, 0};
  double z = 1.0, speed_mps = 0.0, noise_m = 0.0;
  unsigned seed = 1;

  // Back and forth between `from` and `to`.
  Eigen::Vector3d DeviceAt(double t_s) const {
    const double length = (to - from).norm();
    Eigen::Vector2d p = from;
    if (length > 0 && speed_mps > 0) {
      double s = std::fmod(t_s * speed_mps, 2 * length);
      if (s > length) s = 2 * length - s;
      p = from + (to - from) * (s / length);
    }
    return {p.x(), p.y(), z};
  }
};

bool LoadScenario(const std::string& path, Scenario& out) {
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string word;
    if (!(s >> word) || word[0] == '#') continue;
    if (word == "ap") {
      std::string mac;
      double x, y, z;
      if (!(s >> mac >> x >> y >> z)) return false;
      auto parsed = core::ParseMac(mac);
      if (!parsed) return false;
      out.aps[*parsed] = {x, y, z};
    } else if (word == "walk") {
      if (!(s >> out.from.x() >> out.from.y() >> out.to.x() >> out.to.y() >> out.z >>
            out.speed_mps))
        return false;
    } else if (word == "noise_m") {
      s >> out.noise_m;
    } else if (word == "seed") {
      s >> out.seed;
    } else {
      return false;
    }
  }
  return true;
}

core::MacAddress RadioAddress(int idx) {
  core::MacAddress mac;
  mac.bytes = {0x42, 0, 0, 0, static_cast<uint8_t>(idx), 0};
  return mac;
}

class Medium {
 public:
  Medium(Scenario scenario, std::vector<int> radios, int hang_after)
      : scenario_(std::move(scenario)),
        radios_(std::move(radios)),
        hang_after_(hang_after),
        rng_(scenario_.seed) {}

  int Run() {
    if (!s_.Open()) return 1;
    s_.Send(HWSIM_CMD_REGISTER, {}, nl80211::kNlmFAck);
    if (int err = s_.Ack(); err < 0) {
      std::fprintf(stderr, "hwsim-medium: HWSIM_CMD_REGISTER failed: %s\n", std::strerror(-err));
      return 1;
    }
    start_s_ = Boottime();
    std::printf("registered radios %zu\n", radios_.size());
    std::fflush(stdout);
    Bytes buffer(1 << 17);
    while (!g_stop) {
      const ssize_t got = ::recv(nl_socket_get_fd(s_.sk), buffer.data(), buffer.size(), 0);
      if (got < 0) {
        if (errno == EINTR) continue;
        if (errno == ENOBUFS) continue;  // frames were dropped: a lossy medium is still a medium
        std::fprintf(stderr, "hwsim-medium: recv: %s\n", std::strerror(errno));
        return 1;
      }
      auto frames = nl80211::DecodeDatagram(ByteView(buffer.data(), static_cast<size_t>(got)));
      if (!frames) continue;
      for (const auto& f : *frames) {
        if (f.kind != nl80211::NetlinkFrame::Kind::kData) continue;
        if (f.message.cmd == HWSIM_CMD_FRAME) {
          Relay(f.message.attrs);
        } else if (f.message.cmd == HWSIM_CMD_START_PMSR) {
          AnswerPmsr(f.message.attrs);
        } else if (f.message.cmd == HWSIM_CMD_ABORT_PMSR) {
          std::printf("abort\n");
          std::fflush(stdout);
        }
      }
    }
    return 0;
  }

 private:
  void Relay(ByteView attrs) {
    auto split = nl80211::SplitAttrs(attrs, "frame");
    if (!split) return;
    ByteView tx, frame, tx_info, cookie;
    uint32_t flags = 0, freq = 0;
    for (const auto& a : *split) {
      if (a.type == HWSIM_ATTR_ADDR_TRANSMITTER) tx = a.payload;
      if (a.type == HWSIM_ATTR_FRAME) frame = a.payload;
      if (a.type == HWSIM_ATTR_TX_INFO) tx_info = a.payload;
      if (a.type == HWSIM_ATTR_COOKIE) cookie = a.payload;
      if (a.type == HWSIM_ATTR_FLAGS) flags = static_cast<uint32_t>(nl80211::ReadLe(a.payload));
      if (a.type == HWSIM_ATTR_FREQ) freq = static_cast<uint32_t>(nl80211::ReadLe(a.payload));
    }
    if (tx.size() != 6 || frame.empty()) return;
    for (int idx : radios_) {
      const core::MacAddress rx = RadioAddress(idx);
      if (std::equal(tx.begin(), tx.end(), rx.bytes.begin())) continue;
      AttrWriter w;
      w.PutMac(HWSIM_ATTR_ADDR_RECEIVER, rx);
      w.Put(HWSIM_ATTR_FRAME, frame);
      w.PutU32(HWSIM_ATTR_RX_RATE, 1);
      w.PutU32(HWSIM_ATTR_SIGNAL, static_cast<uint32_t>(-45));
      if (freq) w.PutU32(HWSIM_ATTR_FREQ, freq);
      s_.Send(HWSIM_CMD_FRAME, w.bytes());
    }
    if (cookie.size() == 8 && !tx_info.empty()) {
      AttrWriter w;
      w.Put(HWSIM_ATTR_ADDR_TRANSMITTER, tx);
      w.PutU32(HWSIM_ATTR_FLAGS, (flags & HWSIM_TX_CTL_NO_ACK) ? flags : flags | HWSIM_TX_STAT_ACK);
      w.PutU32(HWSIM_ATTR_SIGNAL, static_cast<uint32_t>(-45));
      w.Put(HWSIM_ATTR_TX_INFO, tx_info);
      w.Put(HWSIM_ATTR_COOKIE, cookie);
      s_.Send(HWSIM_CMD_TX_INFO_FRAME, w.bytes());
    }
  }

  void AnswerPmsr(ByteView attrs) {
    ++requests_;
    auto split = nl80211::SplitAttrs(attrs, "START_PMSR");
    if (!split) return;
    ByteView tx, request;
    for (const auto& a : *split) {
      if (a.type == HWSIM_ATTR_ADDR_TRANSMITTER) tx = a.payload;
      if (a.type == HWSIM_ATTR_PMSR_REQUEST) request = a.payload;
    }
    if (hang_after_ >= 0 && requests_ > hang_after_) {
      std::printf("hanging with request %d pending\n", requests_);
      std::fflush(stdout);
      return;
    }
    // PMSR_REQUEST { PEER_MEASUREMENTS { TIMEOUT, PEERS{peer}, PEERS{peer}, ... } }: hwsim repeats
    // NL80211_PMSR_ATTR_PEERS once per peer.
    std::vector<nl80211::FtmPeerRequest> peers;
    std::string layout;
    CollectPeers(request, 0, peers, layout);
    if (peers.empty() || layout.find("strict:") != std::string::npos) {
      std::printf("request layout %s\n", layout.c_str());
    }
    const double now = Boottime();
    const Eigen::Vector3d device = scenario_.DeviceAt(now - start_s_);
    std::printf("truth %.3f %.3f %.3f %.3f\n", now, device.x(), device.y(), device.z());
    std::normal_distribution<double> noise(0.0, scenario_.noise_m);
    AttrWriter w;
    w.Put(HWSIM_ATTR_ADDR_TRANSMITTER, tx);
    const size_t result = w.BeginNested(HWSIM_ATTR_PMSR_RESULT);
    const size_t list = w.BeginNested(NL80211_PMSR_ATTR_PEERS);
    uint16_t index = 1;
    for (const auto& peer : peers) {
      const size_t item = w.BeginNested(index++);
      w.PutMac(NL80211_PMSR_PEER_ATTR_ADDR, peer.addr);
      const size_t resp = w.BeginNested(NL80211_PMSR_PEER_ATTR_RESP);
      auto ap = scenario_.aps.find(peer.addr);
      w.PutU32(NL80211_PMSR_RESP_ATTR_STATUS, ap == scenario_.aps.end()
                                                  ? NL80211_PMSR_STATUS_FAILURE
                                                  : NL80211_PMSR_STATUS_SUCCESS);
      w.PutU64(NL80211_PMSR_RESP_ATTR_HOST_TIME, static_cast<uint64_t>(now * 1e9));
      w.PutFlag(NL80211_PMSR_RESP_ATTR_FINAL);
      const size_t data = w.BeginNested(NL80211_PMSR_RESP_ATTR_DATA);
      const size_t ftm = w.BeginNested(NL80211_PMSR_TYPE_FTM);
      if (ap == scenario_.aps.end()) {
        w.PutU32(NL80211_PMSR_FTM_RESP_ATTR_FAIL_REASON, NL80211_PMSR_FTM_FAILURE_NO_RESPONSE);
      } else {
        const double d = (ap->second - device).norm();
        const double measured_m = std::max(0.1, d + noise(rng_));
        // hwsim's result policy: BURST_INDEX u16, the counts u32, the u8 fields as u8.
        w.PutU16(NL80211_PMSR_FTM_RESP_ATTR_BURST_INDEX, 0);
        w.PutU32(NL80211_PMSR_FTM_RESP_ATTR_NUM_FTMR_ATTEMPTS, peer.ftms_per_burst);
        w.PutU32(NL80211_PMSR_FTM_RESP_ATTR_NUM_FTMR_SUCCESSES, peer.ftms_per_burst);
        w.PutU8(NL80211_PMSR_FTM_RESP_ATTR_NUM_BURSTS_EXP, 0);
        w.PutU8(NL80211_PMSR_FTM_RESP_ATTR_BURST_DURATION, 15);
        w.PutU8(NL80211_PMSR_FTM_RESP_ATTR_FTMS_PER_BURST, peer.ftms_per_burst);
        // -45 dBm at 1 m, 20 dB per decade, in 1/2 dBm.
        w.PutU32(NL80211_PMSR_FTM_RESP_ATTR_RSSI_AVG,
                 static_cast<uint32_t>(
                     static_cast<int32_t>(2 * (-45 - 20 * std::log10(std::max(1.0, d))))));
        // RTT only, as iwlwifi reports it.
        const double rtt_ps = 2 * measured_m / 299792458.0 * 1e12;
        w.PutU64(NL80211_PMSR_FTM_RESP_ATTR_RTT_AVG, static_cast<uint64_t>(std::llround(rtt_ps)));
        const double sd_ps = 2 * std::max(0.05, scenario_.noise_m) / 299792458.0 * 1e12;
        w.PutU64(NL80211_PMSR_FTM_RESP_ATTR_RTT_VARIANCE, static_cast<uint64_t>(sd_ps * sd_ps));
      }
      w.EndNested(ftm);
      w.EndNested(data);
      w.EndNested(resp);
      w.EndNested(item);
    }
    w.EndNested(list);
    w.EndNested(result);
    s_.Send(HWSIM_CMD_REPORT_PMSR, w.bytes());
    std::printf("answered %d peers %zu\n", requests_, peers.size());
    std::fflush(stdout);
  }

  static std::optional<nl80211::FtmPeerRequest> LoosePeer(ByteView nest) {
    auto attrs = nl80211::SplitAttrs(nest, "peer");
    if (!attrs) return std::nullopt;
    for (const auto& a : *attrs) {
      if (a.type == NL80211_PMSR_PEER_ATTR_ADDR && a.payload.size() == 6) {
        nl80211::FtmPeerRequest peer;
        std::copy(a.payload.begin(), a.payload.end(), peer.addr.bytes.begin());
        peer.ftms_per_burst = 2;
        return peer;
      }
    }
    return std::nullopt;
  }

  // Finds the peer nests wherever they sit: hwsim forwards { PEER_MEASUREMENTS { TIMEOUT,
  // PEERS{peer}, PEERS{peer}, ... } } (a peer per PEERS), the uapi nests them as an indexed array.
  static void CollectPeers(ByteView nest, int depth, std::vector<nl80211::FtmPeerRequest>& out,
                           std::string& layout) {
    auto attrs = nl80211::SplitAttrs(nest, "PMSR request");
    if (!attrs || depth > 3) return;
    layout += "{";
    for (const auto& a : *attrs) {
      layout += std::to_string(a.type) + " ";
      if (a.type == NL80211_PMSR_ATTR_PEERS) {
        auto peer = nl80211::ParseFtmPeerRequest(a.payload);
        if (peer) {
          out.push_back(*peer);
          continue;
        }
        // hwsim writes some request fields wider than the nl80211 policy (the strict parser says
        // which); the medium needs only the address.
        if (layout.find("strict:") == std::string::npos)
          layout += "strict: " + peer.error().message + " ";
        if (auto loose = LoosePeer(a.payload)) {
          out.push_back(*loose);
          continue;
        }
        auto items = nl80211::SplitAttrs(a.payload, "peers");
        if (!items) continue;
        for (const auto& item : *items) {
          if (auto parsed = nl80211::ParseFtmPeerRequest(item.payload)) out.push_back(*parsed);
        }
      } else if (a.type == NL80211_ATTR_PEER_MEASUREMENTS ||
                 (depth == 0 && a.payload.size() >= 4)) {
        CollectPeers(a.payload, depth + 1, out, layout);
      }
    }
    layout += "}";
  }

  Socket s_;
  Scenario scenario_;
  std::vector<int> radios_;
  int hang_after_;
  int requests_ = 0;
  double start_s_ = 0.0;
  std::mt19937 rng_;
};

}  // namespace

int main(int argc, char** argv) {
  signal(SIGTERM, [](int) { g_stop = 1; });
  signal(SIGINT, [](int) { g_stop = 1; });
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.size() == 1 && args[0] == "new-radio") return NewRadio();
  if (args.size() == 2 && args[0] == "del-radio") return DelRadio(std::atoi(args[1].c_str()));
  if (args.size() >= 3 && args[0] == "medium") {
    Scenario scenario;
    if (!LoadScenario(args[1], scenario)) {
      std::fprintf(stderr, "hwsim-medium: cannot read scenario %s\n", args[1].c_str());
      return 2;
    }
    std::vector<int> radios;
    std::stringstream list(args[2]);
    std::string item;
    while (std::getline(list, item, ',')) radios.push_back(std::atoi(item.c_str()));
    int hang_after = -1;
    if (args.size() >= 5 && args[3] == "--hang-after") hang_after = std::atoi(args[4].c_str());
    return Medium(std::move(scenario), std::move(radios), hang_after).Run();
  }
  std::fprintf(
      stderr,
      "usage: hwsim-medium new-radio | del-radio IDX | medium SCENARIO RADIOS [--hang-after N]\n");
  return 2;
}
