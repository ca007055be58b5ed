// Importer for uji-rtt-eval (github.com/matey97/evaluation-wifi-rtt, Universitat Jaume I, data
// under ODC-By 1.0; a copy is in data/uji-rtt-eval, see docs/datasets.md): two-sided FTM ranges
// from Android phones held still at tape-measured distances. The data set gives distances, not
// coordinates, so the importer lays the scenes out:
//
// - "ranging" (01_rtt-poco.csv, 01_rtt-xiaomi-m2007.csv, 02_rtt-orientations.csv): one AP per
//   phone, the phone at the row's Real Distance along +x from it. Each distance of a file is one
//   truth point; a file's distances follow each other in the file's order, 1 s apart.
// - "lab" (04_P1-rtt.csv .. 04_P3-rtt.csv): 3 points ranging to 4 APs, with the 12 true distances
//   of 04_rtt-multiple-emitters.csv. They fit one plane layout exactly (the authors computed them
//   from 2-D coordinates), which the importer solves for: AP1 at the origin, AP2 on +x, P1 at
//   y > 0. That layout is unique up to this choice; the import fails if the distances do not fit a
//   layout within a millimetre.
//
// Columns are found by name. A row with Status other than 0 is a failed range. Band and bandwidth
// are not recorded (the 04 files have empty columns for them): every result says 5180 MHz, 80 MHz,
// as for rtt-walks. Scans, which the data set does not have, are synthesised from the ranges so
// that a replay can be evaluated.
#ifndef RTTLOC_CORE_IMPORT_UJI_RTT_EVAL_H_
#define RTTLOC_CORE_IMPORT_UJI_RTT_EVAL_H_

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/replay.h"
#include "core/result.h"
#include "core/site.h"

namespace rttloc::core {

struct UjiOptions {
  double height_m = 1.2;  // APs and phones at one height: the true distances are 2-D
  int freq_mhz = 5180;
  int bw_mhz = 80;
  double scan_interval_s = 3.0;
  double point_gap_s = 1.0;  // between two distances of one file
  double layout_tolerance_m = 1e-3;
  double bounds_margin_m = 3.0;
};

struct UjiRecording {
  std::string source;       // the CSV's file name: "04_P1-rtt.csv"
  std::string replay_file;  // "uji-lab-P1.replay.jsonl"
  Replay replay;
  size_t points = 0;    // distinct truth positions
  size_t ranges = 0;    // successful results
  size_t failures = 0;  // rows with Status other than 0
};

struct UjiScene {
  std::string site_file;  // "uji-ranging.site.json", "uji-lab.site.json"
  Site site;
  std::vector<UjiRecording> recordings;
};

struct UjiDataSet {
  UjiScene ranging;
  UjiScene lab;
  double lab_layout_rms_m = 0.0;  // how far the solved layout is from the 12 distances
};

// The lab's 12 true distances, [point P1..P3][AP1..AP4], in metres.
using UjiLabDistances = std::array<std::array<double, 4>, 3>;

struct UjiLabLayout {
  std::array<Eigen::Vector2d, 4> aps;
  std::array<Eigen::Vector2d, 3> points;
  double rms_m = 0.0;  // RMS of layout distance minus true distance
};

// The plane layout of 4 APs and 3 points closest to the distances (Levenberg-Marquardt from 64
// fixed starts), in the gauge AP1 at the origin, AP2 on +x, P1 at y >= 0.
UjiLabLayout SolveUjiLabLayout(const UjiLabDistances& true_m);

Result<UjiDataSet> ImportUjiRttEval(const std::filesystem::path& folder,
                                    const UjiOptions& options = {});

// Writes both scenes' site files and replays into `out_dir` (which must exist).
Result<std::vector<std::filesystem::path>> WriteUjiRttEval(const UjiDataSet& data,
                                                           const std::filesystem::path& out_dir);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_IMPORT_UJI_RTT_EVAL_H_
