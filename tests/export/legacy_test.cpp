// The legacy 12-delta projection (paper Eq. 5-8): a paper model projects onto
// itself, a general model's table is a least-squares optimum with the stated
// figures, and the CSV / C-header exports carry the table.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

#include "libfit/export/comp_file_writer.hpp"
#include "libfit/export/legacy.hpp"
#include "libfit/model/paper.hpp"
#include "libfit/runtime/comp_file.hpp"
#include "libfit/runtime/legacy_residual.hpp"
#include "runtime/fixtures.hpp"

namespace libfit::exporter {
namespace {

using runtime::CompFile;
using runtime::kLegacyGridChannel;
using runtime::kLegacyGridThetaFull;
using runtime::kLegacyGridX;
using runtime::kLegacyGridZ;
using runtime::LegacyTable;
using runtime::LoadCompFile;
using runtime::LoadError;
using runtime::LoadStatus;
using runtime::testing::GeneralComp;
using runtime::testing::PaperComp;

TEST(Legacy, PaperModelProjectsOntoItself) {
  const CompFile f = PaperComp();
  const LegacyTable t = ProjectToPaper(f.model, f.envelope, f.x_max_mm, f.z_max_mm);
  const auto d = runtime::testing::PaperDeltasExample();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(t.delta_mm[i][j], d[i][j], 1e-9);
  EXPECT_LT(t.projection_max_abs_mm, 1e-9);
  EXPECT_EQ(t.grid_points, long{kLegacyGridZ} * kLegacyGridX * kLegacyGridThetaFull);
}

// The projection of a general model is a least-squares optimum: on the same
// grid as ProjectToPaper, re-evaluated here, the residual is orthogonal to
// every paper regressor (first-order optimality, independent of the eigen
// solver), and the stated rms/max errors match the re-evaluation.
TEST(Legacy, GeneralModelIsLeastSquaresOptimum) {
  CompFile f = GeneralComp();
  const std::string text = SerializeCompFile(f);
  CompFile g;
  ASSERT_EQ(LoadCompFile(text, &g, static_cast<LoadError*>(nullptr)), LoadStatus::kOk);
  const LegacyTable& t = g.legacy;
  EXPECT_GT(t.projection_rms_mm, 1e-3);  // the general model is not of paper form
  const model::Model p = model::PaperModel(f.x_max_mm, f.z_max_mm, t.delta_mm);
  const double th_lo = -100.0, th_hi = 190.0;
  const int nth = static_cast<int>(std::ceil(kLegacyGridThetaFull * (th_hi - th_lo) / 360.0)) + 1;
  const int npay = kLegacyGridChannel;
  double ss = 0.0, mx = 0.0;
  long n = 0;
  std::array<double, 12> r_row{}, row2{}, row{};
  for (int iz = 0; iz < kLegacyGridZ; ++iz)
    for (int ix = 0; ix < kLegacyGridX; ++ix)
      for (int it = 0; it < nth; ++it)
        for (int ip = 0; ip < npay; ++ip)
          for (int arm = 1; arm <= 2; ++arm) {
            const double in[5] = {50.0 + 2100.0 * iz / (kLegacyGridZ - 1), 1500.0 * ix / (kLegacyGridX - 1),
                                  th_lo + (th_hi - th_lo) * it / (nth - 1), 150.0 * ip / (npay - 1),
                                  static_cast<double>(arm)};
            const double r = g.model.Evaluate(in) - p.Evaluate(in);
            p.DesignRow(in, row.data());
            for (int k = 0; k < 12; ++k) {
              r_row[k] += r * row[k];
              row2[k] += row[k] * row[k];
            }
            ss += r * r;
            mx = std::max(mx, std::abs(r));
            ++n;
          }
  EXPECT_EQ(t.grid_points, n);
  EXPECT_NEAR(std::sqrt(ss / n), t.projection_rms_mm, 1e-9 * t.projection_rms_mm);
  EXPECT_NEAR(mx, t.projection_max_abs_mm, 1e-9 * t.projection_max_abs_mm);
  for (int k = 0; k < 12; ++k)
    EXPECT_LT(std::abs(r_row[k]), 1e-9 * std::sqrt(ss * row2[k])) << "regressor " << k;
}

TEST(Legacy, CsvAndHeaderCarryTheTable) {
  CompFile g;
  ASSERT_EQ(LoadCompFile(SerializeCompFile(PaperComp()), &g, static_cast<LoadError*>(nullptr)), LoadStatus::kOk);
  const std::string csv = LegacyCsv(g);
  EXPECT_NE(csv.find("i,j,z_mm,theta_deg,delta_mm\n"), std::string::npos);
  // Every delta appears with its nodes, read back to the same double.
  std::istringstream in(csv);
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 'i') continue;
    int i, j;
    double z, th, d;
    ASSERT_EQ(std::sscanf(line.c_str(), "%d,%d,%lf,%lf,%lf", &i, &j, &z, &th, &d), 5) << line;
    EXPECT_EQ(d, g.legacy.delta_mm[i - 1][j - 1]);
    EXPECT_EQ(th, model::kPaperThetaNodesDeg[static_cast<std::size_t>(j - 1)]);
    EXPECT_EQ(z, g.z_max_mm * (i - 1) / 2.0);
    ++rows;
  }
  EXPECT_EQ(rows, 12);
  const std::string h = LegacyCHeader(g);
  EXPECT_NE(h.find("static const double deflect_delta_mm[3][4] = {"), std::string::npos);
  EXPECT_NE(h.find("#define DEFLECT_X_MAX_MM 1500.0\n"), std::string::npos);
}

}  // namespace
}  // namespace libfit::exporter
