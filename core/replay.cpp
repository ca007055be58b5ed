#include "core/replay.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/file_io.h"
#include "core/json_reader.h"

namespace rttloc::core {
namespace {

std::string Index(const std::string& key, size_t i) { return key + "[" + std::to_string(i) + "]"; }

Result<MacAddress> ReadBssid(JsonObjectReader& reader) {
  RTTLOC_ASSIGN_OR_RETURN(std::string text, reader.RequiredString("bssid"));
  auto mac = ParseMac(text);
  if (!mac) return JsonError(reader.PathOf("bssid"), mac.error().message);
  return *mac;
}

Result<int> ReadPositiveInt(JsonObjectReader& reader, std::string_view key, int max) {
  RTTLOC_ASSIGN_OR_RETURN(int64_t value, reader.RequiredInt(key));
  if (value <= 0 || value > max) {
    return JsonError(reader.PathOf(key),
                     "want 1.." + std::to_string(max) + ", got " + std::to_string(value));
  }
  return static_cast<int>(value);
}

Result<std::optional<int>> ReadOptionalCount(JsonObjectReader& reader, std::string_view key) {
  RTTLOC_ASSIGN_OR_RETURN(auto value, reader.OptionalInt(key));
  if (!value) return std::optional<int>();
  if (*value < 0 || *value > 1000) return JsonError(reader.PathOf(key), "want 0..1000");
  return std::optional<int>(static_cast<int>(*value));
}

Result<ScanEvent> ParseScan(JsonObjectReader& line, double t_s) {
  ScanEvent event;
  event.t_s = t_s;
  RTTLOC_ASSIGN_OR_RETURN(const Json* bss, line.Required("bss"));
  if (!bss->is_array()) return JsonError("bss", "want an array");
  for (size_t i = 0; i < bss->size(); ++i) {
    RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From((*bss)[i], Index("bss", i)));
    ScanBss item;
    RTTLOC_ASSIGN_OR_RETURN(item.bssid, ReadBssid(reader));
    RTTLOC_ASSIGN_OR_RETURN(item.freq_mhz, ReadPositiveInt(reader, "freq_mhz", 100000));
    RTTLOC_ASSIGN_OR_RETURN(item.signal_dbm, reader.RequiredNumber("signal_dbm"));
    RTTLOC_ASSIGN_OR_RETURN(auto ssid, reader.OptionalString("ssid"));
    item.ssid = ssid.value_or("");
    RTTLOC_ASSIGN_OR_RETURN(auto ftm, reader.OptionalBool("ftm_responder"));
    item.ftm_responder = ftm.value_or(false);
    RTTLOC_ASSIGN_OR_RETURN(auto bw, reader.OptionalInt("bw_mhz"));
    item.bw_mhz = static_cast<int>(bw.value_or(20));
    if (item.bw_mhz <= 0 || item.bw_mhz > 320)
      return JsonError(reader.PathOf("bw_mhz"), "want 1..320");
    // When the radio last heard it (nl80211's last-seen time), on the replay's clock.
    RTTLOC_ASSIGN_OR_RETURN(auto seen_s, reader.OptionalNumber("seen_s"));
    if (seen_s && !(std::isfinite(*seen_s) && *seen_s <= t_s + 1e-6)) {
      return JsonError(reader.PathOf("seen_s"), "want a time no later than the scan's t");
    }
    RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
    if (seen_s) {
      event.seen_s.resize(event.bss.size(), t_s);  // entries before it were heard at t
      event.seen_s.push_back(std::min(*seen_s, t_s));
    } else if (!event.seen_s.empty()) {
      event.seen_s.push_back(t_s);
    }
    event.bss.push_back(std::move(item));
  }
  return event;
}

Result<RangeResult> ParseRangeResult(const Json& value, const std::string& path) {
  RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From(value, path));
  RangeResult result;
  RTTLOC_ASSIGN_OR_RETURN(result.bssid, ReadBssid(reader));
  RTTLOC_ASSIGN_OR_RETURN(std::string status, reader.RequiredString("status"));
  auto parsed_status = ParseRangeStatus(status);
  if (!parsed_status) return JsonError(reader.PathOf("status"), parsed_status.error().message);
  result.status = *parsed_status;
  RTTLOC_ASSIGN_OR_RETURN(auto reason, reader.OptionalString("reason"));
  result.reason = reason.value_or("");
  RTTLOC_ASSIGN_OR_RETURN(std::string mode, reader.RequiredString("mode"));
  auto parsed_mode = ParseRangingMode(mode);
  if (!parsed_mode) return JsonError(reader.PathOf("mode"), parsed_mode.error().message);
  result.mode = *parsed_mode;
  RTTLOC_ASSIGN_OR_RETURN(result.freq_mhz, ReadPositiveInt(reader, "freq_mhz", 100000));
  RTTLOC_ASSIGN_OR_RETURN(auto bw, reader.OptionalInt("bw_mhz"));
  result.bw_mhz = static_cast<int>(bw.value_or(20));
  if (result.bw_mhz <= 0 || result.bw_mhz > 320) {
    return JsonError(reader.PathOf("bw_mhz"), "want 1..320");
  }
  RTTLOC_ASSIGN_OR_RETURN(auto dist_m, reader.OptionalNumber("dist_m"));
  if (result.status == RangeStatus::kSuccess) {
    if (!dist_m) return JsonError(reader.PathOf("dist_m"), "missing: a success needs a range");
    if (std::fabs(*dist_m) > 1e6) return JsonError(reader.PathOf("dist_m"), "implausible range");
  }
  result.dist_m = dist_m.value_or(0.0);
  RTTLOC_ASSIGN_OR_RETURN(result.dist_sd_m, reader.OptionalNumber("dist_sd_m"));
  if (result.dist_sd_m && *result.dist_sd_m < 0.0) {
    return JsonError(reader.PathOf("dist_sd_m"), "must not be negative");
  }
  RTTLOC_ASSIGN_OR_RETURN(result.rssi_dbm, reader.OptionalNumber("rssi_dbm"));
  RTTLOC_ASSIGN_OR_RETURN(auto attempts, ReadOptionalCount(reader, "attempts"));
  RTTLOC_ASSIGN_OR_RETURN(auto successes, ReadOptionalCount(reader, "successes"));
  result.attempts = attempts.value_or(0);
  result.successes = successes.value_or(result.status == RangeStatus::kSuccess ? 1 : 0);
  if (attempts && result.successes > result.attempts) {
    return JsonError(reader.PathOf("successes"), "more successes than attempts");
  }
  RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
  return result;
}

