#include "core/import/rtt_walks.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <system_error>

#include "core/band.h"
#include "core/evaluation.h"
#include "core/file_io.h"
#include "core/import/csv.h"

namespace rttloc::core {
namespace {

namespace fs = std::filesystem;

constexpr char kDataSetName[] =
    "RTT-Indoor-localization-data-set (github.com/haiyaoyu/RTT-Indoor-localization-data-set, MIT)";
// Two-sided ranges beyond this are not ranges; the replay format rejects them too.
constexpr double kMaxRangeM = 1e6;
// Slack when assigning epochs to scan windows, far below the data set's microsecond resolution.
constexpr double kTimeSlackS = 1e-9;

// The four per-AP fields of an epoch, in the order the data set writes them.
enum ApField { kTrueDistance = 0, kRttDistance = 1, kRttStd = 2, kRss = 3, kApFieldCount = 4 };
constexpr const char* kApFieldNames[kApFieldCount] = {"True Distance (m)", "RTT Distance (m)",
                                                      "RTT std (m)", "RSS (dBm)"};

struct ApRow {
  int index = 0;  // k of "AP<k>"
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
};

struct ApTable {
  fs::path path;
  std::map<int, ApRow> rows;  // by k
};

struct Sample {
  int ap = 0;
  double true_distance_m = 0.0;
  double rtt_distance_m = 0.0;
  double rtt_sd_m = 0.0;
  double rssi_dbm = 0.0;
};

struct Epoch {
  double t_s = 0.0;
  Eigen::Vector2d truth = Eigen::Vector2d::Zero();
  std::vector<Sample> samples;  // ordered by AP index
};

std::string Lower(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool StartsWithNoCase(std::string_view text, std::string_view prefix) {
  return text.size() >= prefix.size() && Lower(text.substr(0, prefix.size())) == Lower(prefix);
}

std::string ApId(int index) { return "AP" + std::to_string(index); }

// Lower case, blanks trimmed and runs of blanks collapsed: how column names are compared.
std::string NormalizeName(std::string_view name) {
  std::string out;
  for (char c : name) {
    if (c == ' ' || c == '\t') {
      if (!out.empty() && out.back() != ' ') out.push_back(' ');
    } else {
      out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
    }
  }
  if (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

// "AP12 RTT std (m)" with prefix "ap" -> {"12", "rtt std (m)"}; "AP3" -> {"3", ""}. The input is
// normalized; a blank may separate the prefix from the digits.
struct IndexedName {
  std::string digits;
  std::string rest;
};
std::optional<IndexedName> SplitIndexedName(std::string_view name, std::string_view prefix) {
  const std::string text = NormalizeName(name);
  if (!text.starts_with(prefix)) return std::nullopt;
  size_t pos = prefix.size();
  if (pos < text.size() && text[pos] == ' ') ++pos;
  const size_t digits_begin = pos;
  while (pos < text.size() && std::isdigit(static_cast<unsigned char>(text[pos]))) ++pos;
  if (pos == digits_begin) return std::nullopt;
  IndexedName split{text.substr(digits_begin, pos - digits_begin), ""};
  if (pos < text.size()) {
    if (text[pos] != ' ') return std::nullopt;
    split.rest = text.substr(pos + 1);
  }
  return split;
}

// Up to three digits as an int, else -1 (not a valid AP index).
int SmallIndex(const std::string& digits) { return digits.size() <= 3 ? std::stoi(digits) : -1; }

// Short decimal for messages: "18.135", "0".
std::string Num(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

// A venue name as a file name: what is not [A-Za-z0-9._-] (upstream folder names have spaces)
// becomes '_', as in the data/rtt-walks copy.
std::string FileSafe(std::string_view name) {
  std::string out(name);
  for (char& c : out) {
    const bool safe =
        std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
    if (!safe) c = '_';
  }
  return out;
}

// The AP table: AP_idx_<venue>.csv, else the one AP_idx*.csv in the venue folder.
Result<fs::path> FindApTable(const fs::path& venue_dir, const std::string& venue) {
  std::vector<fs::path> candidates;
  std::error_code ec;
  for (fs::directory_iterator it(venue_dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (!StartsWithNoCase(name, "AP_idx") || Lower(it->path().extension().string()) != ".csv") {
      continue;
    }
    if (!it->is_regular_file(ec)) continue;
    if (name == "AP_idx_" + venue + ".csv") return it->path();
    candidates.push_back(it->path());
  }
  if (ec) return MakeError(ErrorCode::kIo, venue_dir.string() + ": cannot list", ec.value());
  if (candidates.empty()) {
    return MakeError(ErrorCode::kNotFound, venue_dir.string() + ": no AP table (want AP_idx_" +
                                               venue + ".csv or one AP_idx*.csv)");
  }
  if (candidates.size() > 1) {
    std::sort(candidates.begin(), candidates.end());
    std::string names;
    for (const fs::path& path : candidates) names += " " + path.filename().string();
    return MakeError(
        ErrorCode::kInvalidArgument,
        venue_dir.string() + ": several AP tables, none named AP_idx_" + venue + ".csv:" + names);
  }
  return candidates.front();
}

Result<ApTable> ParseApTable(const fs::path& path) {
  RTTLOC_ASSIGN_OR_RETURN(CsvTable csv, ReadCsvFile(path));
  std::optional<size_t> x_column, y_column, id_column;
  for (size_t c = 0; c < csv.header.size(); ++c) {
    const std::string name = Lower(csv.header[c]);
    if (name == "x" && !x_column) {
      x_column = c;
    } else if (name == "y" && !y_column) {
      y_column = c;
    } else if (!id_column) {
      id_column = c;
    }
  }
  if (!x_column || !y_column || !id_column) {
    return CsvLineError(path, 1, "want an AP name column and columns named 'x' and 'y'");
  }
  ApTable table;
  table.path = path;
  std::map<int, size_t> first_line;
  for (const CsvRow& row : csv.rows) {
    const std::string& id = row.fields[*id_column];
    const std::optional<IndexedName> name = SplitIndexedName(id, "ap");
    ApRow ap;
    ap.index = name && name->rest.empty() ? SmallIndex(name->digits) : -1;
    if (ap.index < 0 || ap.index > 255) {
      return CsvFieldError(path, row.line, csv.header, *id_column,
                           "'" + id + "' is not an AP name (want AP<k>, k = 0..255)");
    }
    RTTLOC_ASSIGN_OR_RETURN(ap.xy.x(), CsvNumberField(path, csv, row, *x_column));
    RTTLOC_ASSIGN_OR_RETURN(ap.xy.y(), CsvNumberField(path, csv, row, *y_column));
    auto [it, inserted] = first_line.emplace(ap.index, row.line);
    if (!inserted) {
      return CsvFieldError(
          path, row.line, csv.header, *id_column,
          ApId(ap.index) + " appears twice (first at line " + std::to_string(it->second) + ")");
    }
    table.rows.emplace(ap.index, ap);
  }
  if (table.rows.empty()) return MakeError(ErrorCode::kParse, path.string() + ": no AP rows");
  return table;
}

// Where one walk file keeps what the importer reads.
struct WalkColumns {
  size_t time = 0;
  std::optional<size_t> truth;  // "[x, y]"
  std::optional<size_t> truth_x;
  std::optional<size_t> truth_y;
  std::map<int, std::array<size_t, kApFieldCount>> aps;  // by AP index
};

Result<WalkColumns> FindWalkColumns(const fs::path& file, const CsvTable& csv,
                                    const ApTable& ap_table) {
  const std::vector<std::string>& header = csv.header;
  WalkColumns columns;
  std::optional<size_t> time;
  std::map<int, std::array<std::optional<size_t>, kApFieldCount>> found;
  auto claim = [&](std::optional<size_t>& slot, size_t c) -> Result<void> {
    if (slot) {
      return CsvFieldError(
          file, 1, header, c,
          "duplicate of column " + std::to_string(*slot + 1) + " ('" + header[*slot] + "')");
    }
    slot = c;
    return Ok();
  };
  for (size_t c = 0; c < header.size(); ++c) {
    const std::string& name = header[c];
    const std::optional<IndexedName> phone = SplitIndexedName(name, "m");
    const std::optional<IndexedName> ap_column = SplitIndexedName(name, "ap");
    if (phone && phone->rest == "time stamp (ms)") {
      RTTLOC_RETURN_IF_ERROR(claim(time, c));
    } else if (phone && phone->rest == "ground truth") {
      RTTLOC_RETURN_IF_ERROR(claim(columns.truth, c));
    } else if (phone && phone->rest == "ground truth_x") {
      RTTLOC_RETURN_IF_ERROR(claim(columns.truth_x, c));
    } else if (phone && phone->rest == "ground truth_y") {
      RTTLOC_RETURN_IF_ERROR(claim(columns.truth_y, c));
    } else if (ap_column) {
      const auto field = std::find_if(
          std::begin(kApFieldNames), std::end(kApFieldNames),
          [&](const char* field_name) { return NormalizeName(field_name) == ap_column->rest; });
      if (field == std::end(kApFieldNames)) continue;  // some other per-AP column
      const auto kind = static_cast<ApField>(field - std::begin(kApFieldNames));
      const int ap = SmallIndex(ap_column->digits);
      if (!ap_table.rows.contains(ap)) {
        return CsvFieldError(
            file, 1, header, c,
            "AP" + ap_column->digits + " is not in the AP table " + ap_table.path.string());
      }
      RTTLOC_RETURN_IF_ERROR(claim(found[ap][kind], c));
    }
  }
  if (!time) return CsvLineError(file, 1, "no time column (want 'M<n> Time Stamp (ms)')");
  columns.time = *time;
  if (columns.truth_x.has_value() != columns.truth_y.has_value()) {
    return CsvLineError(file, 1,
                        std::string("has 'M<n> Ground Truth_") + (columns.truth_x ? "x" : "y") +
                            "' but no matching '_" + (columns.truth_x ? "y" : "x") + "' column");
  }
  if (!columns.truth && !columns.truth_x) {
    return CsvLineError(file, 1,
                        "no ground-truth column (want 'M<n> Ground Truth' or 'M<n> Ground Truth_x' "
                        "and 'M<n> Ground Truth_y')");
  }
  for (const auto& [ap, slots] : found) {
    std::array<size_t, kApFieldCount> fields{};
    for (int f = 0; f < kApFieldCount; ++f) {
      if (!slots[f]) {
        return CsvLineError(
            file, 1, ApId(ap) + " has no '" + ApId(ap) + " " + kApFieldNames[f] + "' column");
      }
      fields[f] = *slots[f];
    }
    columns.aps.emplace(ap, fields);
  }
  return columns;
}

// "[x, y]" as the Canteen files write ground truth.
std::optional<Eigen::Vector2d> ParsePoint(std::string_view text) {
  const size_t open = text.find_first_not_of(" \t");
  const size_t close = text.find_last_not_of(" \t");
  if (open == std::string_view::npos || text[open] != '[' || text[close] != ']') {
    return std::nullopt;
  }
  const std::string_view inner = text.substr(open + 1, close - open - 1);
  const size_t comma = inner.find(',');
  if (comma == std::string_view::npos) return std::nullopt;
  const std::optional<double> x = ParseCsvNumber(inner.substr(0, comma));
  const std::optional<double> y = ParseCsvNumber(inner.substr(comma + 1));
  if (!x || !y) return std::nullopt;
  return Eigen::Vector2d(*x, *y);
}

Result<std::vector<Epoch>> ParseWalk(const fs::path& file, const ApTable& ap_table) {
  RTTLOC_ASSIGN_OR_RETURN(CsvTable csv, ReadCsvFile(file));
  RTTLOC_ASSIGN_OR_RETURN(WalkColumns columns, FindWalkColumns(file, csv, ap_table));
  std::vector<Epoch> epochs;
  epochs.reserve(csv.rows.size());
  double last_t_ms = -INFINITY;
  size_t last_line = 0;
  for (const CsvRow& row : csv.rows) {
    Epoch epoch;
    RTTLOC_ASSIGN_OR_RETURN(double t_ms, CsvNumberField(file, csv, row, columns.time));
    if (t_ms < last_t_ms) {
      return CsvFieldError(file, row.line, csv.header, columns.time,
                           "time goes back (" + Num(t_ms) + " ms after " + Num(last_t_ms) +
                               " ms at line " + std::to_string(last_line) +
                               "); a walk file must be in time order");
    }
    last_t_ms = t_ms;
    last_line = row.line;
    epoch.t_s = t_ms / 1000.0;
    if (columns.truth_x) {
      RTTLOC_ASSIGN_OR_RETURN(epoch.truth.x(), CsvNumberField(file, csv, row, *columns.truth_x));
      RTTLOC_ASSIGN_OR_RETURN(epoch.truth.y(), CsvNumberField(file, csv, row, *columns.truth_y));
    } else {
      const std::optional<Eigen::Vector2d> point = ParsePoint(row.fields[*columns.truth]);
      if (!point) {
        return CsvFieldError(file, row.line, csv.header, *columns.truth,
                             "'" + row.fields[*columns.truth] + "' is not an [x, y] point");
      }
      epoch.truth = *point;
    }
    for (const auto& [ap, fields] : columns.aps) {
      std::array<double, kApFieldCount> values{};
      for (int f = 0; f < kApFieldCount; ++f) {
        RTTLOC_ASSIGN_OR_RETURN(values[f], CsvNumberField(file, csv, row, fields[f]));
      }
      if (std::all_of(values.begin(), values.end(), [](double v) { return v == 0.0; })) continue;
      if (std::fabs(values[kRttDistance]) > kMaxRangeM) {
        return CsvFieldError(file, row.line, csv.header, fields[kRttDistance], "implausible range");
      }
      if (values[kRttStd] < 0.0) {
        return CsvFieldError(file, row.line, csv.header, fields[kRttStd],
                             "a standard deviation must not be negative");
      }
      epoch.samples.push_back(
          Sample{ap, values[kTrueDistance], values[kRttDistance], values[kRttStd], values[kRss]});
    }
    epochs.push_back(std::move(epoch));
  }
  return epochs;
}

struct FoundWalk {
  fs::path path;
  std::string relative;
};

Result<std::vector<FoundWalk>> FindWalkFiles(const fs::path& venue_dir) {
  std::vector<FoundWalk> walks;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(venue_dir, ec), end; !ec && it != end;
       it.increment(ec)) {
    const fs::path& path = it->path();
    if (Lower(path.extension().string()) != ".csv") continue;
    if (StartsWithNoCase(path.filename().string(), "AP_idx")) continue;
    std::error_code type_ec;
    if (!it->is_regular_file(type_ec)) continue;
    walks.push_back(FoundWalk{path, path.lexically_relative(venue_dir).generic_string()});
  }
  if (ec) return MakeError(ErrorCode::kIo, venue_dir.string() + ": cannot list", ec.value());
  std::sort(walks.begin(), walks.end(),
            [](const FoundWalk& a, const FoundWalk& b) { return a.relative < b.relative; });
  return walks;
}

RangeResult MakeRange(const Sample& sample, const RttWalksOptions& options) {
  RangeResult result;
  result.bssid = RttWalksBssid(sample.ap);
  result.status = RangeStatus::kSuccess;
  result.mode = RangingMode::kTwoSided;
  result.freq_mhz = options.freq_mhz;
  result.bw_mhz = options.bw_mhz;
  result.dist_m = sample.rtt_distance_m;
  result.dist_sd_m = sample.rtt_sd_m;
  result.rssi_dbm = sample.rssi_dbm;
  return result;
}

// Scans at t0, t0 + interval, ...; each lists the APs ranged in the epochs since the previous scan
// (the first: at t0), at their latest RSS. The data set has none; the AP selector needs them.
std::vector<ScanEvent> SynthesiseScans(const std::vector<Epoch>& epochs,
                                       const RttWalksOptions& options) {
  std::vector<ScanEvent> scans;
  if (epochs.empty()) return scans;
  const double t0_s = epochs.front().t_s;
  const double t_end_s = epochs.back().t_s;
  size_t next = 0;
  for (size_t k = 0;; ++k) {
    const double t_s = t0_s + static_cast<double>(k) * options.scan_interval_s;
    if (t_s > t_end_s + kTimeSlackS) break;
    std::map<int, double> latest_rssi_dbm;
    while (next < epochs.size() && epochs[next].t_s <= t_s + kTimeSlackS) {
      for (const Sample& sample : epochs[next].samples) {
        latest_rssi_dbm[sample.ap] = sample.rssi_dbm;
      }
      ++next;
    }
    ScanEvent scan;
    scan.t_s = t_s;
    for (const auto& [ap, rssi_dbm] : latest_rssi_dbm) {
      ScanBss bss;
      bss.bssid = RttWalksBssid(ap);
      bss.freq_mhz = options.freq_mhz;
      bss.signal_dbm = rssi_dbm;
      bss.ftm_responder = true;
      bss.bw_mhz = options.bw_mhz;
      scan.bss.push_back(std::move(bss));
    }
    scans.push_back(std::move(scan));
  }
  return scans;
}

Replay MakeReplay(const std::vector<Epoch>& epochs, const std::string& site_file,
                  const std::string& source, const RttWalksOptions& options) {
  Replay replay;
  replay.header.site = site_file;
  replay.header.source = source;
  replay.scans = SynthesiseScans(epochs, options);
  for (const Epoch& epoch : epochs) {
    RangeEvent range;
    range.t_s = epoch.t_s;
    for (const Sample& sample : epoch.samples) range.results.push_back(MakeRange(sample, options));
    replay.ranges.push_back(std::move(range));
    TruthEvent truth;
    truth.t_s = epoch.t_s;
    truth.position = Eigen::Vector3d(epoch.truth.x(), epoch.truth.y(), options.device_height_m);
    truth.level = 0;
    truth.has_z = true;
    replay.truth.push_back(truth);
  }
  return replay;
}

std::string VenueName(const fs::path& venue_dir) {
  std::error_code ec;
  fs::path path = fs::absolute(venue_dir, ec);
  if (ec) path = venue_dir;
  path = path.lexically_normal();
  if (!path.has_filename()) path = path.parent_path();
  return path.filename().string();
}

Result<void> CheckOptions(const RttWalksOptions& options) {
  RTTLOC_RETURN_IF_ERROR(CheckAssumedChannel(options.freq_mhz, options.bw_mhz));
  if (!(options.scan_interval_s > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "scan_interval_s must be positive");
  }
  if (!(options.bounds_margin_m >= 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "bounds_margin_m must not be negative");
  }
  return Ok();
}

}  // namespace

MacAddress RttWalksBssid(int ap_index) {
  return MacAddress{{0x02, 0x72, 0x74, 0x00, 0x00, static_cast<uint8_t>(ap_index)}};
}

Result<RttWalksVenue> ImportRttWalksVenue(const fs::path& venue_folder,
                                          const RttWalksOptions& options) {
  RTTLOC_RETURN_IF_ERROR(CheckOptions(options));
  // "Lab/" and "Lab" name the same venue; relative walk paths need the form without the slash.
  fs::path venue_dir = venue_folder.lexically_normal();
  if (!venue_dir.has_filename() && venue_dir.has_relative_path()) {
    venue_dir = venue_dir.parent_path();
  }
  std::error_code ec;
  if (!fs::is_directory(venue_dir, ec)) {
    return MakeError(ErrorCode::kNotFound, venue_dir.string() + ": not a directory");
  }
  RttWalksVenue venue;
  venue.name = VenueName(venue_dir);
  venue.site_file = FileSafe(venue.name) + ".site.json";
  RTTLOC_ASSIGN_OR_RETURN(fs::path table_path, FindApTable(venue_dir, venue.name));
  RTTLOC_ASSIGN_OR_RETURN(ApTable ap_table, ParseApTable(table_path));
  RTTLOC_ASSIGN_OR_RETURN(std::vector<FoundWalk> found, FindWalkFiles(venue_dir));
  if (found.empty()) {
    return MakeError(ErrorCode::kNotFound, venue_dir.string() + ": no walk CSV files");
  }

  std::vector<std::vector<Epoch>> walk_epochs;
  std::map<std::string, std::string> replay_owner;  // output name -> relative path
  for (const FoundWalk& walk_file : found) {
    RTTLOC_ASSIGN_OR_RETURN(std::vector<Epoch> epochs, ParseWalk(walk_file.path, ap_table));
    if (epochs.empty()) {
      venue.warnings.push_back(venue.name + ": " + walk_file.relative + " has no epochs; skipped");
      continue;
    }
    RttWalk walk;
    walk.source = walk_file.path;
    walk.relative = walk_file.relative;
    walk.replay_file =
        FileSafe(venue.name) + "-" + FileSafe(walk_file.path.stem().string()) + ".replay.jsonl";
    auto [it, inserted] = replay_owner.emplace(walk.replay_file, walk.relative);
    if (!inserted) {
      return MakeError(ErrorCode::kInvalidArgument, venue_dir.string() + ": " + it->second +
                                                        " and " + walk.relative +
                                                        " would both become " + walk.replay_file);
    }
    venue.walks.push_back(std::move(walk));
    walk_epochs.push_back(std::move(epochs));
  }
  if (venue.walks.empty()) {
    return MakeError(ErrorCode::kNotFound, venue_dir.string() + ": no walk file has epochs");
  }

  // Which APs were ranged, and how well the AP table agrees with the True Distance column.
  std::map<int, std::vector<double>> residuals_m;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(INFINITY);
  Eigen::Vector2d hi = Eigen::Vector2d::Constant(-INFINITY);
  for (const std::vector<Epoch>& epochs : walk_epochs) {
    for (const Epoch& epoch : epochs) {
      lo = lo.cwiseMin(epoch.truth);
      hi = hi.cwiseMax(epoch.truth);
      for (const Sample& sample : epoch.samples) {
        const double distance_m = (epoch.truth - ap_table.rows.at(sample.ap).xy).norm();
        residuals_m[sample.ap].push_back(std::fabs(distance_m - sample.true_distance_m));
      }
    }
  }
  const std::string table_name = ap_table.path.filename().string();
  for (const auto& [index, row] : ap_table.rows) {
    const auto it = residuals_m.find(index);
    if (it == residuals_m.end()) {
      venue.dropped_aps.push_back(ApId(index));
      venue.warnings.push_back(venue.name + ": " + ApId(index) + " at (" + Num(row.xy.x()) + ", " +
                               Num(row.xy.y()) + ") in " + table_name +
                               " was never ranged in any walk: dropped as a placeholder");
      continue;
    }
    const double median_m = Median(it->second);
    if (median_m > options.ap_check_tolerance_m) {
      venue.warnings.push_back(venue.name + ": " + ApId(index) + " at (" + Num(row.xy.x()) + ", " +
                               Num(row.xy.y()) + ") in " + table_name +
                               " disagrees with the True Distance column: median |distance " +
                               "to ground truth - True Distance| = " + Num(median_m) + " m over " +
                               std::to_string(it->second.size()) + " ranges (tolerance " +
                               Num(options.ap_check_tolerance_m) + " m)");
    }
    SiteAp ap;
    ap.id = ApId(index);
    ap.position = Eigen::Vector3d(row.xy.x(), row.xy.y(), options.ap_height_m);
    ap.level = 0;
    ap.bssids = {RttWalksBssid(index)};
    venue.site.aps.push_back(std::move(ap));
    lo = lo.cwiseMin(row.xy);
    hi = hi.cwiseMax(row.xy);
  }
  if (venue.site.aps.empty()) {
    return MakeError(ErrorCode::kInvalidArgument,
                     venue_dir.string() + ": no AP of " + table_name + " was ranged in any walk");
  }

  venue.site.name = venue.name;
  venue.site.floors = {Floor{0, 0.0, ""}};
  venue.site.bounds_min = lo.array() - options.bounds_margin_m;
  venue.site.bounds_max = hi.array() + options.bounds_margin_m;
  // A zero margin around a straight-line walk would give an empty box.
  for (int axis = 0; axis < 2; ++axis) {
    if (!(venue.site.bounds_max[axis] > venue.site.bounds_min[axis])) {
      venue.site.bounds_min[axis] -= 0.5;
      venue.site.bounds_max[axis] += 0.5;
    }
  }

  for (size_t w = 0; w < venue.walks.size(); ++w) {
    RttWalk& walk = venue.walks[w];
    const std::vector<Epoch>& epochs = walk_epochs[w];
    walk.replay = MakeReplay(epochs, venue.site_file,
                             std::string(kDataSetName) + ": " + venue.name + "/" + walk.relative +
                                 "; scans synthesised from the ranges by rttloc import",
                             options);
    walk.epochs = epochs.size();
    for (const Epoch& epoch : epochs) walk.ranges += epoch.samples.size();
    venue.epochs += walk.epochs;
    venue.ranges += walk.ranges;
  }
  return venue;
}

Result<std::vector<fs::path>> WriteRttWalksVenue(const RttWalksVenue& venue,
                                                 const fs::path& out_dir) {
  std::vector<fs::path> written;
  const fs::path site_path = out_dir / venue.site_file;
  RTTLOC_RETURN_IF_ERROR(SaveSite(venue.site, site_path));
  written.push_back(site_path);
  for (const RttWalk& walk : venue.walks) {
    const fs::path replay_path = out_dir / walk.replay_file;
    RTTLOC_RETURN_IF_ERROR(WriteFileText(replay_path, ReplayToText(walk.replay)));
    written.push_back(replay_path);
  }
  return written;
}

}  // namespace rttloc::core
