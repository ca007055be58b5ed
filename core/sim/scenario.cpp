#include "core/sim/scenario.h"

#include <algorithm>
#include <cstdio>

#include "core/obstacle_index.h"
#include "core/offsets.h"

namespace rttloc::core {
namespace {

Obstacle Rect(double x0, double y0, double x1, double y1, const char* kind) {
  Obstacle obstacle;
  obstacle.level = 0;
  obstacle.polygon = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  obstacle.kind = kind;
  return obstacle;
}

Wall MakeWall(double x0, double y0, double x1, double y1) {
  Wall wall;
  wall.level = 0;
  wall.from = {x0, y0};
  wall.to = {x1, y1};
  return wall;
}

LineSegment Horizontal(double y, double x0, double x1) { return {{x0, y}, {x1, y}}; }
LineSegment Vertical(double x, double y0, double y1) { return {{x, y0}, {x, y1}}; }

// The widest channel an AP on this primary channel can use (channel 165 has no 40/80 MHz pair).
int MaxBandwidthMhz(BandFamily family, int channel) {
  if (family == BandFamily::k2g4) return 20;
  if (channel >= 165) return 20;
  return 80;
}

struct ApSpec {
  const char* id;
  double x_m, y_m, z_m;
  Oui oui;
  int channel_2g4;
  int channel_5g;
  bool interior;
};

// BSSIDs: OUI, then a scenario byte, the AP's number and (band << 4 | k).
MacAddress MakeBssid(const Oui& oui, uint8_t scenario_byte, int ap_number, int band, int k) {
  MacAddress mac;
  mac.bytes = {oui.bytes[0],
               oui.bytes[1],
               oui.bytes[2],
               scenario_byte,
               static_cast<uint8_t>(ap_number),
               static_cast<uint8_t>(band * 16 + k)};
  return mac;
}

void AddAps(Scenario& scenario, const std::vector<ApSpec>& specs, uint8_t scenario_byte,
            int bssids_2g4, int bssids_5g, const ScenarioOptions& options) {
  int number = 0;
  for (const ApSpec& spec : specs) {
    ++number;
    SiteAp site_ap;
    site_ap.id = spec.id;
    site_ap.position = {spec.x_m, spec.y_m, spec.z_m};
    site_ap.level = 0;
    ScenarioAp ap;
    ap.oui = spec.oui;
    ap.interior = spec.interior;
    const struct {
      BandFamily family;
      int channel, count, band;
      double tx_power_dbm;
    } radios[] = {{BandFamily::k2g4, spec.channel_2g4, bssids_2g4, 0, 17.0},
                  {BandFamily::k5g, spec.channel_5g, bssids_5g, 1, 20.0}};
    for (const auto& r : radios) {
      ApRadio radio;
      radio.family = r.family;
      radio.channel = r.channel;
      radio.freq_mhz = ChannelFrequencyMhz(r.family, r.channel);
      const int wanted_mhz = r.family == BandFamily::k2g4 ? 20 : options.bw_mhz;
      radio.bw_mhz = std::min(wanted_mhz, MaxBandwidthMhz(r.family, r.channel));
      radio.tx_power_dbm = r.tx_power_dbm;
      for (int k = 0; k < r.count; ++k) {
        radio.bssids.push_back(static_cast<int>(site_ap.bssids.size()));
        site_ap.bssids.push_back(MakeBssid(spec.oui, scenario_byte, number, r.band, k));
      }
      ap.radios.push_back(radio);
    }
    scenario.site.aps.push_back(std::move(site_ap));
    scenario.aps.push_back(std::move(ap));
  }
}

struct OffsetSpec {
  Oui oui;
  SubBand band;
  double one_sided_m;
  double two_sided_m;
};

// The true offsets of the sub-bands the scenario's APs use.
void AddOffsets(Scenario& scenario, const std::vector<OffsetSpec>& specs) {
  for (const OffsetSpec& spec : specs) {
    bool used = false;
    for (const ScenarioAp& ap : scenario.aps) {
      for (const ApRadio& radio : ap.radios) {
        used |= ap.oui == spec.oui && SubBandFromFrequency(radio.freq_mhz) == spec.band;
      }
    }
    if (!used) continue;
    scenario.site.offsets.push_back(
        {{spec.oui, spec.band, RangingMode::kOneSided}, spec.one_sided_m});
    scenario.site.offsets.push_back(
        {{spec.oui, spec.band, RangingMode::kTwoSided}, spec.two_sided_m});
  }
}

Oui MakeOui(uint8_t a, uint8_t b, uint8_t c) { return Oui{{a, b, c}}; }

void AddOuterWalls(Site& site) {
  const double x0 = site.bounds_min.x(), y0 = site.bounds_min.y();
  const double x1 = site.bounds_max.x(), y1 = site.bounds_max.y();
  site.walls.push_back(MakeWall(x0, y0, x1, y0));
  site.walls.push_back(MakeWall(x1, y0, x1, y1));
  site.walls.push_back(MakeWall(x1, y1, x0, y1));
  site.walls.push_back(MakeWall(x0, y1, x0, y0));
}

}  // namespace

int ChannelFrequencyMhz(BandFamily family, int channel) {
  switch (family) {
    case BandFamily::k2g4:
      return channel == 14 ? 2484 : 2407 + 5 * channel;
    case BandFamily::k5g:
      return 5000 + 5 * channel;
    case BandFamily::k6g:
      return 5950 + 5 * channel;
  }
  return 0;
}

std::vector<std::string> ScenarioNames() { return {"boxstore", "hotel"}; }

Result<Scenario> MakeScenario(std::string_view name, const ScenarioOptions& options) {
  if (options.bw_mhz != 20 && options.bw_mhz != 40 && options.bw_mhz != 80) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "bandwidth " + std::to_string(options.bw_mhz) + " MHz: want 20, 40 or 80");
  }
  if (name == "boxstore") return MakeBoxStore(options);
  if (name == "hotel") return MakeHotel(options);
  return MakeError(ErrorCode::kNotFound,
                   "unknown scenario '" + std::string(name) + "' (want boxstore or hotel)");
}

