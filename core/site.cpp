#include "core/site.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "core/file_io.h"
#include "core/json_reader.h"

namespace rttloc::core {
namespace {

std::string Index(const std::string& key, size_t i) { return key + "[" + std::to_string(i) + "]"; }

Result<const Json*> RequiredArray(JsonObjectReader& reader, std::string_view key) {
  RTTLOC_ASSIGN_OR_RETURN(const Json* value, reader.Required(key));
  if (!value->is_array()) return JsonError(reader.PathOf(key), "want an array");
  return value;
}

// Missing optional arrays read as empty.
Result<const Json*> OptionalArray(JsonObjectReader& reader, std::string_view key) {
  static const Json kEmpty = Json::array();
  const Json* value = reader.Find(key);
  if (value == nullptr) return &kEmpty;
  if (!value->is_array()) return JsonError(reader.PathOf(key), "want an array");
  return value;
}

Result<int> ReadLevel(JsonObjectReader& reader, const std::set<int>& levels) {
  RTTLOC_ASSIGN_OR_RETURN(int64_t level, reader.RequiredInt("level"));
  if (levels.count(static_cast<int>(level)) == 0) {
    return JsonError(reader.PathOf("level"),
                     "level " + std::to_string(level) + " is not one of the site's floors");
  }
  return static_cast<int>(level);
}

Result<Georef> ParseGeoref(const Json& value) {
  RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From(value, "georef"));
  Georef georef;
  RTTLOC_ASSIGN_OR_RETURN(georef.lat_deg, reader.RequiredNumber("lat"));
  RTTLOC_ASSIGN_OR_RETURN(georef.lon_deg, reader.RequiredNumber("lon"));
  RTTLOC_ASSIGN_OR_RETURN(auto alt_m, reader.OptionalNumber("alt_m"));
  RTTLOC_ASSIGN_OR_RETURN(auto heading_deg, reader.OptionalNumber("heading_deg"));
  RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
  if (std::fabs(georef.lat_deg) > 90.0) return JsonError("georef.lat", "want -90..90 degrees");
  if (std::fabs(georef.lon_deg) > 180.0) return JsonError("georef.lon", "want -180..180 degrees");
  georef.alt_m = alt_m.value_or(0.0);
  georef.heading_deg = heading_deg.value_or(0.0);
  if (georef.heading_deg < 0.0 || georef.heading_deg >= 360.0) {
    return JsonError("georef.heading_deg", "want 0 <= heading < 360 degrees");
  }
  return georef;
}

Result<std::vector<Floor>> ParseFloors(JsonObjectReader& top) {
  RTTLOC_ASSIGN_OR_RETURN(const Json* array, RequiredArray(top, "floors"));
  if (array->empty()) return JsonError("floors", "want at least one floor");
  std::vector<Floor> floors;
  std::set<int> seen;
  for (size_t i = 0; i < array->size(); ++i) {
    RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From((*array)[i], Index("floors", i)));
    Floor floor;
    RTTLOC_ASSIGN_OR_RETURN(int64_t level, reader.RequiredInt("level"));
    floor.level = static_cast<int>(level);
    RTTLOC_ASSIGN_OR_RETURN(floor.z_m, reader.RequiredNumber("z_m"));
    RTTLOC_ASSIGN_OR_RETURN(auto name, reader.OptionalString("name"));
    floor.name = name.value_or("");
    RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
    if (!seen.insert(floor.level).second) {
      return JsonError(reader.PathOf("level"), "level " + std::to_string(level) + " appears twice");
    }
    floors.push_back(floor);
  }
  std::sort(floors.begin(), floors.end(),
            [](const Floor& a, const Floor& b) { return a.level < b.level; });
  return floors;
}

Result<void> ParseBounds(JsonObjectReader& top, Site& site) {
  RTTLOC_ASSIGN_OR_RETURN(const Json* value, top.Required("bounds"));
  RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From(*value, "bounds"));
  RTTLOC_ASSIGN_OR_RETURN(const Json* min, reader.Required("min"));
  RTTLOC_ASSIGN_OR_RETURN(const Json* max, reader.Required("max"));
  RTTLOC_ASSIGN_OR_RETURN(site.bounds_min, JsonVec2(*min, "bounds.min"));
  RTTLOC_ASSIGN_OR_RETURN(site.bounds_max, JsonVec2(*max, "bounds.max"));
  RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
  if (!(site.bounds_max.array() > site.bounds_min.array()).all()) {
    return JsonError("bounds", "max must exceed min on both axes");
  }
  return Ok();
}

