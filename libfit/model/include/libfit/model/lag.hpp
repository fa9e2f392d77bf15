// First-order lag of a sensor: the structure follows a temperature (or any
// slow input) with a time constant tau. Written once for the fitter (over a
// log's rows) and the runtime compensator (one step per control cycle):
//
//   y <- y + (1 - exp(-dt / tau)) (x - y),   y = x at the start (steady state).
//
// A lagged channel is named "COLUMN:lag<tau>s" (e.g. temp_C:lag1200s).
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace libfit::model {

// One step of dt_s >= 0 seconds; tau_s > 0. Non-finite x holds the state.
inline double LagStep(double y, double x, double dt_s, double tau_s) noexcept {
  if (!std::isfinite(x)) return y;
  if (!std::isfinite(y)) return x;
  const double a = -std::expm1(-dt_s / tau_s);  // 1 - exp(-dt/tau), accurate for dt << tau
  return y + a * (x - y);
}

inline std::string LagChannelName(const std::string& column, double tau_s) {
  char b[32];
  std::snprintf(b, sizeof b, ":lag%.0fs", tau_s);
  return column + b;
}

// "COLUMN:lag<tau>s" -> column, tau_s; false for other names.
inline bool ParseLagChannel(const std::string& name, std::string* column, double* tau_s) {
  const std::size_t p = name.rfind(":lag");
  if (p == std::string::npos || p == 0 || name.size() < p + 6 || name.back() != 's') return false;
  const std::string num = name.substr(p + 4, name.size() - p - 5);
  char* end = nullptr;
  const double t = std::strtod(num.c_str(), &end);
  if (num.empty() || end != num.c_str() + num.size() || !(t > 0.0) || !std::isfinite(t)) return false;
  if (column) *column = name.substr(0, p);
  if (tau_s) *tau_s = t;
  return true;
}

}  // namespace libfit::model
