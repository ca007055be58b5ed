#include "core/offset_state.h"

#include <algorithm>
#include <map>
#include <utility>

#include "core/json_reader.h"

namespace rttloc::core {
namespace {

constexpr std::string_view kFormat = "rttloc-offsets";

// nlohmann's "[json.exception.parse_error.101] parse error at line 1, column 2: what" -> "what".
std::string ParseErrorDetail(const std::string& what) {
  const size_t colon = what.find(": ");
  return colon == std::string::npos ? what : what.substr(colon + 2);
}

Result<Json> ParseDocument(std::string_view text, const std::string& source) {
  const size_t end = text.find_last_not_of(" \t\r\n");
  if (end == std::string_view::npos) {
    return MakeError(ErrorCode::kParse, source + ": empty file (a write that never completed?)");
  }
  try {
    return Json::parse(text.begin(), text.end());
  } catch (const Json::parse_error& e) {
    // An error at the very end means the text stopped mid-object: a torn or truncated write.
    if (e.byte >= end + 1) {
      return MakeError(ErrorCode::kParse, source + ": truncated: the JSON ends after " +
                                              std::to_string(end + 1) +
                                              " bytes, in the middle of a value (a torn write?)");
    }
    return MakeError(ErrorCode::kParse, source + ": not JSON: " + ParseErrorDetail(e.what()));
  } catch (const Json::exception& e) {
    // Not only parse_error: a number too large for a double is out_of_range (406).
    return MakeError(ErrorCode::kParse, source + ": not JSON: " + ParseErrorDetail(e.what()));
  }
}

// `reader`'s number `key` within [low, high] (`range`, in `unit`), or an error naming `what`.
Result<double> NumberWithin(JsonObjectReader& reader, const std::string& path, const char* key,
                            const char* what, double low, double high, const char* range,
                            const char* unit) {
  RTTLOC_ASSIGN_OR_RETURN(double value, reader.RequiredNumber(key));
  if (value < low || value > high) {
    return JsonError(path + "." + key, std::string(what) + " " + std::to_string(value) + " " +
                                           unit + " is outside " + range + " " + unit);
  }
  return value;
}

Result<size_t> Count(JsonObjectReader& reader, const std::string& path, const char* key) {
  RTTLOC_ASSIGN_OR_RETURN(int64_t n, reader.RequiredInt(key));
  if (n < 0) return JsonError(path + "." + key, "want a count >= 0, got " + std::to_string(n));
  return static_cast<size_t>(n);
}

Result<LearnedOffset> ParseEntry(const Json& value, const std::string& path, int64_t version) {
  RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From(value, path));
  LearnedOffset offset;
  RTTLOC_ASSIGN_OR_RETURN(std::string oui, reader.RequiredString("oui"));
  auto parsed_oui = ParseOui(oui);
  if (!parsed_oui) return JsonError(path + ".oui", parsed_oui.error().message);
  offset.key.oui = *parsed_oui;
  RTTLOC_ASSIGN_OR_RETURN(std::string band, reader.RequiredString("band"));
  auto parsed_band = ParseSubBand(band);
  if (!parsed_band) return JsonError(path + ".band", parsed_band.error().message);
  offset.key.band = *parsed_band;
  RTTLOC_ASSIGN_OR_RETURN(std::string mode, reader.RequiredString("mode"));
  auto parsed_mode = ParseRangingMode(mode);
  if (!parsed_mode) return JsonError(path + ".mode", parsed_mode.error().message);
  offset.key.mode = *parsed_mode;

