// NMEA 0183 sentences for a fix (the codec of the NMEA feed, apart from its socket): what
// GeoClue's NMEA source (GGA and RMC, accuracy from HDOP) and gpsd (GST for the error) read.
#ifndef RTTLOC_DAEMON_NMEA_H_
#define RTTLOC_DAEMON_NMEA_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace rttloc::daemon {

struct NmeaFix {
  uint64_t utc_usec = 0;  // CLOCK_REALTIME of the measurement
  double latitude_deg = 0.0;
  double longitude_deg = 0.0;
  std::optional<double> altitude_m;  // above the site's georef datum
  double accuracy_m = 0.0;           // radius holding 68% of the posterior mass
  uint32_t used_aps = 0;
};

// The two hex digits of a sentence's checksum: the XOR of the bytes between '$' and '*'.
std::string NmeaChecksum(std::string_view body);

// The HDOP that GeoClue reads back as an accuracy no smaller than `accuracy_m`: it maps HDOP <= 2
// to 1 m, <= 5 to 3 m, <= 10 to 50 m, <= 20 to 100 m and more to 300 m (and <= 1 to 0 m, never
// written).
double NmeaHdop(double accuracy_m);

// One fix's GGA, GST and RMC sentences, each "$GP...*hh\r\n", to be written in one write():
// GeoClue builds a fix from the last GGA and RMC of each read. Quality 1 and status A (a valid
// fix), the APs used as the satellites, speed and course empty (unknown), no geoid separation.
// GST gives the error as 1-sigma metres of a circular Gaussian with the fix's 68% radius.
std::string FormatNmeaEpoch(const NmeaFix& fix);

}  // namespace rttloc::daemon

#endif  // RTTLOC_DAEMON_NMEA_H_