Result<RangeEvent> ParseRange(JsonObjectReader& line, double t_s) {
  RangeEvent event;
  event.t_s = t_s;
  RTTLOC_ASSIGN_OR_RETURN(const Json* results, line.Required("results"));
  if (!results->is_array()) return JsonError("results", "want an array");
  for (size_t i = 0; i < results->size(); ++i) {
    RTTLOC_ASSIGN_OR_RETURN(RangeResult result,
                            ParseRangeResult((*results)[i], Index("results", i)));
    event.results.push_back(std::move(result));
  }
  return event;
}

Result<TruthEvent> ParseTruth(JsonObjectReader& line, double t_s) {
  TruthEvent event;
  event.t_s = t_s;
  RTTLOC_ASSIGN_OR_RETURN(const Json* position, line.Required("position"));
  if (position->is_array() && position->size() == 2) {
    RTTLOC_ASSIGN_OR_RETURN(Eigen::Vector2d xy, JsonVec2(*position, "position"));
    event.position = Eigen::Vector3d(xy.x(), xy.y(), 0.0);
  } else {
    RTTLOC_ASSIGN_OR_RETURN(event.position, JsonVec3(*position, "position"));
    event.has_z = true;
  }
  RTTLOC_ASSIGN_OR_RETURN(auto level, line.OptionalInt("level"));
  event.level = static_cast<int>(level.value_or(0));
  return event;
}

Result<ReplayHeader> ParseHeader(const Json& json) {
  RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From(json, ""));
  RTTLOC_ASSIGN_OR_RETURN(std::string format, reader.RequiredString("format"));
  if (format != "rttloc-replay") {
    return JsonError("format", "want \"rttloc-replay\" on the first line, got \"" + format + "\"");
  }
  RTTLOC_ASSIGN_OR_RETURN(int64_t version, reader.RequiredInt("version"));
  if (version != 1) {
    return JsonError("version", "unsupported version " + std::to_string(version) + " (want 1)");
  }
  ReplayHeader header;
  RTTLOC_ASSIGN_OR_RETURN(auto site, reader.OptionalString("site"));
  RTTLOC_ASSIGN_OR_RETURN(auto source, reader.OptionalString("source"));
  header.site = site.value_or("");
  header.source = source.value_or("");
  RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
  return header;
}