  if (offset.key.mode == RangingMode::kOneSided) {
    RTTLOC_ASSIGN_OR_RETURN(offset.offset_m,
                            NumberWithin(reader, path, "offset_m", "one-sided offset",
                                         kStoredOneSidedMinM, kStoredOneSidedMaxM, "0..3000", "m"));
  } else {
    RTTLOC_ASSIGN_OR_RETURN(
        offset.offset_m,
        NumberWithin(reader, path, "offset_m", "two-sided offset", -kStoredTwoSidedMaxAbsM,
                     kStoredTwoSidedMaxAbsM, "-100..100", "m"));
  }
  RTTLOC_ASSIGN_OR_RETURN(
      offset.sd_m, NumberWithin(reader, path, "sd_m", "sd", 0.0, kStoredMaxSdM, "0..1000", "m"));
  RTTLOC_ASSIGN_OR_RETURN(offset.n, Count(reader, path, "n"));
  if (version >= 4) {
    RTTLOC_ASSIGN_OR_RETURN(offset.places, Count(reader, path, "places"));
    offset.places = std::min(offset.places, kMostOffsetPlaces);
  } else {
    // Written before places were counted: as sure as it was then, as if learned at many.
    offset.places = kMostOffsetPlaces;
  }
  RTTLOC_ASSIGN_OR_RETURN(std::string source, reader.RequiredString("source"));
  auto parsed_source = ParseOffsetSource(source);
  if (!parsed_source) return JsonError(path + ".source", parsed_source.error().message);
  if (*parsed_source == OffsetSource::kSite || *parsed_source == OffsetSource::kPrior) {
    return JsonError(path + ".source",
                     "'" + source +
                         "' is not a learned offset (want initialised, learned or "
                         "restored)");
  }
  offset.source = *parsed_source;
  RTTLOC_ASSIGN_OR_RETURN(const Json* mismatch, reader.Required("mismatch"));
  if (!mismatch->is_boolean()) return JsonError(path + ".mismatch", "want true or false");
  offset.mismatch = mismatch->get<bool>();
  RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
  return offset;
}

// `reader`'s "offsets" array; `prefix` ("" or "devices[1].") names where it is.
Result<std::vector<LearnedOffset>> ParseOffsets(JsonObjectReader& reader, const std::string& prefix,
                                                int64_t version) {
  RTTLOC_ASSIGN_OR_RETURN(const Json* array, reader.Required("offsets"));
  if (!array->is_array()) return JsonError(prefix + "offsets", "want an array");
  std::vector<LearnedOffset> offsets;
  std::map<OffsetKey, size_t> first_index;
  for (size_t i = 0; i < array->size(); ++i) {
    const std::string path = prefix + "offsets[" + std::to_string(i) + "]";
    RTTLOC_ASSIGN_OR_RETURN(LearnedOffset offset, ParseEntry((*array)[i], path, version));
    auto [it, inserted] = first_index.emplace(offset.key, i);
    if (!inserted) {
      return JsonError(path, "duplicate of " + prefix + "offsets[" + std::to_string(it->second) +
                                 "] (" + OffsetKeyText(offset.key) + ")");
    }
    offsets.push_back(offset);
  }
  return offsets;
}

Result<uint64_t> ParseWritten(JsonObjectReader& reader, const std::string& prefix) {
  RTTLOC_ASSIGN_OR_RETURN(int64_t written, reader.RequiredInt("written_usec"));
  if (written < 0) return JsonError(prefix + "written_usec", "want a time >= 0");
  return static_cast<uint64_t>(written);
}

Result<StoredP0> ParseP0(const Json& value, const std::string& path) {
  RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From(value, path));
  StoredP0 p0;
  RTTLOC_ASSIGN_OR_RETURN(p0.ap, reader.RequiredString("ap"));
  if (p0.ap.empty()) return JsonError(path + ".ap", "want a site AP id, or \"*\"");
  RTTLOC_ASSIGN_OR_RETURN(std::string band, reader.RequiredString("band"));
  auto family = ParseBandFamily(band);
  if (!family) return JsonError(path + ".band", family.error().message);
  p0.family = *family;
  RTTLOC_ASSIGN_OR_RETURN(p0.p0_dbm, NumberWithin(reader, path, "p0_dbm", "P0", kStoredMinP0Dbm,
                                                  kStoredMaxP0Dbm, "-120..30", "dBm"));
  RTTLOC_ASSIGN_OR_RETURN(
      p0.sd_db, NumberWithin(reader, path, "sd_db", "sd", 0.0, kStoredMaxP0SdDb, "0..100", "dB"));
  RTTLOC_ASSIGN_OR_RETURN(p0.n, Count(reader, path, "n"));
  RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
  return p0;
}

Result<std::vector<StoredP0>> ParseP0s(JsonObjectReader& reader, const std::string& prefix) {
  RTTLOC_ASSIGN_OR_RETURN(const Json* array, reader.Required("rssi_p0"));
  if (!array->is_array()) return JsonError(prefix + "rssi_p0", "want an array");
  std::vector<StoredP0> p0s;
  std::map<std::pair<std::string, BandFamily>, size_t> first_index;
  for (size_t i = 0; i < array->size(); ++i) {
    const std::string path = prefix + "rssi_p0[" + std::to_string(i) + "]";
    RTTLOC_ASSIGN_OR_RETURN(StoredP0 p0, ParseP0((*array)[i], path));
    auto [it, inserted] = first_index.emplace(std::make_pair(p0.ap, p0.family), i);
    if (!inserted) {
      return JsonError(path, "duplicate of " + prefix + "rssi_p0[" + std::to_string(it->second) +
                                 "] (" + p0.ap + " " + std::string(BandFamilyName(p0.family)) +
                                 ")");
    }
    p0s.push_back(std::move(p0));
  }
  return p0s;
}

