// Importer for the "RTT indoor localization data set" (github.com/haiyaoyu/RTT-Indoor-localization-
// data-set, MIT; a copy of three venues is in data/rtt-walks, see docs/datasets.md): Android
// two-sided FTM ranges recorded on walks with ground truth. One venue folder (an AP table
// AP_idx*.csv and walk CSVs in any sub-folders) becomes a Site and one Replay per walk file.
//
// Columns are found by name, never by position: "M<n> Time Stamp (ms)", "AP<k> True Distance (m)",
// "AP<k> RTT Distance (m)", "AP<k> RTT std (m)", "AP<k> RSS (dBm)", and either "M<n> Ground Truth"
// ("[x, y]") or "M<n> Ground Truth_x" / "_y". Other columns (IMU, user, circle) are ignored.
// An AP whose four fields are all 0 was not ranged in that epoch. An AP of the table that no walk
// of the venue ranged is a placeholder row and is dropped with a warning. Timestamps must not go
// back within a file (a file that does is rejected, not sorted: a jump back means concatenated or
// restarted walks, and sorting would interleave them).
#ifndef RTTLOC_CORE_IMPORT_RTT_WALKS_H_
#define RTTLOC_CORE_IMPORT_RTT_WALKS_H_

#include <filesystem>
#include <string>
#include <vector>

#include "core/replay.h"
#include "core/result.h"
#include "core/site.h"

namespace rttloc::core {

// What the data set does not record, and how the output is laid out.
struct RttWalksOptions {
  // The data set's true distances are 2-D, so the APs are put at the device height.
  double ap_height_m = 1.2;
  double device_height_m = 1.2;
  double bounds_margin_m = 3.0;
  int freq_mhz = 5180;  // band and bandwidth are not recorded; Google Wifi ranges at 5 GHz, 80 MHz
  int bw_mhz = 80;
  double scan_interval_s = 3.0;       // synthesised scans: one at the first epoch, then this often
  double ap_check_tolerance_m = 0.3;  // warn when an AP's coordinates disagree with True Distance
};

struct RttWalk {
  std::filesystem::path
      source;               // the walk CSV as found (venue folder joined with its relative path)
  std::string relative;     // its path inside the venue folder, '/'-separated: "3/313.csv"
  std::string replay_file;  // output name: "<venue>-<file stem>.replay.jsonl"
  Replay replay;
  size_t epochs =
      0;  // rows of the CSV; each gives one range event (maybe empty) and one truth line
  size_t ranges = 0;  // successful range results
};

struct RttWalksVenue {
  std::string name;       // the venue folder's name, verbatim: the site's name
  std::string site_file;  // output name: "<venue>.site.json"
  Site site;
  std::vector<RttWalk> walks;            // ordered by relative path
  std::vector<std::string> dropped_aps;  // AP table rows never ranged in any walk ("AP3")
  std::vector<std::string> warnings;     // one line each, naming the venue and the AP or file
  size_t epochs = 0;
  size_t ranges = 0;
};

// The synthesised BSSID of AP k: 02:72:74:00:00:<k> (one locally administered OUI for all APs).
MacAddress RttWalksBssid(int ap_index);

// Reads and converts one venue folder. Errors name the file and its line and column (or the key).
Result<RttWalksVenue> ImportRttWalksVenue(const std::filesystem::path& venue_dir,
                                          const RttWalksOptions& options = {});

// Writes the site file and the replays into `out_dir` (which must exist); returns the paths
// written.
Result<std::vector<std::filesystem::path>> WriteRttWalksVenue(const RttWalksVenue& venue,
                                                              const std::filesystem::path& out_dir);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_IMPORT_RTT_WALKS_H_
