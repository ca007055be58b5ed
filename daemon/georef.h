// Site coordinates to WGS84 (DESIGN.md sec. 4: x along the site's compass heading, y 90 degrees to
// its left, z up, from the georeferenced origin). East and north come from rotating (x, y) by the
// heading; latitude and longitude from the local tangent plane with WGS84's meridional and
// prime-vertical radii of curvature at the origin, which is exact to millimetres over a building.
#ifndef RTTLOC_DAEMON_GEOREF_H_
#define RTTLOC_DAEMON_GEOREF_H_

#include "core/site.h"

namespace rttloc::daemon {

struct Geodetic {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double alt_m = 0.0;  // the origin's altitude plus z
};

Geodetic SiteToGeodetic(const core::Georef& georef, double x_m, double y_m, double z_m);

}  // namespace rttloc::daemon

#endif  // RTTLOC_DAEMON_GEOREF_H_
