// The replay file format (DESIGN.md sec. 4): JSON Lines, a header line then scan, range, truth and
// device events ordered by t (seconds, monotonic). Parsing is strict and names file, line and key.
#ifndef RTTLOC_CORE_REPLAY_H_
#define RTTLOC_CORE_REPLAY_H_

#include <filesystem>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "core/ranging.h"
#include "core/result.h"

namespace rttloc::core {

struct ReplayHeader {
  std::string site;    // site file, relative to the replay's folder (may be empty)
  std::string source;  // free text: where the recording came from
};

// The Wi-Fi device the scans and ranges after it come from (DeviceIdentity::name), as
// `rttlocd --record` writes it when the nl80211 backend chooses an interface.
struct DeviceEvent {
  double t_s = 0.0;
  std::string device;  // never empty

  bool operator==(const DeviceEvent&) const = default;
};

struct Replay {
  ReplayHeader header;
  // Each list is ordered by t; the file interleaves them in t order.
  std::vector<ScanEvent> scans;
  std::vector<RangeEvent> ranges;
  std::vector<TruthEvent> truth;
  std::vector<DeviceEvent> devices;

  double EndTime() const;  // t of the last scan, range or truth event, 0 if none
  // The device the recording starts with: that of a device event no later than its first scan or
  // range; empty when it does not say.
  std::string FirstDevice() const;
};

Result<Replay> ParseReplay(std::string_view text, const std::string& source);
Result<Replay> LoadReplay(const std::filesystem::path& path);

// The site a replay's header names, resolved against the replay's folder; empty if none.
std::filesystem::path ReplaySitePath(const Replay& replay,
                                     const std::filesystem::path& replay_path);

// Writes replay lines. Numbers are rounded to what the hardware resolves (cm, 0.1 dB, us) so
// simulated recordings stay compact.
class ReplayWriter {
 public:
  explicit ReplayWriter(std::ostream& out) : out_(out) {}

  void WriteHeader(const ReplayHeader& header);
  void Write(const ScanEvent& event);
  void Write(const RangeEvent& event);
  void Write(const TruthEvent& event);
  void Write(const DeviceEvent& event);

 private:
  std::ostream& out_;
};

// Writes a whole replay, events merged in t order (device, scan, range, then truth at equal t).
std::string ReplayToText(const Replay& replay);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_REPLAY_H_
