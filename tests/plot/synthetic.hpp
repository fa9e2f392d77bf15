// Synthetic plot inputs for the plot tests (no fit engine needed): a dwell
// grid with an x^3 bending effect the baseline misses and the final fit removes.
#pragma once

#include <cmath>
#include <random>

#include "libfit/fit/binned.hpp"
#include "libfit/plot/fit_plots.hpp"
#include "libfit/plot/from_fit.hpp"

namespace libfit::plot::test {

inline double TrueDz(double z, double x, double th_deg) {
  const double xn = x / 1500.0, zn = z / 800.0;
  return 2.0 * xn * xn * (1.0 + 0.2 * zn) * (1.0 + 0.1 * std::cos(th_deg * M_PI / 180.0));
}

inline FitPlotData SyntheticFitPlotData(unsigned seed, int stations = 2) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.004);
  FitPlotData d;
  d.title = "synthetic";
  ChannelData x{"x_mm", {}, true, {}, {}, {}}, z{"z_mm", {}, true, {}, {}, {}}, th{"theta_deg", {}, true, {}, {}, {}},
      pay{"payload_kg", {}, false, "binned mean differs from 0 (p < 1e-6)", {}, {}};
  d.stations.resize(static_cast<std::size_t>(stations));
  for (int s = 0; s < stations; ++s) d.stations[static_cast<std::size_t>(s)].name = "log.csv#" + std::to_string(s);
  const double thetas[3] = {0.0, 90.0, 180.0};
  int g = 0;
  for (double t : thetas)
    for (int iz = 0; iz < 4; ++iz)
      for (int ix = 0; ix < 7; ++ix, ++g) {
        const double xv = 250.0 * ix, zv = 200.0 * iz + 50.0, p = (g % 3) * 10.0;
        x.values.push_back(xv);
        z.values.push_back(zv);
        th.values.push_back(t);
        pay.values.push_back(p);
        const double cubic = 0.03 * std::pow(xv / 1500.0, 3) - 0.01;  // missed by the baseline
        d.residual_before_mm.push_back(cubic + noise(rng));
        d.residual_after_mm.push_back(noise(rng));
        auto& st = d.stations[static_cast<std::size_t>(g % stations)];
        st.dx_mm.push_back(noise(rng));
        st.dy_mm.push_back(noise(rng));
        st.dz_mm.push_back(d.residual_after_mm.back() + noise(rng));
      }
  d.channels = {x, z, th, pay};
  for (auto& ch : d.channels) {
    ch.before = MakeProfile(fit::BinResidual(ch.values, d.residual_before_mm));
    ch.after = MakeProfile(fit::BinResidual(ch.values, d.residual_after_mm));
  }
  for (double t : thetas) {
    DzSurface s;
    s.theta_deg = t;
    s.dz_mm = Grid{0, 1500, 50, 650, 31, 25, {}};
    s.sigma_mm = s.dz_mm;
    for (int j = 0; j < 25; ++j)
      for (int i = 0; i < 31; ++i) {
        const double xv = 50.0 * i, zv = 50.0 + 25.0 * j;
        s.dz_mm.values.push_back(TrueDz(zv, xv, t));
        // Uncertainty grows away from the measured poses' centre.
        s.sigma_mm.values.push_back(0.002 + 0.004 * std::pow((xv - 750.0) / 750.0, 2) + 0.002 * std::pow((zv - 350.0) / 300.0, 2));
      }
    for (int iz = 0; iz < 4; ++iz)
      for (int ix = 0; ix < 7; ++ix) {
        s.sample_x_mm.push_back(250.0 * ix);
        s.sample_z_mm.push_back(200.0 * iz + 50.0);
      }
    s.held_at = "T_mm = 0";
    d.surfaces.push_back(std::move(s));
  }
  return d;
}

}  // namespace libfit::plot::test
