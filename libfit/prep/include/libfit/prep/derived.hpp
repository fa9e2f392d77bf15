// Derived channels of a log (docs/formats.md): for every axis column
// (z_mm, theta_deg, x_mm and T_mm when present) `COLUMN:velocity` (unit/s),
// `COLUMN:acceleration` (unit/s^2) and `COLUMN:direction` (-1, 0, +1). Time
// is t_s. Stored in Log::derived, found with Log::Find.
#pragma once

#include <string>
#include <vector>

#include "libfit/io/log.hpp"
#include "libfit/prep/time_base.hpp"

namespace libfit::prep {

struct DerivedOptions {
  // Direction flips only after the axis has moved back by more than this from
  // its last extreme (hysteresis against encoder jitter); 0 = the sign of the
  // last nonzero position increment.
  double direction_deadband_mm = 0.0;   // z_mm, x_mm, T_mm
  double direction_deadband_deg = 0.0;  // theta_deg
  // Each side of a velocity/acceleration difference spans at least this long
  // (s), and at least kSpanQuanta x the stamps' jitter (time_base.hpp): at 1 kHz
  // the difference skips rows, so rounded stamps and position noise do not
  // make a dwell look like motion. At <= 100 Hz it is the neighbouring rows.
  double min_span_s = 0.01;

  bool IsValid(std::string* error) const;
};

// Stamp jitters per side of a difference: a one-quantum error moves the
// velocity by at most 1/kSpanQuanta of itself.
inline constexpr double kSpanQuanta = 10.0;

// The span (s) AddDerivedChannels and the classifier difference over:
// max(min_span_s, kSpanQuanta x jitter_s).
double DifferenceSpan(const TimeBase& time_base, const DerivedOptions& options);

// d/dt of y over t (t non-decreasing). Rows sharing a time form one point
// (their mean) and get the same value: robust to repeated t. Second-order
// non-uniform three-point differences inside (the outer points the nearest
// at least min_span_s away on each side; 0: the neighbours), one-sided at the
// ends; 0 when all rows share one time.
std::vector<double> Velocity(const std::vector<double>& t_s, const std::vector<double>& y, double min_span_s = 0.0);
// d2/dt2 of y over t, same treatment (end values copied from the neighbour).
std::vector<double> Acceleration(const std::vector<double>& t_s, const std::vector<double>& y,
                                 double min_span_s = 0.0);
// Sign of the last nonzero movement (held while stationary; 0 before any).
std::vector<double> Direction(const std::vector<double>& y, double deadband);
// theta_deg with 360-degree jumps between consecutive rows removed (a wrapped
// angle log); the axis cannot turn more than 180 degrees in one sample.
std::vector<double> UnwrapDeg(const std::vector<double>& theta_deg);

// The axis columns of `log` that get derived channels.
std::vector<std::string> AxisColumns(const io::Log& log);

// Computes (or recomputes) the derived channels of every axis column into
// log.derived. Throws std::invalid_argument on invalid options.
void AddDerivedChannels(io::Log& log, const DerivedOptions& options = {});

}  // namespace libfit::prep
