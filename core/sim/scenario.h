// Simulated places: the site (what the filter is told) plus what only the simulation knows (radio
// channels, transmit powers, how walls and shelves weaken and delay signals, where people walk).
//
// boxstore: Horn 2022's box store (sec. 7-10, Figure 1): an 82 x 107 m floor with shelves between
// aisles, 20 APs inside at 6.5 m (non-uniform; most of one OUI, three in the garden section of
// another) and two outside the building (other OUIs, one with a ~450 m offset), 278 known points
// on a floor-line grid. hotel: sec. 12's hotel/condo complex: 108 x 182 m outdoors between eight
// elongated buildings that hold 25 APs near their mid-lines, sparse in the upper right.
#ifndef RTTLOC_CORE_SIM_SCENARIO_H_
#define RTTLOC_CORE_SIM_SCENARIO_H_

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "core/band.h"
#include "core/mac.h"
#include "core/result.h"
#include "core/sim/range_model.h"
#include "core/sim/walker.h"
#include "core/site.h"

namespace rttloc::core {

// One of an AP's radios: a band, a channel, and the BSSIDs it beacons.
struct ApRadio {
  BandFamily family = BandFamily::k5g;
  int channel = 36;
  int freq_mhz = 5180;  // primary 20 MHz channel centre
  int bw_mhz = 20;
  std::vector<int> bssids;  // indexes into SiteAp::bssids
  double tx_power_dbm = 20.0;
};

struct ScenarioAp {
  Oui oui;
  bool interior = true;  // inside the main floor (the box store's 20)
  std::vector<ApRadio> radios;
};

// What one crossed edge of an obstacle (or one wall) does to a signal.
struct CrossingEffect {
  double loss_db = 0.0;
  double one_sided_excess_m = 0.0;  // added to the range
  double two_sided_excess_m = 0.0;
};

struct Propagation {
  std::map<std::string, CrossingEffect> obstacle_kinds;  // unknown kinds: no effect
  CrossingEffect wall;
  double max_crossing_loss_db = 15.0;
  double path_loss_exponent = 2.3;
  double shadow_sd_db = 4.0;
  double shadow_correlation_m = 6.0;
  double excess_correlation_m = 3.5;   // the position-dependent range error
  double scan_fading_sd_db = 3.0;      // per scan and radio
  double scan_detect_mid_dbm = -88.0;  // detected half of the time at this level
  double scan_detect_width_db = 3.0;
  double range_fading_sd_db = 3.0;  // per burst and radio
  double range_mid_dbm = -79.0;     // an attempt succeeds half of the time at this level
  double range_width_db = 4.0;
};

struct Scenario {
  std::string name;                    // "boxstore", "hotel"
  Site site;                           // with the true offsets, both modes
  std::vector<ScenarioAp> aps;         // parallel to site.aps
  std::vector<std::string> ssids_2g4;  // SSID of a radio's k-th BSSID
  std::vector<std::string> ssids_5g;
  WalkGraph walk_graph;
  WalkerParams walker;
  double device_height_m = 1.2;
  int level = 0;
  Propagation propagation;
  OneSidedRangeParams one_sided;
  TwoSidedRangeParams two_sided;
};

struct ScenarioOptions {
  int bw_mhz = 20;  // 5 GHz APs' bandwidth (20, 40 or 80; 2.4 GHz stays at 20)
};

std::vector<std::string> ScenarioNames();
Result<Scenario> MakeScenario(std::string_view name, const ScenarioOptions& options = {});
Scenario MakeBoxStore(const ScenarioOptions& options = {});
Scenario MakeHotel(const ScenarioOptions& options = {});

int ChannelFrequencyMhz(BandFamily family, int channel);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SIM_SCENARIO_H_