Result<DeviceOffsets> ParseDevice(const Json& value, const std::string& path, int64_t version) {
  RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From(value, path));
  DeviceOffsets device;
  RTTLOC_ASSIGN_OR_RETURN(device.device, reader.RequiredString("device"));
  RTTLOC_ASSIGN_OR_RETURN(device.written_usec, ParseWritten(reader, path + "."));
  RTTLOC_ASSIGN_OR_RETURN(device.offsets, ParseOffsets(reader, path + ".", version));
  RTTLOC_ASSIGN_OR_RETURN(device.rssi_p0, ParseP0s(reader, path + "."));
  RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
  return device;
}

Result<OffsetState> ParseState(const Json& document) {
  RTTLOC_ASSIGN_OR_RETURN(auto top, JsonObjectReader::From(document, ""));
  RTTLOC_ASSIGN_OR_RETURN(std::string format, top.RequiredString("format"));
  if (format != kFormat) {
    return JsonError("format", "'" + format + "' is not an offsets state file (want \"" +
                                   std::string(kFormat) + "\")");
  }
  RTTLOC_ASSIGN_OR_RETURN(int64_t version, top.RequiredInt("version"));
  if (version < 1 || version > kOffsetStateVersion) {
    return JsonError("version", "version " + std::to_string(version) +
                                    " is not supported (this rttlocd reads versions 1 to " +
                                    std::to_string(kOffsetStateVersion) + ")");
  }
  OffsetState state;
  RTTLOC_ASSIGN_OR_RETURN(state.site_name, top.RequiredString("site"));
  RTTLOC_ASSIGN_OR_RETURN(state.written_usec, ParseWritten(top, ""));
  if (version < 3) {
    // One device's offsets: version 2 names it, version 1 does not.
    DeviceOffsets device;
    if (version == 2) {
      RTTLOC_ASSIGN_OR_RETURN(device.device, top.RequiredString("device"));
    }
    device.written_usec = state.written_usec;
    RTTLOC_ASSIGN_OR_RETURN(device.offsets, ParseOffsets(top, "", version));
    state.devices.push_back(std::move(device));
  } else {
    RTTLOC_ASSIGN_OR_RETURN(const Json* array, top.Required("devices"));
    if (!array->is_array()) return JsonError("devices", "want an array");
    std::map<std::string, size_t> first_index;
    for (size_t i = 0; i < array->size(); ++i) {
      const std::string path = "devices[" + std::to_string(i) + "]";
      RTTLOC_ASSIGN_OR_RETURN(DeviceOffsets device, ParseDevice((*array)[i], path, version));
      auto [it, inserted] = first_index.emplace(device.device, i);
      if (!inserted) {
        return JsonError(path + ".device", "duplicate of devices[" + std::to_string(it->second) +
                                               "] ('" + device.device + "')");
      }
      state.devices.push_back(std::move(device));
    }
  }
  RTTLOC_RETURN_IF_ERROR(top.CheckNoUnknownKeys());
  return state;
}

}  // namespace

std::vector<LearnedOffset> PersistableOffsets(const std::vector<LearnedOffset>& offsets) {
  std::vector<LearnedOffset> out;
  for (const LearnedOffset& offset : offsets) {
    if (offset.source == OffsetSource::kSite || offset.source == OffsetSource::kPrior) continue;
    out.push_back(offset);
  }
  return out;
}

const DeviceOffsets* FindDeviceOffsets(const OffsetState& state, const std::string& device) {
  const DeviceOffsets* unknown = nullptr;
  const DeviceOffsets* latest = nullptr;
  for (const DeviceOffsets& entry : state.devices) {
    if (entry.device == device) return &entry;
    if (entry.device.empty()) unknown = &entry;
    if (latest == nullptr || entry.written_usec > latest->written_usec) latest = &entry;
  }
  return device.empty() ? latest : unknown;
}

