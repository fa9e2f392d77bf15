// The verdict's coverage: a direction the tracker saw only at short x leaves
// the compensation undetermined at long x there, which the hold-out on the
// measured dwells cannot see. data/clean's log with the theta = 90 deg rows
// beyond x = 1100 mm removed (x = 0 and 924 left there), against the full
// log, with the limit at 0.02 mm (the full log: 0.006 mm at most; the cut:
// 0.05 mm at theta 90, x 3697). The stated sigma is checked against a second
// method: the change of the fitted dz at that pose between the two fits must
// be within a few stated sigmas.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "deflect_cli.hpp"

namespace {

namespace fs = std::filesystem;
using libfit::test::kDeflect;

using libfit::test::Deflect;

nlohmann::json ReadJson(const fs::path& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}

// Copies data/clean/log.csv without the rows at theta = 90 deg and x > 1100 mm.
void WriteCut(const fs::path& out) {
  std::ifstream in(LIBFIT_SOURCE_DIR "/data/clean/log.csv");
  std::ofstream o(out);
  std::string line;
  int theta_col = -1, x_col = -1;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') {
      o << line << "\n";
      continue;
    }
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    if (theta_col < 0) {
      for (int k = 0; k < static_cast<int>(cells.size()); ++k) {
        if (cells[static_cast<std::size_t>(k)] == "theta_deg") theta_col = k;
        if (cells[static_cast<std::size_t>(k)] == "x_mm") x_col = k;
      }
      ASSERT_GE(theta_col, 0);
      ASSERT_GE(x_col, 0);
      o << line << "\n";
      continue;
    }
    const double th = std::stod(cells[static_cast<std::size_t>(theta_col)]);
    const double x = std::stod(cells[static_cast<std::size_t>(x_col)]);
    if (std::abs(th - 90.0) < 1e-6 && x > 1100.0) continue;
    o << line << "\n";
  }
}

TEST(Coverage, DirectionSeenOnlyAtShortXIsNotDetermined) {
  const fs::path dir = fs::temp_directory_path() / ("deflect_coverage_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  WriteCut(dir / "cut.csv");
  ASSERT_EQ(Deflect("fit " LIBFIT_SOURCE_DIR "/data/clean/log.csv --out " + (dir / "full.json").string() + " --report " +
                    (dir / "full_r.json").string() + " --require-explained --max-dz-sigma 0.02"),
            0);
  EXPECT_EQ(Deflect("fit " + (dir / "cut.csv").string() + " --out " + (dir / "cut.json").string() + " --report " +
                    (dir / "cut_r.json").string() + " --require-explained --max-dz-sigma 0.02"),
            1);  // the gate fails, the outputs are written
  const nlohmann::json full = ReadJson(dir / "full_r.json")["verdict"], cut = ReadJson(dir / "cut_r.json")["verdict"];
  EXPECT_TRUE(full["coverage"]["determined"].get<bool>()) << full.dump(1);
  EXPECT_FALSE(cut["coverage"]["determined"].get<bool>()) << cut.dump(1);
  EXPECT_EQ(cut["status"], "explained");  // the measured dwells are fitted to the noise
  EXPECT_NEAR(cut["coverage"]["at"]["theta_deg"].get<double>(), 90.0, 1e-9);
  EXPECT_GT(cut["coverage"]["at"]["x_mm"].get<double>(), 3000.0);
  EXPECT_NE(cut["message"].get<std::string>().find("not determined"), std::string::npos);
  const double sigma = cut["coverage"]["max_dz_sigma_mm"].get<double>();
  EXPECT_GT(sigma, 3.0 * full["coverage"]["max_dz_sigma_mm"].get<double>());

  // Second method: dz of both files at that pose (the full fit as truth).
  const auto& at = cut["coverage"]["at"];
  std::ofstream(dir / "pose.csv") << "z_mm,x_mm,theta_deg\n"
                                  << at["z_mm"].get<double>() << "," << at["x_mm"].get<double>() << ","
                                  << at["theta_deg"].get<double>() << "\n";
  auto dz = [&](const std::string& comp) {
    const std::string out = (dir / (comp + ".out")).string();
    EXPECT_EQ(std::system((kDeflect + " compensate " + (dir / (comp + ".json")).string() + " --in " +
                           (dir / "pose.csv").string() + " > " + out + " 2>/dev/null").c_str()),
              0);
    std::ifstream f(out);
    std::string hdr, row;
    while (std::getline(f, hdr) && (hdr.empty() || hdr[0] == '#')) {
    }
    std::getline(f, row);
    std::vector<std::string> h, r;
    std::stringstream hs(hdr), rs(row);
    for (std::string c; std::getline(hs, c, ',');) h.push_back(c);
    for (std::string c; std::getline(rs, c, ',');) r.push_back(c);
    for (std::size_t k = 0; k < h.size() && k < r.size(); ++k)
      if (h[k] == "dz_mm") return std::stod(r[k]);
    ADD_FAILURE() << "no dz_mm in " << hdr;
    return 0.0;
  };
  const double diff = std::abs(dz("cut") - dz("full"));
  EXPECT_LT(diff, 4.0 * sigma) << "dz moved " << diff << " mm, stated sigma " << sigma << " mm";
  fs::remove_all(dir);
}

}  // namespace