Scenario MakeBoxStore(const ScenarioOptions& options) {
  Scenario scenario;
  scenario.name = "boxstore";
  Site& site = scenario.site;
  site.name = "Box store (simulated after Horn 2022, Figure 1)";
  site.georef = Georef{42.3601, -71.0942, 10.0, 0.0};
  site.floors = {{0, 0.0, "Main floor"}};
  site.bounds_min = {0.0, 0.0};
  site.bounds_max = {82.0, 107.0};

  // Shelves run along y in two banks either side of a cross aisle; a department on the right has
  // shelves along x; the garden section (upper right) is walled off with two openings.
  for (int k = 0; k <= 8; ++k)
    site.obstacles.push_back(Rect(8 + 5 * k, 5, 9 + 5 * k, 9, "checkout"));
  site.obstacles.push_back(Rect(0.5, 16.5, 2.0, 94.0, "shelf"));
  for (int k = 0; k <= 13; ++k)
    site.obstacles.push_back(Rect(7 + 4 * k, 16.5, 8.4 + 4 * k, 52.5, "shelf"));
  for (int k = 0; k <= 10; ++k)
    site.obstacles.push_back(Rect(7 + 4 * k, 56.5, 8.4 + 4 * k, 93.5, "shelf"));
  for (int k = 0; k <= 7; ++k) {
    site.obstacles.push_back(Rect(66.0, 19.0 + 4.5 * k, 78.5, 20.4 + 4.5 * k, "shelf"));
  }
  for (double x : {52.0, 57.5}) {
    for (double y : {61.0, 71.0, 81.0})
      site.obstacles.push_back(Rect(x, y, x + 3.0, y + 6.0, "table"));
  }
  site.obstacles.push_back(Rect(2.0, 99.5, 62.0, 106.0, "shelf"));
  for (double x : {67.0, 75.0}) {
    for (double y : {64.0, 78.0, 92.0})
      site.obstacles.push_back(Rect(x, y, x + 4.0, y + 10.0, "table"));
  }
  AddOuterWalls(site);
  site.walls.push_back(MakeWall(64.0, 60.0, 64.0, 74.0));
  site.walls.push_back(MakeWall(64.0, 78.0, 64.0, 107.0));
  site.walls.push_back(MakeWall(64.0, 60.0, 71.0, 60.0));
  site.walls.push_back(MakeWall(75.0, 60.0, 82.0, 60.0));

  const Oui main_oui = MakeOui(0xa0, 0xb1, 0xc2);
  const Oui garden_oui = MakeOui(0xb4, 0xc5, 0xd6);
  const Oui outside_oui = MakeOui(0xc8, 0xd9, 0xea);
  const Oui odd_oui = MakeOui(0xd0, 0xe1, 0xf2);  // the paper's "non-standard" ~450 m offset
  // Denser near the front, sparse at the back; about a third on DFS channels at 5 GHz.
  const std::vector<ApSpec> aps = {
      {"ap-01", 9, 11, 6.5, main_oui, 1, 36, true},
      {"ap-02", 27, 6, 6.5, main_oui, 6, 52, true},
      {"ap-03", 45, 10, 6.5, main_oui, 11, 149, true},
      {"ap-04", 66, 8, 6.5, main_oui, 1, 100, true},
      {"ap-05", 17, 25, 6.5, main_oui, 11, 40, true},
      {"ap-06", 38, 30, 6.5, main_oui, 1, 157, true},
      {"ap-07", 57, 22, 6.5, main_oui, 6, 56, true},
      {"ap-08", 7, 44, 6.5, main_oui, 6, 44, true},
      {"ap-09", 28, 46, 6.5, main_oui, 11, 161, true},
      {"ap-10", 49, 40, 6.5, main_oui, 1, 108, true},
      {"ap-11", 72, 34, 6.5, main_oui, 11, 48, true},
      {"ap-12", 19, 64, 6.5, main_oui, 6, 165, true},
      {"ap-13", 40, 71, 6.5, main_oui, 1, 60, true},
      {"ap-14", 57, 64, 6.5, main_oui, 11, 36, true},
      {"ap-15", 11, 86, 6.5, main_oui, 1, 153, true},
      {"ap-16", 34, 92, 6.5, main_oui, 6, 116, true},
      {"ap-17", 55, 101, 6.5, main_oui, 11, 44, true},
      {"ap-18", 70, 68, 6.5, garden_oui, 6, 132, true},
      {"ap-19", 78, 84, 6.5, garden_oui, 1, 149, true},
      {"ap-20", 69, 100, 6.5, garden_oui, 11, 40, true},
      {"out-01", -6, 62, 3.5, outside_oui, 6, 157, false},
      {"out-02", 88, 18, 4.0, odd_oui, 11, 36, false},
  };
  AddAps(scenario, aps, 0x10, 2, 3, options);
  AddOffsets(scenario, {
                           {main_oui, SubBand::k2g4, 2571.4, 0.9},
                           {main_oui, SubBand::k5gLow, 2634.8, 0.4},
                           {main_oui, SubBand::k5gDfs, 2641.3, 0.5},
                           {main_oui, SubBand::k5gHigh, 2628.1, 0.3},
                           {garden_oui, SubBand::k2g4, 2452.6, -0.8},
                           {garden_oui, SubBand::k5gLow, 2706.2, 1.6},
                           {garden_oui, SubBand::k5gDfs, 2698.7, 1.4},
                           {garden_oui, SubBand::k5gHigh, 2711.5, 1.9},
                           {outside_oui, SubBand::k2g4, 2489.3, 2.1},
                           {outside_oui, SubBand::k5gHigh, 2597.6, -1.2},
                           {odd_oui, SubBand::k2g4, 452.8, 0.7},
                           {odd_oui, SubBand::k5gLow, 461.4, -0.3},
                       });
  scenario.ssids_2g4 = {"BoxStore", "BoxStore-Guest"};
  scenario.ssids_5g = {"BoxStore", "BoxStore-Guest", "BoxStore-Ops"};

  std::vector<LineSegment> lines = {
      Horizontal(2.5, 4.5, 80.2),  Horizontal(14.0, 4.5, 80.2), Horizontal(54.5, 4.5, 80.2),
      Horizontal(96.0, 4.5, 62.3), Vertical(4.5, 2.5, 96.0),    Vertical(50.2, 54.5, 96.0),
      Vertical(56.25, 54.5, 96.0), Vertical(62.3, 14.0, 96.0),  Vertical(80.2, 2.5, 54.5),
  };
  for (int k = 0; k <= 12; ++k) lines.push_back(Vertical(9.7 + 4 * k, 14.0, 54.5));
  for (int k = 0; k <= 9; ++k) lines.push_back(Vertical(9.7 + 4 * k, 54.5, 96.0));
  for (int k = 0; k <= 6; ++k) lines.push_back(Horizontal(21.95 + 4.5 * k, 62.3, 80.2));
  for (double y : {69.0, 79.0, 89.0}) lines.push_back(Horizontal(y, 50.2, 62.3));
  for (double x : {11.0, 21.0, 31.0, 41.0, 51.0, 66.0}) lines.push_back(Vertical(x, 2.5, 14.0));
  // Garden: entered through the openings at x = 64, y = 76 and y = 60, x = 73.
  for (double y : {62.0, 90.0, 104.5}) lines.push_back(Horizontal(y, 65.5, 80.5));
  lines.push_back(Horizontal(76.0, 62.3, 80.5));
  for (double x : {65.5, 80.5}) lines.push_back(Vertical(x, 62.0, 104.5));
  lines.push_back(Vertical(73.0, 54.5, 104.5));
  scenario.walk_graph = BuildWalkGraph(lines);

  // Known points: the intersections of floor lines 4.2 m apart that are not under (or within
  // 0.3 m of) a shelf or table: Figure 1's 278 cyan dots.
  const ObstacleIndex index(site, 0);
  int next_id = 1;
  for (int row = 0; 2.25 + 4.2 * row < site.bounds_max.y(); ++row) {
    for (int column = 0; 1.75 + 4.2 * column < site.bounds_max.x(); ++column) {
      const Eigen::Vector2d point(1.75 + 4.2 * column, 2.25 + 4.2 * row);
      if (index.InsideObstacle(point) || index.ClearanceM(point) < 0.3) continue;
      char id[16];
      std::snprintf(id, sizeof(id), "p%03d", next_id++);
      site.known_points.push_back({id, point, 0});
    }
  }

  Propagation& propagation = scenario.propagation;
  propagation.obstacle_kinds["shelf"] = {0.6, 0.0, 0.1};
  propagation.obstacle_kinds["table"] = {0.3, 0.0, 0.05};
  propagation.obstacle_kinds["checkout"] = {0.3, 0.0, 0.05};
  propagation.wall = {5.0, 0.5, 0.4};
  return scenario;
}

