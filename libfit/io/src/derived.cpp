#include "libfit/io/derived.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace libfit::io {

bool DerivedOptions::IsValid(std::string* error) const {
  if (!(direction_deadband_mm >= 0) || !std::isfinite(direction_deadband_mm) || !(direction_deadband_deg >= 0) ||
      !std::isfinite(direction_deadband_deg)) {
    if (error) *error = "DerivedOptions: deadbands must be finite and >= 0";
    return false;
  }
  return true;
}

namespace {

// Collapses rows with equal t into one point (mean y); group[i] = point of row i.
struct Points {
  std::vector<double> t, y;
  std::vector<std::size_t> group;
};

Points Collapse(const std::vector<double>& t, const std::vector<double>& y) {
  if (t.size() != y.size()) throw std::invalid_argument("derived: t and y differ in length");
  Points p;
  p.group.resize(t.size());
  std::size_t count = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (i == 0 || t[i] != t[i - 1]) {
      if (count > 1) p.y.back() /= static_cast<double>(count);
      p.t.push_back(t[i]);
      p.y.push_back(y[i]);
      count = 1;
    } else {
      p.y.back() += y[i];
      ++count;
    }
    p.group[i] = p.t.size() - 1;
  }
  if (count > 1) p.y.back() /= static_cast<double>(count);
  return p;
}

std::vector<double> Expand(const Points& p, const std::vector<double>& v) {
  std::vector<double> out(p.group.size());
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = v[p.group[i]];
  return out;
}

}  // namespace

std::vector<double> Velocity(const std::vector<double>& t_s, const std::vector<double>& y) {
  const Points p = Collapse(t_s, y);
  const std::size_t n = p.t.size();
  std::vector<double> v(n, 0.0);
  if (n >= 2) {
    for (std::size_t k = 1; k + 1 < n; ++k) {
      const double h1 = p.t[k] - p.t[k - 1], h2 = p.t[k + 1] - p.t[k];
      // Second-order three-point derivative on a non-uniform grid; the middle
      // term is written as a difference so a constant y gives exactly 0.
      const double d1 = (p.y[k] - p.y[k - 1]) / h1, d2 = (p.y[k + 1] - p.y[k]) / h2;
      v[k] = (h2 * d1 + h1 * d2) / (h1 + h2);
    }
    if (n == 2) {
      v[0] = v[1] = (p.y[1] - p.y[0]) / (p.t[1] - p.t[0]);
    } else {
      // One-sided second-order: v0 = d1 - h1 * (d2 - d1) / (h1 + h2) ... written via slopes.
      const double h1 = p.t[1] - p.t[0], h2 = p.t[2] - p.t[1];
      const double d1 = (p.y[1] - p.y[0]) / h1, d2 = (p.y[2] - p.y[1]) / h2;
      v[0] = d1 - h1 * (d2 - d1) / (h1 + h2);
      const double g1 = p.t[n - 2] - p.t[n - 3], g2 = p.t[n - 1] - p.t[n - 2];
      const double e1 = (p.y[n - 2] - p.y[n - 3]) / g1, e2 = (p.y[n - 1] - p.y[n - 2]) / g2;
      v[n - 1] = e2 + g2 * (e2 - e1) / (g1 + g2);
    }
  }
  return Expand(p, v);
}

std::vector<double> Acceleration(const std::vector<double>& t_s, const std::vector<double>& y) {
  const Points p = Collapse(t_s, y);
  const std::size_t n = p.t.size();
  std::vector<double> a(n, 0.0);
  if (n >= 3) {
    for (std::size_t k = 1; k + 1 < n; ++k) {
      const double h1 = p.t[k] - p.t[k - 1], h2 = p.t[k + 1] - p.t[k];
      const double d1 = (p.y[k] - p.y[k - 1]) / h1, d2 = (p.y[k + 1] - p.y[k]) / h2;
      a[k] = 2.0 * (d2 - d1) / (h1 + h2);
    }
    a[0] = a[1];
    a[n - 1] = a[n - 2];
  }
  return Expand(p, a);
}

std::vector<double> Direction(const std::vector<double>& y, double deadband) {
  std::vector<double> d(y.size(), 0.0);
  double dir = 0.0;
  double extreme = y.empty() ? 0.0 : y[0];  // last max (dir > 0) / min (dir < 0); start value while dir == 0
  for (std::size_t i = 0; i < y.size(); ++i) {
    const double v = y[i];
    if (dir > 0) {
      if (v > extreme) extreme = v;
      else if (v < extreme - deadband) dir = -1, extreme = v;
    } else if (dir < 0) {
      if (v < extreme) extreme = v;
      else if (v > extreme + deadband) dir = 1, extreme = v;
    } else {
      if (v > extreme + deadband) dir = 1, extreme = v;
      else if (v < extreme - deadband) dir = -1, extreme = v;
    }
    d[i] = dir;
  }
  return d;
}

std::vector<double> UnwrapDeg(const std::vector<double>& theta_deg) {
  std::vector<double> u(theta_deg.size());
  double shift = 0.0;
  for (std::size_t i = 0; i < u.size(); ++i) {
    if (i > 0) {
      const double step = theta_deg[i] + shift - u[i - 1];
      shift -= 360.0 * std::round(step / 360.0);
    }
    u[i] = theta_deg[i] + shift;
  }
  return u;
}

double MedianTimeStep(const std::vector<double>& t_s) {
  std::vector<double> d;
  d.reserve(t_s.size());
  for (std::size_t i = 1; i < t_s.size(); ++i)
    if (t_s[i] > t_s[i - 1]) d.push_back(t_s[i] - t_s[i - 1]);
  if (d.empty()) return 0.0;
  auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  return *mid;
}

std::vector<std::string> AxisColumns(const Log& log) {
  std::vector<std::string> cols;
  for (const char* c : {"z_mm", "theta_deg", "x_mm"})
    if (log.Find(c) != nullptr) cols.emplace_back(c);
  if (log.has_T && log.Find("T_mm") != nullptr) cols.emplace_back("T_mm");
  return cols;
}

void AddDerivedChannels(Log& log, const DerivedOptions& options) {
  std::string err;
  if (!options.IsValid(&err)) throw std::invalid_argument(err);
  auto put = [&log](const std::string& name, std::vector<double> v) {
    for (Channel& c : log.derived)
      if (c.name == name) {
        c.values = std::move(v);
        return;
      }
    log.derived.push_back(Channel{name, std::move(v)});
  };
  for (const std::string& col : AxisColumns(log)) {
    const bool angle = col == "theta_deg";
    const std::vector<double> y = angle ? UnwrapDeg(*log.Find(col)) : *log.Find(col);
    put(col + ":velocity", Velocity(log.t_s, y));
    put(col + ":acceleration", Acceleration(log.t_s, y));
    put(col + ":direction", Direction(y, angle ? options.direction_deadband_deg : options.direction_deadband_mm));
  }
}

}  // namespace libfit::io
