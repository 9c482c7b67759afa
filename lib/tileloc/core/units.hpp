#pragma once
// Lengths and angles on the command line carry unit suffixes; inside, everything is SI
// (metres, radians, seconds).
#include <string>
#include <vector>

namespace tileloc {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kInch = 0.0254;
inline constexpr double kFoot = 0.3048;
inline constexpr double deg2rad(double d) { return d * kPi / 180.0; }
inline constexpr double rad2deg(double r) { return r * 180.0 / kPi; }

// "12in", "0.3048m", "30cm", "1ft", "5mm", "12" (no suffix = default_unit). Throws UsageError.
double parse_length(const std::string& text, const std::string& default_unit = "m");
// "2deg", "0.03rad", "2" (no suffix = default_unit: "deg" or "rad"). Throws UsageError.
double parse_angle(const std::string& text, const std::string& default_unit = "rad");
// "2ms", "0.1s", "100us". Throws UsageError.
double parse_duration(const std::string& text, const std::string& default_unit = "s");
// Comma-separated list, e.g. "1m,2ft,0.5"; each element parsed by the function above.
std::vector<double> parse_length_list(const std::string& text, const std::string& default_unit = "m");
// A pose "x,y,theta": lengths and an angle, e.g. "1m,2m,90deg".
struct Pose2;
Pose2 parse_pose(const std::string& text);

}  // namespace tileloc
