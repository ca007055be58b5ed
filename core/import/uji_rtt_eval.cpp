#include "core/import/uji_rtt_eval.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <optional>
#include <set>

#include <Eigen/Dense>

#include "core/band.h"
#include "core/file_io.h"
#include "core/import/csv.h"

namespace rttloc::core {
namespace {

namespace fs = std::filesystem;

constexpr char kDataSetName[] =
    "uji-rtt-eval (github.com/matey97/evaluation-wifi-rtt, Universitat Jaume I, ODC-By 1.0)";
constexpr std::array<const char*, 3> kRangingFiles = {"01_rtt-poco.csv", "01_rtt-xiaomi-m2007.csv",
                                                      "02_rtt-orientations.csv"};
constexpr std::array<const char*, 3> kLabPoints = {"P1", "P2", "P3"};
constexpr std::array<const char*, 4> kLabAps = {"AP1", "AP2", "AP3", "AP4"};
constexpr char kLabDistancesFile[] = "04_rtt-multiple-emitters.csv";
// The ranging scene's APs stand this far apart along y, each with its phone on its own line.
constexpr double kRangingApSpacingM = 20.0;
// A MAC is the AP of the distances table whose mean range it reproduces to this (the table's means
// are the files' means to 1e-9 mm).
constexpr double kMeanMatchToleranceMm = 0.5;
constexpr double kMaxRangeMm = 1e9;

std::string Num(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

Result<size_t> Column(const fs::path& file, const CsvTable& table, const std::string& name) {
  for (size_t c = 0; c < table.header.size(); ++c) {
    if (table.header[c] == name) return c;
  }
  return CsvLineError(file, 1, "no column '" + name + "'");
}

struct RangeColumns {
  size_t mac = 0, status = 0, distance = 0, sd = 0, attempts = 0, successes = 0;
};

Result<RangeColumns> FindRangeColumns(const fs::path& file, const CsvTable& table) {
  RangeColumns c;
  RTTLOC_ASSIGN_OR_RETURN(c.mac, Column(file, table, "AP MAC Address"));
  RTTLOC_ASSIGN_OR_RETURN(c.status, Column(file, table, "Status"));
  RTTLOC_ASSIGN_OR_RETURN(c.distance, Column(file, table, "Distance (mm)"));
  RTTLOC_ASSIGN_OR_RETURN(c.sd, Column(file, table, "Std Dev (mm)"));
  RTTLOC_ASSIGN_OR_RETURN(c.attempts, Column(file, table, "Attempted Measurements"));
  RTTLOC_ASSIGN_OR_RETURN(c.successes, Column(file, table, "Successful Measurements"));
  return c;
}

Result<int> CountField(const fs::path& file, const CsvTable& table, const CsvRow& row,
                       size_t column) {
  RTTLOC_ASSIGN_OR_RETURN(double value, CsvNumberField(file, table, row, column));
  if (value < 0 || value > 1000 || value != std::floor(value)) {
    return CsvFieldError(file, row.line, table.header, column, "want a count of 0..1000");
  }
  return static_cast<int>(value);
}

// One row as a range result: Status 0 is a success, anything else a failure (whose other fields
// may be empty).
Result<RangeResult> ParseResult(const fs::path& file, const CsvTable& table, const CsvRow& row,
                                const RangeColumns& columns, const UjiOptions& options) {
  RangeResult result;
  auto mac = ParseMac(row.fields[columns.mac]);
  if (!mac) {
    return CsvFieldError(file, row.line, table.header, columns.mac, mac.error().message);
  }
  result.bssid = *mac;
  result.mode = RangingMode::kTwoSided;
  result.freq_mhz = options.freq_mhz;
  result.bw_mhz = options.bw_mhz;
  RTTLOC_ASSIGN_OR_RETURN(double status, CsvNumberField(file, table, row, columns.status));
  if (status != 0) {
    result.status = RangeStatus::kFailed;
    result.reason = "Android RangingResult status " + Num(status);
    return result;
  }
  result.status = RangeStatus::kSuccess;
  RTTLOC_ASSIGN_OR_RETURN(double distance_mm, CsvNumberField(file, table, row, columns.distance));
  if (!(std::fabs(distance_mm) < kMaxRangeMm)) {
    return CsvFieldError(file, row.line, table.header, columns.distance, "implausible range");
  }
  RTTLOC_ASSIGN_OR_RETURN(double sd_mm, CsvNumberField(file, table, row, columns.sd));
  if (sd_mm < 0) {
    return CsvFieldError(file, row.line, table.header, columns.sd, "negative standard deviation");
  }
  RTTLOC_ASSIGN_OR_RETURN(result.attempts, CountField(file, table, row, columns.attempts));
  RTTLOC_ASSIGN_OR_RETURN(result.successes, CountField(file, table, row, columns.successes));
  if (result.successes > result.attempts) {
    return CsvFieldError(file, row.line, table.header, columns.successes,
                         "more successful than attempted measurements");
  }
  result.dist_m = distance_mm / 1000.0;
  result.dist_sd_m = sd_mm / 1000.0;
  return result;
}

// Scans every scan_interval_s from the first range on, each listing the BSSIDs ranged since the
// one before: the AP selector ranges what scans list. Levels are not recorded; the scans say
// -50 dBm, so RSSI ranging must be off ([Rssi] Use=off) when these replays are evaluated.
std::vector<ScanEvent> SynthesiseScans(const std::vector<RangeEvent>& ranges,
                                       const UjiOptions& options) {
  std::vector<ScanEvent> scans;
  if (ranges.empty()) return scans;
  size_t next = 0;
  for (double t_s = ranges.front().t_s; t_s <= ranges.back().t_s; t_s += options.scan_interval_s) {
    std::set<MacAddress> heard;
    for (; next < ranges.size() && ranges[next].t_s <= t_s; ++next) {
      for (const RangeResult& result : ranges[next].results) heard.insert(result.bssid);
    }
    ScanEvent scan;
    scan.t_s = t_s;
    for (const MacAddress& bssid : heard) {
      ScanBss bss;
      bss.bssid = bssid;
      bss.freq_mhz = options.freq_mhz;
      bss.signal_dbm = -50.0;
      bss.ftm_responder = true;
      bss.bw_mhz = options.bw_mhz;
      scan.bss.push_back(bss);
    }
    scans.push_back(std::move(scan));
  }
  return scans;
}

TruthEvent Truth(double t_s, const Eigen::Vector2d& xy, const UjiOptions& options) {
  TruthEvent truth;
  truth.t_s = t_s;
  truth.position = Eigen::Vector3d(xy.x(), xy.y(), options.height_m);
  truth.level = 0;
  truth.has_z = true;
  return truth;
}

std::string ApId(const MacAddress& mac) {
  std::string id = "ap-";
  for (char c : mac.ToString()) {
    if (c != ':') id += c;
  }
  return id;
}

std::string Source(const std::string& file) {
  return std::string(kDataSetName) + ": " + file +
         "; layout and scans synthesised by rttloc import (docs/datasets.md)";
}

void Finish(UjiRecording& recording, const std::string& site_file, const UjiOptions& options) {
  Replay& replay = recording.replay;
  replay.header.site = site_file;
  replay.header.source = Source(recording.source);
  replay.scans = SynthesiseScans(replay.ranges, options);
  std::set<std::pair<double, double>> points;
  for (const TruthEvent& truth : replay.truth)
    points.insert({truth.position.x(), truth.position.y()});
  recording.points = points.size();
  for (const RangeEvent& event : replay.ranges) {
    for (const RangeResult& result : event.results) {
      (result.status == RangeStatus::kSuccess ? recording.ranges : recording.failures) += 1;
    }
  }
}

// An 01/02 file: one AP, the phone at Real Distance (mm) from it, one block of rows per distance
// (and orientation, where the file has that column). Each block's Time (ms) starts again.
Result<UjiRecording> ParseRangingFile(const fs::path& file, const UjiOptions& options,
                                      std::map<MacAddress, Eigen::Vector2d>& ap_positions) {
  RTTLOC_ASSIGN_OR_RETURN(CsvTable table, ReadCsvFile(file));
  if (table.rows.empty()) return CsvLineError(file, 1, "no rows");
  RTTLOC_ASSIGN_OR_RETURN(RangeColumns columns, FindRangeColumns(file, table));
  RTTLOC_ASSIGN_OR_RETURN(size_t time_column, Column(file, table, "Time (ms)"));
  RTTLOC_ASSIGN_OR_RETURN(size_t real_column, Column(file, table, "Real Distance (mm)"));
  std::optional<size_t> orientation_column;
  if (auto found = Column(file, table, "Orientation")) orientation_column = *found;

  UjiRecording recording;
  recording.source = file.filename().string();
  std::optional<MacAddress> file_mac;
  std::optional<std::pair<std::string, std::string>> block;  // (real distance, orientation)
  double block_start_s = 0.0, block_first_ms = 0.0, last_t_s = -options.point_gap_s;
  Eigen::Vector2d phone_xy = Eigen::Vector2d::Zero();
  for (const CsvRow& row : table.rows) {
    RTTLOC_ASSIGN_OR_RETURN(RangeResult result, ParseResult(file, table, row, columns, options));
    if (file_mac && result.bssid != *file_mac) {
      return CsvFieldError(file, row.line, table.header, columns.mac,
                           "a second AP (" + result.bssid.ToString() + " after " +
                               file_mac->ToString() + "): want one AP per file");
    }
    if (!file_mac) {
      file_mac = result.bssid;
      if (!ap_positions.count(result.bssid)) {
        const double y_m = kRangingApSpacingM * static_cast<double>(ap_positions.size());
        ap_positions[result.bssid] = Eigen::Vector2d(0.0, y_m);
      }
    }
    RTTLOC_ASSIGN_OR_RETURN(double time_ms, CsvNumberField(file, table, row, time_column));
    const std::pair<std::string, std::string> key{
        row.fields[real_column], orientation_column ? row.fields[*orientation_column] : ""};
    if (!block || key != *block) {
      RTTLOC_ASSIGN_OR_RETURN(double real_mm, CsvNumberField(file, table, row, real_column));
      if (!(real_mm > 0 && real_mm < kMaxRangeMm)) {
        return CsvFieldError(file, row.line, table.header, real_column, "want a positive distance");
      }
      block = key;
      block_start_s = last_t_s + options.point_gap_s;
      block_first_ms = time_ms;
      phone_xy = ap_positions[*file_mac] + Eigen::Vector2d(real_mm / 1000.0, 0.0);
    }
    const double t_s = block_start_s + (time_ms - block_first_ms) / 1000.0;
    if (!recording.replay.ranges.empty() && t_s < recording.replay.ranges.back().t_s) {
      return CsvFieldError(file, row.line, table.header, time_column,
                           "time goes back within one distance");
    }
    last_t_s = t_s;
    recording.replay.truth.push_back(Truth(t_s, phone_xy, options));
    RangeEvent event;
    event.t_s = t_s;
    event.results.push_back(std::move(result));
    recording.replay.ranges.push_back(std::move(event));
  }
  return recording;
}

struct LabTable {
  UjiLabDistances true_m{};
  UjiLabDistances mean_range_mm{};  // the table's mean measured distance per (point, AP)
};

Result<size_t> IndexOf(const fs::path& file, const CsvTable& table, const CsvRow& row,
                       size_t column, const auto& names) {
  for (size_t i = 0; i < names.size(); ++i) {
    if (row.fields[column] == names[i]) return i;
  }
  return CsvFieldError(file, row.line, table.header, column,
                       "unknown name '" + row.fields[column] + "'");
}

Result<LabTable> ParseLabTable(const fs::path& file) {
  RTTLOC_ASSIGN_OR_RETURN(CsvTable table, ReadCsvFile(file));
  RTTLOC_ASSIGN_OR_RETURN(size_t point_column, Column(file, table, "Reference Position"));
  RTTLOC_ASSIGN_OR_RETURN(size_t ap_column, Column(file, table, "AP"));
  RTTLOC_ASSIGN_OR_RETURN(size_t mean_column, Column(file, table, "Distance (mm)"));
  RTTLOC_ASSIGN_OR_RETURN(size_t real_column, Column(file, table, "Real Distance (mm)"));
  LabTable lab;
  std::set<std::pair<size_t, size_t>> seen;
  for (const CsvRow& row : table.rows) {
    RTTLOC_ASSIGN_OR_RETURN(size_t p, IndexOf(file, table, row, point_column, kLabPoints));
    RTTLOC_ASSIGN_OR_RETURN(size_t a, IndexOf(file, table, row, ap_column, kLabAps));
    if (!seen.insert({p, a}).second) {
      return CsvLineError(file, row.line,
                          std::string(kLabPoints[p]) + " to " + kLabAps[a] + " a second time");
    }
    RTTLOC_ASSIGN_OR_RETURN(double real_mm, CsvNumberField(file, table, row, real_column));
    if (!(real_mm > 0 && real_mm < kMaxRangeMm)) {
      return CsvFieldError(file, row.line, table.header, real_column, "want a positive distance");
    }
    RTTLOC_ASSIGN_OR_RETURN(lab.mean_range_mm[p][a], CsvNumberField(file, table, row, mean_column));
    lab.true_m[p][a] = real_mm / 1000.0;
  }
  if (seen.size() != kLabPoints.size() * kLabAps.size()) {
    return MakeError(ErrorCode::kParse, file.string() +
                                            ": want the 12 distances P1..P3 x AP1..AP4, got " +
                                            std::to_string(seen.size()));
  }
  return lab;
}

UjiLabLayout Unpack(const Eigen::Matrix<double, 11, 1>& v) {
  UjiLabLayout layout;
  layout.aps[0] = Eigen::Vector2d::Zero();
  layout.aps[1] = Eigen::Vector2d(v[0], 0.0);
  for (int k = 0; k < 2; ++k) layout.aps[2 + k] = Eigen::Vector2d(v[1 + 2 * k], v[2 + 2 * k]);
  for (int k = 0; k < 3; ++k) layout.points[k] = Eigen::Vector2d(v[5 + 2 * k], v[6 + 2 * k]);
  return layout;
}

Eigen::Matrix<double, 12, 1> Residuals(const UjiLabLayout& layout, const UjiLabDistances& true_m) {
  Eigen::Matrix<double, 12, 1> r;
  for (int p = 0; p < 3; ++p) {
    for (int a = 0; a < 4; ++a) {
      r[4 * p + a] = (layout.points[p] - layout.aps[a]).norm() - true_m[p][a];
    }
  }
  return r;
}

// 04_P<i>-rtt.csv: the phone at point i ranging to the four APs in turn. One request gives one row
// per AP (their Timestamps within a millisecond or two; a failed row has none), so a request ends
// where a MAC comes again. A request's time is its latest Timestamp.
Result<UjiRecording> ParseLabFile(const fs::path& file, const Eigen::Vector2d& point_xy,
                                  const UjiOptions& options) {
  // Its rows leave out the two empty columns at the end (Bandwidth, Frequency).
  RTTLOC_ASSIGN_OR_RETURN(CsvTable table, ReadCsvFile(file, CsvShortRows::kPadWithEmpty));
  if (table.rows.empty()) return CsvLineError(file, 1, "no rows");
  RTTLOC_ASSIGN_OR_RETURN(RangeColumns columns, FindRangeColumns(file, table));
  RTTLOC_ASSIGN_OR_RETURN(size_t time_column, Column(file, table, "Timestamp"));
  UjiRecording recording;
  recording.source = file.filename().string();
  std::optional<double> first_ms;
  std::vector<RangeEvent>& ranges = recording.replay.ranges;
  std::set<MacAddress> in_request;
  std::optional<double> request_ms;
  size_t request_line = 0;
  auto close_request = [&]() -> Result<void> {
    if (in_request.empty()) return Ok();
    if (!request_ms) {
      return CsvLineError(file, request_line, "a request whose rows all lack a Timestamp");
    }
    if (!first_ms) first_ms = *request_ms;
    ranges.back().t_s = (*request_ms - *first_ms) / 1000.0;
    if (ranges.size() > 1 && ranges.back().t_s < ranges[ranges.size() - 2].t_s) {
      return CsvLineError(file, request_line, "Timestamp goes back");
    }
    recording.replay.truth.push_back(Truth(ranges.back().t_s, point_xy, options));
    in_request.clear();
    request_ms.reset();
    return Ok();
  };
  for (const CsvRow& row : table.rows) {
    RTTLOC_ASSIGN_OR_RETURN(RangeResult result, ParseResult(file, table, row, columns, options));
    if (in_request.count(result.bssid)) RTTLOC_RETURN_IF_ERROR(close_request());
    if (in_request.empty()) {
      ranges.emplace_back();
      request_line = row.line;
    }
    in_request.insert(result.bssid);
    if (!row.fields[time_column].empty()) {
      RTTLOC_ASSIGN_OR_RETURN(double ms, CsvNumberField(file, table, row, time_column));
      request_ms = std::max(request_ms.value_or(ms), ms);
    }
    ranges.back().results.push_back(std::move(result));
  }
  RTTLOC_RETURN_IF_ERROR(close_request());
  return recording;
}

// Which MAC is which AP of the distances table: the one whose mean successful range at every
// point is that AP's tabulated mean.
Result<std::array<MacAddress, 4>> MatchLabMacs(const std::array<UjiRecording, 3>& files,
                                               const LabTable& lab, const fs::path& table_file) {
  std::array<std::optional<MacAddress>, 4> macs;
  for (size_t p = 0; p < files.size(); ++p) {
    std::map<MacAddress, std::pair<double, size_t>> sums;
    for (const RangeEvent& event : files[p].replay.ranges) {
      for (const RangeResult& result : event.results) {
        if (result.status != RangeStatus::kSuccess) continue;
        auto& [sum_mm, n] = sums[result.bssid];
        sum_mm += result.dist_m * 1000.0;
        ++n;
      }
    }
    for (const auto& [mac, sum] : sums) {
      const double mean_mm = sum.first / static_cast<double>(sum.second);
      std::optional<size_t> matched;
      for (size_t a = 0; a < kLabAps.size(); ++a) {
        if (std::fabs(lab.mean_range_mm[p][a] - mean_mm) < kMeanMatchToleranceMm) matched = a;
      }
      if (!matched) {
        return MakeError(ErrorCode::kInvalidArgument, files[p].source + ": the mean range to " +
                                                          mac.ToString() + " (" + Num(mean_mm) +
                                                          " mm) is no AP's mean in " +
                                                          table_file.filename().string());
      }
      if (macs[*matched] && *macs[*matched] != mac) {
        return MakeError(ErrorCode::kInvalidArgument, files[p].source + ": " + mac.ToString() +
                                                          " and " + macs[*matched]->ToString() +
                                                          " both look like " + kLabAps[*matched]);
      }
      macs[*matched] = mac;
    }
  }
  std::array<MacAddress, 4> out;
  for (size_t a = 0; a < kLabAps.size(); ++a) {
    if (!macs[a]) {
      return MakeError(ErrorCode::kInvalidArgument, std::string("no recording ranged ") +
                                                        kLabAps[a] + " of " +
                                                        table_file.filename().string());
    }
    out[a] = *macs[a];
  }
  return out;
}

void SetBounds(Site& site, const std::vector<Eigen::Vector2d>& xys, double margin_m) {
  Eigen::Vector2d lo = xys.front(), hi = xys.front();
  for (const Eigen::Vector2d& xy : xys) {
    lo = lo.cwiseMin(xy);
    hi = hi.cwiseMax(xy);
  }
  site.bounds_min = lo.array() - margin_m;
  site.bounds_max = hi.array() + margin_m;
}

Result<void> CheckOptions(const UjiOptions& options) {
  RTTLOC_RETURN_IF_ERROR(CheckAssumedChannel(options.freq_mhz, options.bw_mhz));
  if (!(options.scan_interval_s > 0.0) || !(options.point_gap_s > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "scan_interval_s and point_gap_s must be positive");
  }
  if (!(options.bounds_margin_m > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "bounds_margin_m must be positive");
  }
  return Ok();
}

}  // namespace

UjiLabLayout SolveUjiLabLayout(const UjiLabDistances& true_m) {
  double scale_m = 0.0;
  for (const auto& row : true_m) {
    for (double d : row) scale_m = std::max(scale_m, d);
  }
  std::optional<UjiLabLayout> best;
  uint64_t state = 0x9E3779B97F4A7C15ull;
  auto uniform = [&state] {  // splitmix64: fixed starts, the same layout on every machine
    state += 0x9E3779B97F4A7C15ull;
    uint64_t z = state;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<double>((z ^ (z >> 31)) >> 11) / 9007199254740992.0;
  };
  for (int start = 0; start < 64; ++start) {
    Eigen::Matrix<double, 11, 1> v;
    for (int i = 0; i < 11; ++i) v[i] = (2.0 * uniform() - 1.0) * scale_m;
    double lambda = 1e-3;
    double cost = Residuals(Unpack(v), true_m).squaredNorm();
    for (int iteration = 0; iteration < 200 && cost > 1e-20; ++iteration) {
      Eigen::Matrix<double, 12, 11> jacobian;
      const double h = 1e-7 * std::max(1.0, scale_m);
      const Eigen::Matrix<double, 12, 1> r = Residuals(Unpack(v), true_m);
      for (int i = 0; i < 11; ++i) {
        Eigen::Matrix<double, 11, 1> moved = v;
        moved[i] += h;
        jacobian.col(i) = (Residuals(Unpack(moved), true_m) - r) / h;
      }
      Eigen::Matrix<double, 11, 11> normal = jacobian.transpose() * jacobian;
      normal.diagonal() *= 1.0 + lambda;
      const Eigen::Matrix<double, 11, 1> step = normal.ldlt().solve(-jacobian.transpose() * r);
      const Eigen::Matrix<double, 11, 1> tried = v + step;
      const double tried_cost = Residuals(Unpack(tried), true_m).squaredNorm();
      if (tried_cost < cost) {
        v = tried;
        cost = tried_cost;
        lambda = std::max(lambda / 10.0, 1e-12);
      } else {
        lambda *= 10.0;
        if (lambda > 1e12) break;
      }
    }
    UjiLabLayout layout = Unpack(v);
    layout.rms_m = std::sqrt(cost / 12.0);
    if (!best || layout.rms_m < best->rms_m) best = layout;
  }
  UjiLabLayout layout = *best;
  if (layout.aps[1].x() < 0) {  // AP2 on -x: turn the plane half round
    for (auto& xy : layout.aps) xy = -xy;
    for (auto& xy : layout.points) xy = -xy;
  }
  if (layout.points[0].y() < 0) {  // mirror in x so that P1 is at y >= 0
    for (auto& xy : layout.aps) xy.y() = -xy.y();
    for (auto& xy : layout.points) xy.y() = -xy.y();
  }
  return layout;
}

Result<UjiDataSet> ImportUjiRttEval(const fs::path& folder, const UjiOptions& options) {
  RTTLOC_RETURN_IF_ERROR(CheckOptions(options));
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    return MakeError(ErrorCode::kNotFound, folder.string() + ": not a directory");
  }
  UjiDataSet data;