Result<std::vector<Obstacle>> ParseObstacles(JsonObjectReader& top, const std::set<int>& levels) {
  RTTLOC_ASSIGN_OR_RETURN(const Json* array, OptionalArray(top, "obstacles"));
  std::vector<Obstacle> obstacles;
  for (size_t i = 0; i < array->size(); ++i) {
    const std::string path = Index("obstacles", i);
    RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From((*array)[i], path));
    Obstacle obstacle;
    RTTLOC_ASSIGN_OR_RETURN(obstacle.level, ReadLevel(reader, levels));
    RTTLOC_ASSIGN_OR_RETURN(const Json* polygon, reader.Required("polygon"));
    if (!polygon->is_array() || polygon->size() < 3) {
      return JsonError(path + ".polygon", "want an array of at least 3 [x, y] points");
    }
    for (size_t k = 0; k < polygon->size(); ++k) {
      RTTLOC_ASSIGN_OR_RETURN(auto point, JsonVec2((*polygon)[k], Index(path + ".polygon", k)));
      obstacle.polygon.push_back(point);
    }
    RTTLOC_ASSIGN_OR_RETURN(auto kind, reader.OptionalString("kind"));
    obstacle.kind = kind.value_or("");
    RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
    obstacles.push_back(std::move(obstacle));
  }
  return obstacles;
}

Result<std::vector<Wall>> ParseWalls(JsonObjectReader& top, const std::set<int>& levels) {
  RTTLOC_ASSIGN_OR_RETURN(const Json* array, OptionalArray(top, "walls"));
  std::vector<Wall> walls;
  for (size_t i = 0; i < array->size(); ++i) {
    const std::string path = Index("walls", i);
    RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From((*array)[i], path));
    Wall wall;
    RTTLOC_ASSIGN_OR_RETURN(wall.level, ReadLevel(reader, levels));
    RTTLOC_ASSIGN_OR_RETURN(const Json* from, reader.Required("from"));
    RTTLOC_ASSIGN_OR_RETURN(const Json* to, reader.Required("to"));
    RTTLOC_ASSIGN_OR_RETURN(wall.from, JsonVec2(*from, path + ".from"));
    RTTLOC_ASSIGN_OR_RETURN(wall.to, JsonVec2(*to, path + ".to"));
    RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
    if (wall.from == wall.to) return JsonError(path, "from and to are the same point");
    walls.push_back(wall);
  }
  return walls;
}

Result<std::vector<SiteAp>> ParseAps(JsonObjectReader& top, const std::set<int>& levels) {
  RTTLOC_ASSIGN_OR_RETURN(const Json* array, RequiredArray(top, "aps"));
  std::vector<SiteAp> aps;
  std::set<std::string> ids;
  std::map<MacAddress, std::string> owner;
  for (size_t i = 0; i < array->size(); ++i) {
    const std::string path = Index("aps", i);
    RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From((*array)[i], path));
    SiteAp ap;
    RTTLOC_ASSIGN_OR_RETURN(ap.id, reader.RequiredString("id"));
    if (ap.id.empty()) return JsonError(path + ".id", "must not be empty");
    if (!ids.insert(ap.id).second) return JsonError(path + ".id", "'" + ap.id + "' appears twice");
    RTTLOC_ASSIGN_OR_RETURN(const Json* position, reader.Required("position"));
    RTTLOC_ASSIGN_OR_RETURN(ap.position, JsonVec3(*position, path + ".position"));
    RTTLOC_ASSIGN_OR_RETURN(ap.level, ReadLevel(reader, levels));
    RTTLOC_ASSIGN_OR_RETURN(const Json* bssids, reader.Required("bssids"));
    if (!bssids->is_array() || bssids->empty()) {
      return JsonError(path + ".bssids", "want a non-empty array of MAC addresses");
    }
    for (size_t k = 0; k < bssids->size(); ++k) {
      const std::string bssid_path = Index(path + ".bssids", k);
      if (!(*bssids)[k].is_string()) return JsonError(bssid_path, "want a MAC address string");
      auto mac = ParseMac((*bssids)[k].get<std::string>());
      if (!mac) return JsonError(bssid_path, mac.error().message);
      auto [it, inserted] = owner.emplace(*mac, ap.id);
      if (!inserted) {
        return JsonError(bssid_path,
                         mac->ToString() + " already belongs to AP '" + it->second + "'");
      }
      ap.bssids.push_back(*mac);
    }
    RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
    aps.push_back(std::move(ap));
  }
  return aps;
}