// Parses one event line into `replay`; `last_t_s` enforces the t order.
Result<void> ParseEventLine(const Json& json, Replay& replay, double& last_t_s) {
  RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From(json, ""));
  RTTLOC_ASSIGN_OR_RETURN(double t_s, reader.RequiredNumber("t"));
  if (t_s < last_t_s) {
    return JsonError("t", "events out of order (t=" + std::to_string(t_s) +
                              " after t=" + std::to_string(last_t_s) + ")");
  }
  last_t_s = t_s;
  RTTLOC_ASSIGN_OR_RETURN(std::string type, reader.RequiredString("type"));
  if (type == "scan") {
    RTTLOC_ASSIGN_OR_RETURN(ScanEvent event, ParseScan(reader, t_s));
    replay.scans.push_back(std::move(event));
  } else if (type == "range") {
    RTTLOC_ASSIGN_OR_RETURN(RangeEvent event, ParseRange(reader, t_s));
    replay.ranges.push_back(std::move(event));
  } else if (type == "truth") {
    RTTLOC_ASSIGN_OR_RETURN(TruthEvent event, ParseTruth(reader, t_s));
    replay.truth.push_back(event);
  } else if (type == "device") {
    RTTLOC_ASSIGN_OR_RETURN(std::string device, reader.RequiredString("device"));
    if (device.empty()) return JsonError("device", "want the Wi-Fi device's driver and firmware");
    replay.devices.push_back({t_s, std::move(device)});
  } else {
    return JsonError("type",
                     "unknown event type '" + type + "' (want scan, range, truth or device)");
  }
  return reader.CheckNoUnknownKeys();
}

double Round(double value, double scale) { return std::round(value * scale) / scale; }

}  // namespace

double Replay::EndTime() const {
  double end = 0.0;
  if (!scans.empty()) end = std::max(end, scans.back().t_s);
  if (!ranges.empty()) end = std::max(end, ranges.back().t_s);
  if (!truth.empty()) end = std::max(end, truth.back().t_s);
  return end;
}

std::string Replay::FirstDevice() const {
  if (devices.empty()) return {};
  const double first_data_s = std::min(scans.empty() ? INFINITY : scans.front().t_s,
                                       ranges.empty() ? INFINITY : ranges.front().t_s);
  return devices.front().t_s <= first_data_s ? devices.front().device : std::string();
}

Result<Replay> ParseReplay(std::string_view text, const std::string& source) {
  Replay replay;
  bool have_header = false;
  double last_t_s = -INFINITY;
  size_t line_number = 0;
  size_t begin = 0;
  while (begin < text.size()) {
    size_t end = text.find('\n', begin);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(begin, end - begin);
    begin = end + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.find_first_not_of(" \t") == std::string_view::npos) continue;
    const std::string where = source + ":" + std::to_string(line_number);
    auto json = ParseJsonText(line, where);
    if (!json) return json.error();
    if (!have_header) {
      auto header = ParseHeader(*json);
      if (!header) return Wrap(header.error(), where);
      replay.header = *header;
      have_header = true;
      continue;
    }
    auto parsed = ParseEventLine(*json, replay, last_t_s);
    if (!parsed) return Wrap(parsed.error(), where);
  }
  if (!have_header) return MakeError(ErrorCode::kParse, source + ": empty file (no header line)");
  return replay;
}

Result<Replay> LoadReplay(const std::filesystem::path& path) {
  RTTLOC_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  return ParseReplay(text, path.string());
}

std::filesystem::path ReplaySitePath(const Replay& replay,
                                     const std::filesystem::path& replay_path) {
  if (replay.header.site.empty()) return {};
  std::filesystem::path site = replay.header.site;
  if (site.is_absolute()) return site;
  return replay_path.parent_path() / site;
}

