// The site model and its file format (DESIGN.md sec. 4, docs/formats.md): floors, bounds,
// obstacles, walls, access points with their BSSIDs, known offsets and surveyed floor points.
// Coordinates: x along the site's heading, y 90 degrees to its left, z up, metres. An AP's z and a
// known point's position are relative to the floor of their level.
#ifndef RTTLOC_CORE_SITE_H_
#define RTTLOC_CORE_SITE_H_

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/mac.h"
#include "core/offsets.h"
#include "core/result.h"

namespace rttloc::core {

struct Georef {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double alt_m = 0.0;
  double heading_deg = 0.0;  // compass heading of the site's x axis, clockwise from north
};

struct Floor {
  int level = 0;
  double z_m = 0.0;  // height of this floor above the site's origin
  std::string name;
};

struct Obstacle {
  int level = 0;
  std::vector<Eigen::Vector2d>
      polygon;       // at least 3 vertices; cells whose centre is inside are blocked
  std::string kind;  // free text: "shelf", "building", ...
};

struct Wall {
  int level = 0;
  Eigen::Vector2d from = Eigen::Vector2d::Zero();
  Eigen::Vector2d to = Eigen::Vector2d::Zero();
};

struct SiteAp {
  std::string id;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // z above the floor of `level`
  int level = 0;
  std::vector<MacAddress> bssids;
};

struct KnownPoint {
  std::string id;
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  int level = 0;
};

struct Site {
  std::string name;
  std::optional<Georef> georef;
  std::vector<Floor> floors;  // sorted by level after parsing
  Eigen::Vector2d bounds_min = Eigen::Vector2d::Zero();
  Eigen::Vector2d bounds_max = Eigen::Vector2d::Zero();
  std::vector<Obstacle> obstacles;
  std::vector<Wall> walls;
  std::vector<SiteAp> aps;
  std::vector<OffsetEntry> offsets;
  std::vector<KnownPoint> known_points;

  const Floor* FindFloor(int level) const;
  // Absolute height of a point `height_m` above the floor of `level` (0 for an unknown level).
  double AbsoluteZ(int level, double height_m) const;
};

// Parses and validates a site file's text; errors name `source` and the offending key.
Result<Site> ParseSite(std::string_view text, const std::string& source);
Result<Site> LoadSite(const std::filesystem::path& path);
// Pretty-printed JSON in the site format; ParseSite(SiteToJson(s)) gives s back.
std::string SiteToJson(const Site& site);
Result<void> SaveSite(const Site& site, const std::filesystem::path& path);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SITE_H_
