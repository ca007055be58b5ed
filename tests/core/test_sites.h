// Small hand-checkable sites for core tests.
#ifndef RTTLOC_TESTS_CORE_TEST_SITES_H_
#define RTTLOC_TESTS_CORE_TEST_SITES_H_

#include <string>

#include "core/site.h"

namespace rttloc::core::testing {

// An open single-level rectangle from (0, 0) to (width, height) with no APs.
inline Site OpenSite(double width_m, double height_m) {
  Site site;
  site.name = "test";
  site.floors = {{0, 0.0, "ground"}};
  site.bounds_min = {0.0, 0.0};
  site.bounds_max = {width_m, height_m};
  return site;
}

inline MacAddress Mac(const std::string& text) { return *ParseMac(text); }

inline SiteAp MakeAp(const std::string& id, double x, double y, double z,
                     std::initializer_list<const char*> bssids) {
  SiteAp ap;
  ap.id = id;
  ap.position = {x, y, z};
  for (const char* bssid : bssids) ap.bssids.push_back(Mac(bssid));
  return ap;
}

}  // namespace rttloc::core::testing

#endif  // RTTLOC_TESTS_CORE_TEST_SITES_H_
