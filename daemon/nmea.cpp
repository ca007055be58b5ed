#include "daemon/nmea.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>

namespace rttloc::daemon {
namespace {

// For a circular Gaussian, P(r <= R) = 1 - exp(-R^2 / 2 sigma^2); 0.68 at R = 1.5096 sigma.
constexpr double kRadius68PerSigma = 1.5095921;

std::string Sentence(const std::string& body) {
  return "$" + body + "*" + NmeaChecksum(body) + "\r\n";
}

// "ddmm.mmmmm,N" (or dddmm.mmmmm for a longitude), the minutes rounded to 1e-5 (2 cm) first so
// that 59.999996' carries into the degrees instead of printing 60.00000.
std::string Angle(double angle_deg, int degree_digits, char positive, char negative) {
  const double magnitude = std::fabs(angle_deg);
  int degrees = static_cast<int>(std::floor(magnitude));
  double minutes = std::round((magnitude - degrees) * 60.0 * 1e5) / 1e5;
  if (minutes >= 60.0) {
    ++degrees;
    minutes -= 60.0;
  }
  char text[32];
  std::snprintf(text, sizeof text, "%0*d%08.5f,%c", degree_digits, degrees, minutes,
                angle_deg < 0.0 ? negative : positive);
  return text;
}

std::string Meters(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.2f", value);
  return text;
}

}  // namespace

std::string NmeaChecksum(std::string_view body) {
  unsigned sum = 0;
  for (const char c : body) sum ^= static_cast<unsigned char>(c);
  char text[3];
  std::snprintf(text, sizeof text, "%02X", sum & 0xFFu);
  return text;
}

double NmeaHdop(double accuracy_m) {
  if (accuracy_m <= 1.0) return 1.5;
  if (accuracy_m <= 3.0) return 3.0;
  if (accuracy_m <= 50.0) return 8.0;
  if (accuracy_m <= 100.0) return 15.0;
  return 25.0;
}

std::string FormatNmeaEpoch(const NmeaFix& fix) {
  const auto seconds = static_cast<time_t>(fix.utc_usec / 1'000'000);
  const unsigned hundredths = static_cast<unsigned>(fix.utc_usec % 1'000'000 / 10'000);
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char time_text[48], date_text[40];
  std::snprintf(time_text, sizeof time_text, "%02d%02d%02d.%02u", utc.tm_hour, utc.tm_min,
                utc.tm_sec, hundredths);
  std::snprintf(date_text, sizeof date_text, "%02d%02d%02d", utc.tm_mday, utc.tm_mon + 1,
                utc.tm_year % 100);
  const std::string position =
      Angle(fix.latitude_deg, 2, 'N', 'S') + "," + Angle(fix.longitude_deg, 3, 'E', 'W');
  char hdop[16], used[8];
  std::snprintf(hdop, sizeof hdop, "%.1f", NmeaHdop(fix.accuracy_m));
  std::snprintf(used, sizeof used, "%02u", std::min(fix.used_aps, 99u));
  const std::string altitude = fix.altitude_m ? Meters(*fix.altitude_m) : "";
  const std::string sigma = Meters(fix.accuracy_m / kRadius68PerSigma);

  return Sentence("GPGGA," + std::string(time_text) + "," + position + ",1," + used + "," + hdop +
                  "," + altitude + ",M,,M,,") +
         Sentence("GPGST," + std::string(time_text) + ",," + sigma + "," + sigma + ",0.0," + sigma +
                  "," + sigma + ",") +
         Sentence("GPRMC," + std::string(time_text) + ",A," + position + ",,," + date_text +
                  ",,,A");
}

}  // namespace rttloc::daemon
