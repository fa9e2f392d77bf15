#include "libfit/model/invertibility.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace libfit::model {

bool EnvelopeGrid::IsValid(const Model& m, std::string* why) const {
  auto fail = [&](const std::string& s) {
    if (why) *why = s;
    return false;
  };
  const size_t nv = static_cast<size_t>(m.num_variables());
  if (lo.size() != nv || hi.size() != nv || n.size() != nv) return fail("envelope: lo, hi, n need one entry per model slot");
  for (size_t k = 0; k < nv; ++k) {
    if (!std::isfinite(lo[k]) || !std::isfinite(hi[k]) || hi[k] < lo[k])
      return fail("envelope: slot " + m.variables()[k] + " needs finite lo <= hi");
    if (n[k] < 1) return fail("envelope: slot " + m.variables()[k] + " needs n >= 1");
  }
  return true;
}

EnvelopeGrid DefaultEnvelope(const Model& m, double x_max_mm, double z_max_mm, const std::vector<double>& extra_values) {
  EnvelopeGrid g;
  g.lo = {0.0, 0.0, -180.0};
  g.hi = {z_max_mm, x_max_mm, 180.0};
  g.n = {65, 17, 73};
  for (int k = 3; k < m.num_variables(); ++k) {
    const double v = static_cast<size_t>(k - 3) < extra_values.size() ? extra_values[k - 3] : 0.0;
    g.lo.push_back(v);
    g.hi.push_back(v);
    g.n.push_back(1);
  }
  return g;
}

InvertibilityReport CheckInvertibility(const Model& m, const EnvelopeGrid& grid, double min_allowed_slope,
                                       long long max_samples) {
  std::string why;
  if (!grid.IsValid(m, &why)) throw std::invalid_argument(why);
  const int nv = m.num_variables();
  long long total = 1;
  for (int k = 0; k < nv; ++k) {
    total *= grid.n[k];
    if (total > max_samples) throw std::invalid_argument("envelope: too many samples");
  }
  InvertibilityReport r;
  r.min_slope = std::numeric_limits<double>::infinity();
  std::vector<int> idx(nv, 0);
  std::vector<double> in(nv), J(nv);
  bool finite = true;
  for (long long s = 0; s < total; ++s) {
    for (int k = 0; k < nv; ++k)
      in[k] = grid.n[k] == 1 ? grid.lo[k] : grid.lo[k] + (grid.hi[k] - grid.lo[k]) * idx[k] / (grid.n[k] - 1);
    m.Evaluate(in.data(), J.data());
    const double slope = 1.0 + J[kSlotZ];
    if (!std::isfinite(slope)) {
      if (finite) r.at = in;  // report the first non-finite sample
      finite = false;
    } else if (finite && slope < r.min_slope) {
      r.min_slope = slope;
      r.at = in;
    }
    for (int k = nv - 1; k >= 0; --k) {
      if (++idx[k] < grid.n[k]) break;
      idx[k] = 0;
    }
  }
  r.samples = total;
  if (!finite) r.min_slope = std::numeric_limits<double>::quiet_NaN();
  r.invertible = finite && r.min_slope > min_allowed_slope;
  return r;
}

}  // namespace libfit::model