DeviceOffsets* FindDeviceOffsets(OffsetState& state, const std::string& device) {
  return const_cast<DeviceOffsets*>(
      FindDeviceOffsets(static_cast<const OffsetState&>(state), device));
}

std::vector<StoredP0> StoreP0s(const Site& site, const std::vector<LearnedP0>& p0s) {
  std::vector<StoredP0> out;
  for (const LearnedP0& p0 : p0s) {
    if (p0.ap_index >= static_cast<int>(site.aps.size())) continue;
    out.push_back({p0.ap_index < 0 ? std::string("*") : site.aps[p0.ap_index].id, p0.family,
                   p0.p0_dbm, p0.sd_db, p0.n});
  }
  return out;
}

std::vector<LearnedP0> RestorableP0s(const Site& site, const std::vector<StoredP0>& stored) {
  std::map<std::string, int> index;
  for (size_t i = 0; i < site.aps.size(); ++i) index.emplace(site.aps[i].id, static_cast<int>(i));
  std::vector<LearnedP0> out;
  for (const StoredP0& p0 : stored) {
    int ap_index = -1;
    if (p0.ap != "*") {
      auto it = index.find(p0.ap);
      if (it == index.end()) continue;
      ap_index = it->second;
    }
    out.push_back({ap_index, p0.family, p0.p0_dbm, p0.sd_db, p0.n});
  }
  return out;
}

void PutDeviceOffsets(OffsetState& state, const std::string& device, uint64_t written_usec,
                      const std::vector<LearnedOffset>& offsets, std::vector<StoredP0> rssi_p0) {
  PutDeviceOffsets(state, {device, written_usec, offsets, std::move(rssi_p0)});
}

void PutDeviceOffsets(OffsetState& state, DeviceOffsets entry) {
  entry.offsets = PersistableOffsets(entry.offsets);
  auto it = std::find_if(state.devices.begin(), state.devices.end(),
                         [&](const DeviceOffsets& e) { return e.device == entry.device; });
  if (it == state.devices.end()) {
    state.devices.push_back(std::move(entry));
  } else {
    *it = std::move(entry);
  }
  while (state.devices.size() > kMaxStoredDevices) {
    state.devices.erase(std::min_element(state.devices.begin(), state.devices.end(),
                                         [](const DeviceOffsets& a, const DeviceOffsets& b) {
                                           return a.written_usec < b.written_usec;
                                         }));
  }
}

nlohmann::json LearnedOffsetJson(const LearnedOffset& offset) {
  return {{"oui", offset.key.oui.ToString()},
          {"band", std::string(SubBandName(offset.key.band))},
          {"mode", std::string(RangingModeName(offset.key.mode))},
          {"offset_m", offset.offset_m},
          {"sd_m", offset.sd_m},
          {"n", static_cast<uint64_t>(offset.n)},
          {"places", static_cast<uint64_t>(offset.places)},
          {"source", std::string(OffsetSourceName(offset.source))},
          {"mismatch", offset.mismatch}};
}

std::string OffsetStateToJson(const OffsetState& state) {
  Json devices = Json::array();
  for (const DeviceOffsets& device : state.devices) {
    Json offsets = Json::array();
    for (const LearnedOffset& offset : device.offsets) offsets.push_back(LearnedOffsetJson(offset));
    Json p0s = Json::array();
    for (const StoredP0& p0 : device.rssi_p0) {
      p0s.push_back({{"ap", p0.ap},
                     {"band", std::string(BandFamilyName(p0.family))},
                     {"p0_dbm", p0.p0_dbm},
                     {"sd_db", p0.sd_db},
                     {"n", static_cast<uint64_t>(p0.n)}});
    }
    devices.push_back({{"device", device.device},
                       {"written_usec", device.written_usec},
                       {"offsets", std::move(offsets)},
                       {"rssi_p0", std::move(p0s)}});
  }
  Json document = {{"format", std::string(kFormat)},
                   {"version", kOffsetStateVersion},
                   {"site", state.site_name},
                   {"written_usec", state.written_usec},
                   {"devices", std::move(devices)}};
  return document.dump(1) + "\n";
}

Result<OffsetState> ParseOffsetState(std::string_view text, const std::string& source) {
  RTTLOC_ASSIGN_OR_RETURN(Json document, ParseDocument(text, source));
  Result<OffsetState> state = ParseState(document);
  if (!state) return Wrap(state.error(), source);
  return state;
}

}  // namespace rttloc::core