  UjiScene& ranging = data.ranging;
  ranging.site_file = "uji-ranging.site.json";
  std::map<MacAddress, Eigen::Vector2d> ap_positions;
  std::vector<Eigen::Vector2d> ranging_xys;
  for (const char* name : kRangingFiles) {
    RTTLOC_ASSIGN_OR_RETURN(UjiRecording recording,
                            ParseRangingFile(folder / name, options, ap_positions));
    const std::string stem = fs::path(name).stem().string();  // "01_rtt-poco"
    recording.replay_file = "uji-" + stem.substr(stem.find('-') + 1) + ".replay.jsonl";
    Finish(recording, ranging.site_file, options);
    for (const TruthEvent& truth : recording.replay.truth)
      ranging_xys.push_back(truth.position.head<2>());
    ranging.recordings.push_back(std::move(recording));
  }
  ranging.site.name = "uji-ranging";
  ranging.site.floors = {Floor{0, 0.0, ""}};
  for (const auto& [mac, xy] : ap_positions) {
    SiteAp ap;
    ap.id = ApId(mac);
    ap.position = Eigen::Vector3d(xy.x(), xy.y(), options.height_m);
    ap.bssids = {mac};
    ranging.site.aps.push_back(std::move(ap));
    ranging_xys.push_back(xy);
  }
  SetBounds(ranging.site, ranging_xys, options.bounds_margin_m);