Result<std::vector<OffsetEntry>> ParseOffsets(JsonObjectReader& top) {
  RTTLOC_ASSIGN_OR_RETURN(const Json* array, OptionalArray(top, "offsets"));
  std::vector<OffsetEntry> offsets;
  std::set<OffsetKey> keys;
  for (size_t i = 0; i < array->size(); ++i) {
    const std::string path = Index("offsets", i);
    RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From((*array)[i], path));
    OffsetEntry entry;
    RTTLOC_ASSIGN_OR_RETURN(std::string oui, reader.RequiredString("oui"));
    auto parsed_oui = ParseOui(oui);
    if (!parsed_oui) return JsonError(path + ".oui", parsed_oui.error().message);
    entry.key.oui = *parsed_oui;
    RTTLOC_ASSIGN_OR_RETURN(std::string band, reader.RequiredString("band"));
    auto parsed_band = ParseSubBand(band);
    if (!parsed_band) return JsonError(path + ".band", parsed_band.error().message);
    entry.key.band = *parsed_band;
    RTTLOC_ASSIGN_OR_RETURN(std::string mode, reader.RequiredString("mode"));
    auto parsed_mode = ParseRangingMode(mode);
    if (!parsed_mode) return JsonError(path + ".mode", parsed_mode.error().message);
    entry.key.mode = *parsed_mode;
    RTTLOC_ASSIGN_OR_RETURN(entry.offset_m, reader.RequiredNumber("offset_m"));
    RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
    if (!keys.insert(entry.key).second) {
      return JsonError(path, "offset for " + oui + " " + band + " " + mode + " appears twice");
    }
    offsets.push_back(entry);
  }
  return offsets;
}

Result<std::vector<KnownPoint>> ParseKnownPoints(JsonObjectReader& top,
                                                 const std::set<int>& levels) {
  RTTLOC_ASSIGN_OR_RETURN(const Json* array, OptionalArray(top, "known_points"));
  std::vector<KnownPoint> points;
  std::set<std::string> ids;
  for (size_t i = 0; i < array->size(); ++i) {
    const std::string path = Index("known_points", i);
    RTTLOC_ASSIGN_OR_RETURN(auto reader, JsonObjectReader::From((*array)[i], path));
    KnownPoint point;
    RTTLOC_ASSIGN_OR_RETURN(point.id, reader.RequiredString("id"));
    if (!ids.insert(point.id).second) {
      return JsonError(path + ".id", "'" + point.id + "' appears twice");
    }
    RTTLOC_ASSIGN_OR_RETURN(const Json* position, reader.Required("position"));
    RTTLOC_ASSIGN_OR_RETURN(point.position, JsonVec2(*position, path + ".position"));
    RTTLOC_ASSIGN_OR_RETURN(point.level, ReadLevel(reader, levels));
    RTTLOC_RETURN_IF_ERROR(reader.CheckNoUnknownKeys());
    points.push_back(std::move(point));
  }
  return points;
}

Result<Site> ParseSiteJson(const Json& json) {
  RTTLOC_ASSIGN_OR_RETURN(auto top, JsonObjectReader::From(json, ""));
  RTTLOC_ASSIGN_OR_RETURN(std::string format, top.RequiredString("format"));
  if (format != "rttloc-site") {
    return JsonError("format", "want \"rttloc-site\", got \"" + format + "\"");
  }
  RTTLOC_ASSIGN_OR_RETURN(int64_t version, top.RequiredInt("version"));
  if (version != 1) {
    return JsonError("version", "unsupported version " + std::to_string(version) + " (want 1)");
  }
  Site site;
  RTTLOC_ASSIGN_OR_RETURN(site.name, top.RequiredString("name"));
  if (const Json* georef = top.Find("georef")) {
    RTTLOC_ASSIGN_OR_RETURN(site.georef, ParseGeoref(*georef));
  }
  RTTLOC_ASSIGN_OR_RETURN(site.floors, ParseFloors(top));
  std::set<int> levels;
  for (const Floor& floor : site.floors) levels.insert(floor.level);
  RTTLOC_RETURN_IF_ERROR(ParseBounds(top, site));
  RTTLOC_ASSIGN_OR_RETURN(site.obstacles, ParseObstacles(top, levels));
  RTTLOC_ASSIGN_OR_RETURN(site.walls, ParseWalls(top, levels));
  RTTLOC_ASSIGN_OR_RETURN(site.aps, ParseAps(top, levels));
  RTTLOC_ASSIGN_OR_RETURN(site.offsets, ParseOffsets(top));
  RTTLOC_ASSIGN_OR_RETURN(site.known_points, ParseKnownPoints(top, levels));
  RTTLOC_RETURN_IF_ERROR(top.CheckNoUnknownKeys());
  return site;
}

