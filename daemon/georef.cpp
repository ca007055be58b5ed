#include "daemon/georef.h"

#include <cmath>
#include <numbers>

namespace rttloc::daemon {

Geodetic SiteToGeodetic(const core::Georef& georef, double x_m, double y_m, double z_m) {
  constexpr double kA = 6378137.0;          // WGS84 semi-major axis
  constexpr double kE2 = 6.69437999014e-3;  // first eccentricity squared
  constexpr double kDeg = std::numbers::pi / 180.0;
  const double heading = georef.heading_deg * kDeg;
  // x points along the heading (clockwise from north); y is x turned 90 degrees anticlockwise.
  const double east_m = x_m * std::sin(heading) - y_m * std::cos(heading);
  const double north_m = x_m * std::cos(heading) + y_m * std::sin(heading);
  const double lat = georef.lat_deg * kDeg;
  const double w = 1.0 - kE2 * std::sin(lat) * std::sin(lat);
  const double meridional_m = kA * (1.0 - kE2) / (w * std::sqrt(w));
  const double prime_vertical_m = kA / std::sqrt(w);
  Geodetic out;
  out.lat_deg = georef.lat_deg + north_m / meridional_m / kDeg;
  out.lon_deg = georef.lon_deg + east_m / (prime_vertical_m * std::cos(lat)) / kDeg;
  out.alt_m = georef.alt_m + z_m;
  return out;
}

}  // namespace rttloc::daemon
