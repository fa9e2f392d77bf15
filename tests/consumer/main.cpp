// Minimal controller: builds the paper model and checks inverse/forward agree.
#include <cmath>
#include <cstdio>

#include "libfit/model/paper.hpp"

int main() {
  libfit::model::Deltas d{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) d[i][j] = 10.0 + i + 0.5 * j;  // mm
  const auto m = libfit::model::PaperModel(3697.0, 2400.0, d);
  double in[3] = {1200.0, 3000.0, 45.0};  // z_r mm, x mm, theta deg
  const double dz = m.Evaluate(in);
  double fw[3] = {in[0] + dz, in[1], in[2]};
  const auto r = m.Forward(fw);
  const double err = std::fabs(r.z_r_mm - in[0]);
  std::printf("consumer: dz = %.6f mm, forward error = %.3g mm\n", dz, err);
  return (r.status == libfit::model::ForwardStatus::kOk && err < 1e-9) ? 0 : 1;
}