void ReplayWriter::WriteHeader(const ReplayHeader& header) {
  Json json = {{"format", "rttloc-replay"}, {"version", 1}};
  if (!header.site.empty()) json["site"] = header.site;
  if (!header.source.empty()) json["source"] = header.source;
  out_ << json.dump() << '\n';
}

void ReplayWriter::Write(const ScanEvent& event) {
  Json bss = Json::array();
  for (const ScanBss& item : event.bss) {
    Json entry = {{"bssid", item.bssid.ToString()},
                  {"freq_mhz", item.freq_mhz},
                  {"signal_dbm", Round(item.signal_dbm, 10)}};
    if (!item.ssid.empty()) entry["ssid"] = item.ssid;
    entry["ftm_responder"] = item.ftm_responder;
    entry["bw_mhz"] = item.bw_mhz;
    const size_t i = bss.size();
    if (i < event.seen_s.size()) entry["seen_s"] = Round(event.seen_s[i], 1e6);
    bss.push_back(std::move(entry));
  }
  out_ << Json{{"t", Round(event.t_s, 1e6)}, {"type", "scan"}, {"bss", bss}}.dump() << '\n';
}

void ReplayWriter::Write(const RangeEvent& event) {
  Json results = Json::array();
  for (const RangeResult& result : event.results) {
    Json entry = {{"bssid", result.bssid.ToString()},
                  {"status", std::string(RangeStatusName(result.status))}};
    if (!result.reason.empty()) entry["reason"] = result.reason;
    entry["mode"] = std::string(RangingModeName(result.mode));
    entry["freq_mhz"] = result.freq_mhz;
    entry["bw_mhz"] = result.bw_mhz;
    if (result.status == RangeStatus::kSuccess) {
      entry["dist_m"] = Round(result.dist_m, 1e3);
      if (result.dist_sd_m) entry["dist_sd_m"] = Round(*result.dist_sd_m, 1e3);
    }
    if (result.rssi_dbm) entry["rssi_dbm"] = Round(*result.rssi_dbm, 10);
    if (result.attempts > 0) entry["attempts"] = result.attempts;
    if (result.attempts > 0 || result.status != RangeStatus::kSuccess) {
      entry["successes"] = result.successes;
    }
    results.push_back(std::move(entry));
  }
  out_ << Json{{"t", Round(event.t_s, 1e6)}, {"type", "range"}, {"results", results}}.dump()
       << '\n';
}

void ReplayWriter::Write(const TruthEvent& event) {
  Json position = Json::array({Round(event.position.x(), 1e3), Round(event.position.y(), 1e3)});
  if (event.has_z) position.push_back(Round(event.position.z(), 1e3));
  out_ << Json{{"t", Round(event.t_s, 1e6)},
               {"type", "truth"},
               {"position", position},
               {"level", event.level}}
              .dump()
       << '\n';
}

void ReplayWriter::Write(const DeviceEvent& event) {
  out_ << Json{{"t", Round(event.t_s, 1e6)}, {"type", "device"}, {"device", event.device}}.dump()
       << '\n';
}

std::string ReplayToText(const Replay& replay) {
  std::ostringstream out;
  ReplayWriter writer(out);
  writer.WriteHeader(replay.header);
  size_t scan = 0, range = 0, truth = 0, device = 0;
  while (scan < replay.scans.size() || range < replay.ranges.size() ||
         truth < replay.truth.size() || device < replay.devices.size()) {
    const double t_scan = scan < replay.scans.size() ? replay.scans[scan].t_s : INFINITY;
    const double t_range = range < replay.ranges.size() ? replay.ranges[range].t_s : INFINITY;
    const double t_truth = truth < replay.truth.size() ? replay.truth[truth].t_s : INFINITY;
    const double t_device = device < replay.devices.size() ? replay.devices[device].t_s : INFINITY;
    if (t_device <= t_scan && t_device <= t_range && t_device <= t_truth) {
      writer.Write(replay.devices[device++]);
    } else if (t_scan <= t_range && t_scan <= t_truth) {
      writer.Write(replay.scans[scan++]);
    } else if (t_range <= t_truth) {
      writer.Write(replay.ranges[range++]);
    } else {
      writer.Write(replay.truth[truth++]);
    }
  }
  return out.str();
}

}  // namespace rttloc::core
