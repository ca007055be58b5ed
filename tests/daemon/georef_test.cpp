#include "daemon/georef.h"

#include <gtest/gtest.h>

namespace rttloc::daemon {
namespace {

// WGS84 at the equator: one degree of latitude is 110574.27 m, one of longitude 111319.49 m.
constexpr double kLatDegreeM = 110574.2727;
constexpr double kLonDegreeM = 111319.4908;

TEST(GeorefTest, HeadingNorthPutsXNorthAndYWest) {
  const core::Georef origin{0.0, 10.0, 5.0, 0.0};
  const Geodetic north = SiteToGeodetic(origin, 0.01 * kLatDegreeM, 0.0, 2.0);
  EXPECT_NEAR(north.lat_deg, 0.01, 1e-9);
  EXPECT_NEAR(north.lon_deg, 10.0, 1e-12);
  EXPECT_DOUBLE_EQ(north.alt_m, 7.0);
  const Geodetic west = SiteToGeodetic(origin, 0.0, 0.01 * kLonDegreeM, 0.0);
  EXPECT_NEAR(west.lat_deg, 0.0, 1e-12);
  EXPECT_NEAR(west.lon_deg, 10.0 - 0.01, 1e-9);
}

TEST(GeorefTest, HeadingEastPutsXEastAndYNorth) {
  const core::Georef origin{0.0, 0.0, 0.0, 90.0};
  const Geodetic east = SiteToGeodetic(origin, 0.02 * kLonDegreeM, 0.0, 0.0);
  EXPECT_NEAR(east.lon_deg, 0.02, 1e-9);
  EXPECT_NEAR(east.lat_deg, 0.0, 1e-9);
  const Geodetic north = SiteToGeodetic(origin, 0.0, 0.02 * kLatDegreeM, 0.0);
  EXPECT_NEAR(north.lat_deg, 0.02, 1e-9);
  EXPECT_NEAR(north.lon_deg, 0.0, 1e-9);
}

TEST(GeorefTest, LongitudeDegreesShrinkWithLatitude) {
  // At 60 degrees a degree of longitude is about half as long as at the equator.
  const core::Georef origin{60.0, 0.0, 0.0, 90.0};
  const Geodetic east = SiteToGeodetic(origin, 1000.0, 0.0, 0.0);
  const double metres_per_degree = 1000.0 / east.lon_deg;
  EXPECT_NEAR(metres_per_degree, 55800.0, 100.0);  // a cos(60) / sqrt(1 - e2 sin^2(60))
}

}  // namespace
}  // namespace rttloc::daemon
