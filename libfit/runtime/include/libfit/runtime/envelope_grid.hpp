// Grids filling a compensation envelope, shared by the monotonicity check
// (comp_file.cpp), the legacy projection grid (legacy_residual.hpp, also
// used by libfit/export) and `deflect diff`.
#pragma once

#include <string>
#include <vector>

#include "libfit/model/model.hpp"
#include "libfit/runtime/comp_file.hpp"

namespace libfit::runtime {

struct GridAxis {
  int slot = 0;
  std::vector<double> values;  // in the channel's unit
};

struct GridSizes {
  int z = 2, x = 2, theta_full = 4, channel = 2;
};

const ChannelRange* FindRange(const std::vector<ChannelRange>& envelope, const std::string& name) noexcept;

// True when every factor on the theta slot is periodic (angles wrap).
bool ThetaPeriodic(const model::Model& model) noexcept;

// One axis per model variable (slot order). Indicator channels use the
// basis levels inside the range. Returns false (message) when the envelope
// lacks a variable.
bool BuildGrid(const model::Model& model, const std::vector<ChannelRange>& envelope, const GridSizes& sizes,
               std::vector<GridAxis>* axes, std::string* error);

long GridPoints(const std::vector<GridAxis>& axes) noexcept;

// Calls f(in) for every grid point; the last axis varies fastest.
template <typename F>
void ForEachGridPoint(const std::vector<GridAxis>& axes, F&& f) {
  const std::size_t n = axes.size();
  std::vector<std::size_t> idx(n, 0);
  std::vector<double> in(n, 0.0);
  for (const auto& a : axes)
    if (a.values.empty()) return;
  for (;;) {
    for (std::size_t k = 0; k < n; ++k) in[k] = axes[k].values[idx[k]];
    f(in.data());
    std::size_t k = n;
    while (k > 0) {
      --k;
      if (++idx[k] < axes[k].values.size()) break;
      idx[k] = 0;
      if (k == 0) return;
    }
    if (n == 0) return;
  }
}

}  // namespace libfit::runtime