  UjiScene& lab_scene = data.lab;
  lab_scene.site_file = "uji-lab.site.json";
  const fs::path table_file = folder / kLabDistancesFile;
  RTTLOC_ASSIGN_OR_RETURN(LabTable lab, ParseLabTable(table_file));
  const UjiLabLayout layout = SolveUjiLabLayout(lab.true_m);
  data.lab_layout_rms_m = layout.rms_m;
  if (!(layout.rms_m <= options.layout_tolerance_m)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     table_file.string() + ": the 12 true distances fit no plane layout (best " +
                         Num(layout.rms_m) + " m RMS off)");
  }
  std::array<UjiRecording, 3> files;
  for (size_t p = 0; p < kLabPoints.size(); ++p) {
    const std::string name = std::string("04_") + kLabPoints[p] + "-rtt.csv";
    RTTLOC_ASSIGN_OR_RETURN(files[p], ParseLabFile(folder / name, layout.points[p], options));
    files[p].replay_file = std::string("uji-lab-") + kLabPoints[p] + ".replay.jsonl";
  }
  RTTLOC_ASSIGN_OR_RETURN(auto macs, MatchLabMacs(files, lab, table_file));
  lab_scene.site.name = "uji-lab";
  lab_scene.site.floors = {Floor{0, 0.0, ""}};
  std::vector<Eigen::Vector2d> lab_xys;
  for (size_t a = 0; a < kLabAps.size(); ++a) {
    SiteAp ap;
    ap.id = kLabAps[a];
    ap.position = Eigen::Vector3d(layout.aps[a].x(), layout.aps[a].y(), options.height_m);
    ap.bssids = {macs[a]};
    lab_scene.site.aps.push_back(std::move(ap));
    lab_xys.push_back(layout.aps[a]);
  }
  for (size_t p = 0; p < kLabPoints.size(); ++p) {
    lab_scene.site.known_points.push_back(KnownPoint{kLabPoints[p], layout.points[p], 0});
    lab_xys.push_back(layout.points[p]);
    Finish(files[p], lab_scene.site_file, options);
    lab_scene.recordings.push_back(std::move(files[p]));
  }
  SetBounds(lab_scene.site, lab_xys, options.bounds_margin_m);
  return data;
}

Result<std::vector<fs::path>> WriteUjiRttEval(const UjiDataSet& data, const fs::path& out_dir) {
  std::vector<fs::path> written;
  for (const UjiScene* scene : {&data.ranging, &data.lab}) {
    const fs::path site_path = out_dir / scene->site_file;
    RTTLOC_RETURN_IF_ERROR(SaveSite(scene->site, site_path));
    written.push_back(site_path);
    for (const UjiRecording& recording : scene->recordings) {
      const fs::path replay_path = out_dir / recording.replay_file;
      RTTLOC_RETURN_IF_ERROR(WriteFileText(replay_path, ReplayToText(recording.replay)));
      written.push_back(replay_path);
    }
  }
  return written;
}

}  // namespace rttloc::core