Json Vec(const Eigen::Vector2d& v) { return Json::array({v.x(), v.y()}); }
Json Vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

}  // namespace

const Floor* Site::FindFloor(int level) const {
  for (const Floor& floor : floors) {
    if (floor.level == level) return &floor;
  }
  return nullptr;
}

double Site::AbsoluteZ(int level, double height_m) const {
  const Floor* floor = FindFloor(level);
  return (floor != nullptr ? floor->z_m : 0.0) + height_m;
}

Result<Site> ParseSite(std::string_view text, const std::string& source) {
  RTTLOC_ASSIGN_OR_RETURN(Json json, ParseJsonText(text, source));
  auto site = ParseSiteJson(json);
  if (!site) return Wrap(site.error(), source);
  return site;
}

Result<Site> LoadSite(const std::filesystem::path& path) {
  RTTLOC_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  return ParseSite(text, path.string());
}

std::string SiteToJson(const Site& site) {
  Json json = Json::object();
  json["format"] = "rttloc-site";
  json["version"] = 1;
  json["name"] = site.name;
  if (site.georef) {
    json["georef"] = {{"lat", site.georef->lat_deg},
                      {"lon", site.georef->lon_deg},
                      {"alt_m", site.georef->alt_m},
                      {"heading_deg", site.georef->heading_deg}};
  }
  Json floors = Json::array();
  for (const Floor& floor : site.floors) {
    floors.push_back({{"level", floor.level}, {"z_m", floor.z_m}, {"name", floor.name}});
  }
  json["floors"] = floors;
  json["bounds"] = {{"min", Vec(site.bounds_min)}, {"max", Vec(site.bounds_max)}};
  Json obstacles = Json::array();
  for (const Obstacle& obstacle : site.obstacles) {
    Json polygon = Json::array();
    for (const auto& point : obstacle.polygon) polygon.push_back(Vec(point));
    Json item = {{"level", obstacle.level}, {"polygon", polygon}};
    if (!obstacle.kind.empty()) item["kind"] = obstacle.kind;
    obstacles.push_back(item);
  }
  json["obstacles"] = obstacles;
  Json walls = Json::array();
  for (const Wall& wall : site.walls) {
    walls.push_back({{"level", wall.level}, {"from", Vec(wall.from)}, {"to", Vec(wall.to)}});
  }
  json["walls"] = walls;
  Json aps = Json::array();
  for (const SiteAp& ap : site.aps) {
    Json bssids = Json::array();
    for (const MacAddress& mac : ap.bssids) bssids.push_back(mac.ToString());
    aps.push_back(
        {{"id", ap.id}, {"position", Vec(ap.position)}, {"level", ap.level}, {"bssids", bssids}});
  }
  json["aps"] = aps;
  if (!site.offsets.empty()) {
    Json offsets = Json::array();
    for (const OffsetEntry& entry : site.offsets) {
      offsets.push_back({{"oui", entry.key.oui.ToString()},
                         {"band", std::string(SubBandName(entry.key.band))},
                         {"mode", std::string(RangingModeName(entry.key.mode))},
                         {"offset_m", entry.offset_m}});
    }
    json["offsets"] = offsets;
  }
  if (!site.known_points.empty()) {
    Json points = Json::array();
    for (const KnownPoint& point : site.known_points) {
      points.push_back(
          {{"id", point.id}, {"position", Vec(point.position)}, {"level", point.level}});
    }
    json["known_points"] = points;
  }
  return json.dump(1) + "\n";
}

Result<void> SaveSite(const Site& site, const std::filesystem::path& path) {
  return WriteFileText(path, SiteToJson(site));
}

}  // namespace rttloc::core