Scenario MakeHotel(const ScenarioOptions& options) {
  Scenario scenario;
  scenario.name = "hotel";
  Site& site = scenario.site;
  site.name = "Hotel/condo complex (simulated after Horn 2022, sec. 12)";
  site.georef = Georef{25.7907, -80.1300, 2.0, 0.0};
  site.floors = {{0, 0.0, "Grounds"}};
  site.bounds_min = {0.0, 0.0};
  site.bounds_max = {108.0, 182.0};
  const double buildings[8][4] = {
      {10, 10, 46, 24}, {60, 10, 98, 24}, {10, 40, 24, 92},   {40, 40, 54, 92},
      {70, 40, 98, 54}, {70, 70, 98, 84}, {10, 110, 56, 124}, {70, 104, 84, 168},
  };
  for (const auto& b : buildings)
    site.obstacles.push_back(Rect(b[0], b[1], b[2], b[3], "building"));

  const Oui west_oui = MakeOui(0xe4, 0xf5, 0x06);
  const Oui east_oui = MakeOui(0xf8, 0x09, 0x1a);
  // Near the buildings' mid-lines, on the ground or first floor; one AP only in the upper right.
  const std::vector<ApSpec> aps = {
      {"b1-1", 15, 17, 2.8, west_oui, 1, 36, true},
      {"b1-2", 24, 17, 5.8, west_oui, 6, 52, true},
      {"b1-3", 33, 17, 2.8, west_oui, 11, 149, true},
      {"b1-4", 42, 17, 5.8, west_oui, 1, 44, true},
      {"b2-1", 65, 17, 5.8, west_oui, 6, 100, true},
      {"b2-2", 74, 17, 2.8, west_oui, 11, 157, true},
      {"b2-3", 84, 17, 5.8, west_oui, 1, 40, true},
      {"b2-4", 93, 17, 2.8, west_oui, 6, 60, true},
      {"b3-1", 17, 46, 2.8, west_oui, 11, 161, true},
      {"b3-2", 17, 59, 5.8, west_oui, 1, 48, true},
      {"b3-3", 17, 72, 2.8, west_oui, 6, 108, true},
      {"b3-4", 17, 86, 5.8, west_oui, 11, 153, true},
      {"b4-1", 47, 47, 5.8, west_oui, 1, 36, true},
      {"b4-2", 47, 60, 2.8, west_oui, 6, 56, true},
      {"b4-3", 47, 73, 5.8, west_oui, 11, 44, true},
      {"b4-4", 47, 86, 2.8, west_oui, 1, 165, true},
      {"b5-1", 75, 47, 2.8, east_oui, 6, 149, true},
      {"b5-2", 84, 47, 5.8, east_oui, 11, 116, true},
      {"b5-3", 93, 47, 2.8, east_oui, 1, 40, true},
      {"b6-1", 76, 77, 5.8, east_oui, 6, 157, true},
      {"b6-2", 86, 77, 2.8, east_oui, 11, 64, true},
      {"b6-3", 95, 77, 5.8, east_oui, 1, 48, true},
      {"b7-1", 20, 117, 2.8, east_oui, 6, 36, true},
      {"b7-2", 44, 117, 5.8, east_oui, 11, 124, true},
      {"b8-1", 77, 110, 2.8, east_oui, 1, 161, true},
  };
  AddAps(scenario, aps, 0x20, 2, 2, options);
  AddOffsets(scenario, {
                           {west_oui, SubBand::k2g4, 2556.2, 0.6},
                           {west_oui, SubBand::k5gLow, 2619.7, 0.2},
                           {west_oui, SubBand::k5gDfs, 2625.4, 0.8},
                           {west_oui, SubBand::k5gHigh, 2613.9, 0.1},
                           {east_oui, SubBand::k2g4, 2483.5, 1.8},
                           {east_oui, SubBand::k5gLow, 2672.6, -1.1},
                           {east_oui, SubBand::k5gDfs, 2668.0, -0.9},
                           {east_oui, SubBand::k5gHigh, 2679.3, -1.4},
                       });
  scenario.ssids_2g4 = {"Resort", "Resort-Guest"};
  scenario.ssids_5g = {"Resort", "Resort-Guest"};

  const std::vector<LineSegment> lines = {
      Horizontal(4, 4, 104),    Horizontal(32, 4, 104),  Horizontal(62, 28, 36),
      Horizontal(62, 62, 104),  Horizontal(98, 4, 104),  Horizontal(132, 4, 62),
      Horizontal(132, 90, 104), Horizontal(176, 4, 104), Vertical(4, 4, 176),
      Vertical(32, 32, 98),     Vertical(53, 4, 32),     Vertical(62, 32, 176),
      Vertical(104, 4, 176),    Vertical(90, 98, 176),   Vertical(30, 132, 176),
  };
  scenario.walk_graph = BuildWalkGraph(lines);

  Propagation& propagation = scenario.propagation;
  propagation.obstacle_kinds["building"] = {8.0, 1.0, 0.8};
  propagation.max_crossing_loss_db = 24.0;
  propagation.path_loss_exponent = 2.2;
  propagation.shadow_sd_db = 5.0;
  propagation.shadow_correlation_m = 8.0;
  propagation.excess_correlation_m = 5.0;
  return scenario;
}

}  // namespace rttloc::core
