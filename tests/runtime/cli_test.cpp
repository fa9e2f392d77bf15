// `deflect compensate` and `deflect export` run as the user runs them: the
// printed numbers are the runtime's, bad input exits 2 naming file:line:col,
// no output file is left or clobbered on failure.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "fixtures.hpp"
#include "libfit/export/comp_file_writer.hpp"
#include "libfit/export/legacy.hpp"
#include "libfit/runtime/compensator.hpp"
#include "libfit/model/paper.hpp"

namespace libfit::runtime {
namespace {

using exporter::LegacyCHeader;
using exporter::LegacyCsv;
using exporter::SerializeCompFile;

const std::string kDeflect = std::string(LIBFIT_BINARY_DIR) + "/apps/deflect";

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
void WriteAll(const std::string& path, const std::string& s) { std::ofstream(path, std::ios::binary) << s; }

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::string(LIBFIT_BINARY_DIR) + "/cli_runtime_test_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    comp_ = dir_ + "/comp.json";
    std::ofstream(comp_, std::ios::binary) << SerializeCompFile(testing::GeneralComp());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  // Runs deflect with args (a shell string); returns the exit status, fills stderr.
  int Run(const std::string& args, std::string* err = nullptr) {
    const std::string cmd = "cd '" + dir_ + "' && '" + kDeflect + "' " + args + " 2> stderr.txt";
    const int rc = std::system(cmd.c_str());
    if (err) *err = ReadAll(dir_ + "/stderr.txt");
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
  std::string dir_, comp_;
};

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  int Col(const std::string& name) const {
    for (std::size_t k = 0; k < header.size(); ++k)
      if (header[k] == name) return static_cast<int>(k);
    return -1;
  }
};
Csv ParseCsv(const std::string& text) {
  Csv c;
  std::istringstream in(text);
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    if (first) c.header = cells; else c.rows.push_back(cells);
    first = false;
  }
  return c;
}

std::string Poses(int n, bool outside = false) {
  std::mt19937_64 rng(42);
  std::string s = "# poses for the CLI test\nz_mm,x_mm,theta_deg,payload_kg,arm_id,note\n";
  for (int i = 0; i < n; ++i) {
    char buf[200];
    const double z = std::uniform_real_distribution<double>(outside ? 0.0 : 50.0, 2150.0)(rng);
    double x = std::uniform_real_distribution<double>(0.0, 1500.0)(rng);
    if (outside && i % 10 == 0) x = 1600.0;  // beyond the stroke in the envelope
    std::snprintf(buf, sizeof buf, "%.6f,%.3f,%.4f,%.1f,%d,row%d\n", z, x,
                  std::uniform_real_distribution<double>(-100.0, 190.0)(rng),
                  std::uniform_real_distribution<double>(0.0, 150.0)(rng), 1 + i % 2, i);
    s += buf;
  }
  return s;
}

TEST_F(Cli, CompensatePrintsWhatTheRuntimeComputes) {
  WriteAll(dir_ + "/poses.csv", Poses(200));
  std::string err;
  ASSERT_EQ(Run("compensate comp.json --in poses.csv --out out.csv", &err), 0) << err;
  EXPECT_EQ(err, "");
  const Csv out = ParseCsv(ReadAll(dir_ + "/out.csv"));
  ASSERT_EQ(out.header, (std::vector<std::string>{"z_mm", "x_mm", "theta_deg", "payload_kg", "arm_id", "note", "dz_mm", "z_cmd_mm"}));
  ASSERT_EQ(out.rows.size(), 200u);
  Compensator c;
  ASSERT_EQ(c.LoadPath(comp_, CompensatorOptions{}, nullptr), LoadStatus::kOk);
  const CompFile f = testing::GeneralComp();
  for (std::size_t r = 0; r < out.rows.size(); ++r) {
    const auto& row = out.rows[r];
    const double z = std::stod(row[0]), x = std::stod(row[1]), th = std::stod(row[2]);
    const double ch[2] = {std::stod(row[3]), std::stod(row[4])};
    EXPECT_EQ(row[5], "row" + std::to_string(r));  // passed through verbatim
    c.Reset();
    const InverseResult inv = c.Inverse(z, x, th, ch);
    EXPECT_EQ(std::stod(row[7]), inv.z_cmd_mm);  // shortest round-trip text: exact
    // dz_mm is the fitter's model at the row's z; the default, exact command
    // satisfies z' - dz(z') = z.
    const double in[6] = {z, x, th, ch[0], 0.0, ch[1]};  // fitter's slots: payload, station, arm
    EXPECT_NEAR(std::stod(row[6]), f.model.EvaluateCompensable(in), 1e-9);
    const double at_cmd[6] = {inv.z_cmd_mm, x, th, ch[0], 0.0, ch[1]};
    EXPECT_NEAR(inv.z_cmd_mm - f.model.EvaluateCompensable(at_cmd), z, 1e-9);
  }
  // stdin/stdout give the same bytes.
  ASSERT_EQ(Run("compensate comp.json < poses.csv > out2.csv"), 0);
  EXPECT_EQ(ReadAll(dir_ + "/out2.csv"), ReadAll(dir_ + "/out.csv"));
}

TEST_F(Cli, ForwardRecoversZ) {
  WriteAll(dir_ + "/poses.csv", Poses(100, true));
  std::string err;
  ASSERT_EQ(Run("compensate comp.json --in poses.csv --out out.csv", &err), 0) << err;
  EXPECT_NE(err.find("rows outside the compensation envelope; dz evaluated at the nearest envelope point (first: poses.csv:"),
            std::string::npos)
      << err;
  const Csv out = ParseCsv(ReadAll(dir_ + "/out.csv"));
  std::string fwd = "z_cmd_mm,x_mm,theta_deg,payload_kg,arm_id\n";
  for (const auto& row : out.rows) fwd += row[7] + "," + row[1] + "," + row[2] + "," + row[3] + "," + row[4] + "\n";
  WriteAll(dir_ + "/fwd.csv", fwd);
  ASSERT_EQ(Run("compensate comp.json --forward --in fwd.csv --out back.csv", &err), 0) << err;
  const Csv back = ParseCsv(ReadAll(dir_ + "/back.csv"));
  ASSERT_EQ(back.header.back(), "dz_mm");
  ASSERT_EQ(back.Col("z_mm"), 5);
  ASSERT_EQ(back.rows.size(), out.rows.size());
  for (std::size_t r = 0; r < back.rows.size(); ++r)
    EXPECT_NEAR(std::stod(back.rows[r][5]), std::stod(out.rows[r][0]), 1e-9) << "row " << r;
  // --refuse turns out-of-envelope rows into an error.
  EXPECT_EQ(Run("compensate comp.json --refuse --in poses.csv --out refused.csv", &err), 2);
  EXPECT_NE(err.find("pose outside the compensation envelope (--refuse)"), std::string::npos) << err;
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/refused.csv"));
}

// A lagged channel the poses lack is its sensor column at steady state: the
// same dz as a file whose channel is the sensor itself, and a note says so.
TEST_F(Cli, LaggedChannelOfAStaticPoseIsItsSensor) {
  std::ofstream(dir_ + "/lag.json", std::ios::binary) << SerializeCompFile(testing::GeneralComp(7, "payload_kg:lag600s"));
  WriteAll(dir_ + "/poses.csv", Poses(50));
  std::string err;
  ASSERT_EQ(Run("compensate comp.json --in poses.csv --out plain.csv", &err), 0) << err;
  ASSERT_EQ(Run("compensate lag.json --in poses.csv --out lag.csv", &err), 0) << err;
  EXPECT_NE(err.find("payload_kg:lag600s is not in poses.csv; each pose is taken at steady state"), std::string::npos)
      << err;
  EXPECT_EQ(ReadAll(dir_ + "/lag.csv"), ReadAll(dir_ + "/plain.csv"));
  // Without the sensor column either, the lagged channel is a missing input.
  WriteAll(dir_ + "/bare.csv", "z_mm,x_mm,theta_deg,arm_id\n1000,800,10,1\n");
  EXPECT_EQ(Run("compensate lag.json --in bare.csv --out bare_out.csv", &err), 2);
  EXPECT_NE(err.find("payload_kg:lag600s"), std::string::npos) << err;
}

// --lag-filter: the rows are a time series and each lagged channel is
// filtered from its sensor over t_s. Truth: the closed-form step response of
// the lag, fed to the runtime as caller-computed values (LagFilter::kCaller,
// dz at z as the printed dz_mm is).
TEST_F(Cli, LagFilterRunsTheFiltersOverTheRows) {
  std::ofstream(dir_ + "/lag.json", std::ios::binary) << SerializeCompFile(testing::TempLagComp());
  std::string in = "t_s,z_mm,x_mm,theta_deg,temp_C,arm_id\n0,1000,1200,10,20,1\n";  // steady at 20 degC
  for (int k = 1; k <= 40; ++k) in += std::to_string(60 * k) + ",1000,1200,10,30,1\n";  // a step to 30 degC
  WriteAll(dir_ + "/series.csv", in);
  std::string err;
  ASSERT_EQ(Run("compensate lag.json --lag-filter --in series.csv --out f.csv", &err), 0) << err;
  ASSERT_EQ(Run("compensate lag.json --in series.csv --out s.csv", &err), 0) << err;  // static poses
  const Csv f = ParseCsv(ReadAll(dir_ + "/f.csv")), st = ParseCsv(ReadAll(dir_ + "/s.csv"));
  ASSERT_EQ(f.rows.size(), 41u);
  const int jf = f.Col("dz_mm"), js = st.Col("dz_mm");
  ASSERT_GE(jf, 0);
  CompensatorOptions o;
  o.eq9 = true;  // dz at the row's z
  Compensator ref;
  LoadError e;
  ASSERT_EQ(ref.Load(testing::TempLagComp(), o, &e), LoadStatus::kOk) << e.Format();
  auto closed = [](double t_s, double tau_s) { return 30.0 - 10.0 * std::exp(-t_s / tau_s); };
  for (std::size_t k = 0; k < f.rows.size(); ++k) {
    const double t = 60.0 * static_cast<double>(k);
    const double ch[3] = {closed(t, 600.0), 1.0, closed(t, 1200.0)};  // temp_C:lag600s, arm_id, temp_C:lag1200s
    ref.Reset();
    const InverseResult r = ref.Inverse(1000.0, 1200.0, 10.0, ch);
    ASSERT_GE(static_cast<int>(r.status), 0);
    EXPECT_NEAR(std::stod(f.rows[k][static_cast<std::size_t>(jf)]), r.dz_mm, 1e-9) << "row " << k;
  }
  // The static reading takes 30 degC at once: after the step it differs.
  EXPECT_GT(std::abs(std::stod(f.rows[1][static_cast<std::size_t>(jf)]) - std::stod(st.rows[1][static_cast<std::size_t>(js)])),
            1e-3);

  // Rows out of time order and a log without t_s: exit 2, named.
  WriteAll(dir_ + "/back.csv", "t_s,z_mm,x_mm,theta_deg,temp_C,arm_id\n0,1000,1200,10,20,1\n60,1000,1200,10,20,1\n"
                               "30,1000,1200,10,20,1\n");
  EXPECT_EQ(Run("compensate lag.json --lag-filter --in back.csv --out b.csv", &err), 2);
  EXPECT_NE(err.find("back.csv:4:1"), std::string::npos) << err;
  EXPECT_NE(err.find("goes back in time"), std::string::npos) << err;
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/b.csv"));
  WriteAll(dir_ + "/notime.csv", "z_mm,x_mm,theta_deg,temp_C,arm_id\n1000,1200,10,20,1\n");
  EXPECT_EQ(Run("compensate lag.json --lag-filter --in notime.csv --out n.csv", &err), 2);
  EXPECT_NE(err.find("t_s"), std::string::npos) << err;
}

// The default (and --exact): the printed command satisfies z' - dz(z') = z
// with dz from an --eq9 run at z' (Eq. 9 evaluates dz at the given z: an
// independent evaluation of the same file), and --forward returns z.
TEST_F(Cli, ExactInvertsTheMotorSag) {
  WriteAll(dir_ + "/poses.csv", Poses(100));
  std::string err;
  ASSERT_EQ(Run("compensate comp.json --exact --in poses.csv --out exact.csv", &err), 0) << err;
  const Csv ex = ParseCsv(ReadAll(dir_ + "/exact.csv"));
  ASSERT_EQ(ex.rows.size(), 100u);
  std::string at_cmd = "z_mm,x_mm,theta_deg,payload_kg,arm_id\n", fwd = "z_cmd_mm,x_mm,theta_deg,payload_kg,arm_id\n";
  for (const auto& row : ex.rows) {
    at_cmd += row[7] + "," + row[1] + "," + row[2] + "," + row[3] + "," + row[4] + "\n";
    fwd += row[7] + "," + row[1] + "," + row[2] + "," + row[3] + "," + row[4] + "\n";
  }
  WriteAll(dir_ + "/at_cmd.csv", at_cmd);
  WriteAll(dir_ + "/fwd.csv", fwd);
  ASSERT_EQ(Run("compensate comp.json --eq9 --in at_cmd.csv --out plain.csv", &err), 0) << err;
  ASSERT_EQ(Run("compensate comp.json --forward --in fwd.csv --out back.csv", &err), 0) << err;
  ASSERT_EQ(Run("compensate comp.json --in poses.csv --out default.csv", &err), 0) << err;
  EXPECT_EQ(ReadAll(dir_ + "/default.csv"), ReadAll(dir_ + "/exact.csv"));
  EXPECT_EQ(Run("compensate comp.json --exact --eq9 --in poses.csv", &err), 2);
  const Csv plain = ParseCsv(ReadAll(dir_ + "/plain.csv")), back = ParseCsv(ReadAll(dir_ + "/back.csv"));
  ASSERT_EQ(plain.rows.size(), 100u);
  ASSERT_EQ(back.rows.size(), 100u);
  const int dz_col = plain.Col("dz_mm");
  ASSERT_EQ(dz_col, 5);
  for (std::size_t r = 0; r < ex.rows.size(); ++r) {
    const double z = std::stod(ex.rows[r][0]), z_cmd = std::stod(ex.rows[r][7]);
    const double dz_at_cmd = std::stod(plain.rows[r][static_cast<std::size_t>(dz_col)]);  // dz(z') by Eq. 9 at z'
    EXPECT_NEAR(z_cmd - dz_at_cmd, z, 1e-9) << "row " << r;
    EXPECT_NEAR(std::stod(back.rows[r][5]), z, 1e-9) << "row " << r;
  }
}

TEST_F(Cli, BadInputExits2NamingTheLocation) {
  std::string err;
  // A channel the model needs is missing: named; existing output untouched.
  WriteAll(dir_ + "/out.csv", "keep me\n");
  WriteAll(dir_ + "/nopayload.csv", "z_mm,x_mm,theta_deg,arm_id\n1000,700,10,1\n");
  EXPECT_EQ(Run("compensate comp.json --in nopayload.csv --out out.csv", &err), 2);
  EXPECT_EQ(err, "deflect: error: nopayload.csv:1: missing column \"payload_kg\" (needed by the compensation model comp.json)\n");
  EXPECT_EQ(ReadAll(dir_ + "/out.csv"), "keep me\n");
  // A bad number: file:line:column.
  WriteAll(dir_ + "/bad.csv", "z_mm,x_mm,theta_deg,payload_kg,arm_id\n1000,700,10,5,1\n\n1000,7o0,10,5,1\n");
  EXPECT_EQ(Run("compensate comp.json --in bad.csv --out out.csv", &err), 2);
  EXPECT_EQ(err, "deflect: error: bad.csv:4:6: column \"x_mm\": \"7o0\" is not a finite number\n");
  WriteAll(dir_ + "/nan.csv", "z_mm,x_mm,theta_deg,payload_kg,arm_id\nnan,700,10,5,1\n");
  EXPECT_EQ(Run("compensate comp.json --in nan.csv", &err), 2);
  EXPECT_EQ(err, "deflect: error: nan.csv:2:1: column \"z_mm\": \"nan\" is not a finite number\n");
  WriteAll(dir_ + "/short.csv", "z_mm,x_mm,theta_deg,payload_kg,arm_id\n1000,700,10,5\n");
  EXPECT_EQ(Run("compensate comp.json --in short.csv", &err), 2);
  EXPECT_EQ(err, "deflect: error: short.csv:2:14: row has 4 cells, the header has 5\n");
  EXPECT_EQ(ReadAll(dir_ + "/out.csv"), "keep me\n");
  // A corrupted compensation file: its location.
  std::string text = ReadAll(comp_);
  text[text.find("\"x_max_mm\": ") + 12] = '9';
  WriteAll(dir_ + "/bad.json", text);
  EXPECT_EQ(Run("compensate bad.json --in nopayload.csv", &err), 2);
  EXPECT_EQ(err.rfind("deflect: error: bad.json:", 0), 0u) << err;
  EXPECT_NE(err.find(": checksum mismatch: the file says "), std::string::npos) << err;
  EXPECT_EQ(Run("export bad.json --format legacy-csv", &err), 2);
  EXPECT_NE(err.find("checksum mismatch"), std::string::npos) << err;
  // Missing file.
  EXPECT_EQ(Run("compensate nosuch.json --in nopayload.csv", &err), 2);
  EXPECT_EQ(err, "deflect: error: nosuch.json: cannot open file\n");
}

// The C header's own evaluation, compiled as C, against the runtime on the
// paper's model (whose table is exact): dz, the default exact command and
// Eq. 9's, to 1e-9 mm over random poses.
TEST_F(Cli, CHeaderCommandsWhatTheRuntimeCommands) {
  const CompFile f = testing::PaperComp();
  std::ofstream(dir_ + "/paper.json", std::ios::binary) << SerializeCompFile(f);
  ASSERT_EQ(Run("export paper.json --format c-header --out paper.h"), 0);
  const std::string h = ReadAll(dir_ + "/paper.h");
  EXPECT_NE(h.find("The a1 printed in the paper"), std::string::npos);
  EXPECT_NE(h.find("exact (recommended): "), std::string::npos);
  WriteAll(dir_ + "/eval.c",
           "#include <stdio.h>\n#include \"paper.h\"\nint main(void) { double z, x, t;\n"
           "  while (scanf(\"%lf %lf %lf\", &z, &x, &t) == 3)\n"
           "    printf(\"%.17g %.17g %.17g\\n\", deflect_dz_mm(z, x, t), deflect_z_cmd_mm(z, x, t), "
           "deflect_z_cmd_eq9_mm(z, x, t));\n  return 0; }\n");
  std::mt19937_64 rng(20261222);
  std::string poses;
  std::vector<std::array<double, 3>> p;
  for (int i = 0; i < 300; ++i) {
    // Inside the fixture's envelope, z' kept below the top (z <= 2100, dz < 25 mm).
    p.push_back({std::uniform_real_distribution<double>(60.0, 2100.0)(rng),
                 std::uniform_real_distribution<double>(0.0, 1500.0)(rng),
                 std::uniform_real_distribution<double>(-720.0, 720.0)(rng)});
    char b[96];
    std::snprintf(b, sizeof b, "%.17g %.17g %.17g\n", p.back()[0], p.back()[1], p.back()[2]);
    poses += b;
  }
  WriteAll(dir_ + "/poses.txt", poses);
  ASSERT_EQ(std::system(("cd '" + dir_ + "' && cc -std=c99 -Wall -Wextra -Werror -O2 -o eval eval.c -lm && ./eval < poses.txt > eval.txt").c_str()), 0);
  std::istringstream in(ReadAll(dir_ + "/eval.txt"));
  Compensator exact, eq9;
  CompensatorOptions o;
  ASSERT_EQ(exact.Load(f, o, nullptr), LoadStatus::kOk);
  o.eq9 = true;
  ASSERT_EQ(eq9.Load(f, o, nullptr), LoadStatus::kOk);
  double worst = 0.0;
  int n = 0;
  for (const auto& q : p) {
    double dz = 0, zc = 0, zc9 = 0;
    ASSERT_TRUE(in >> dz >> zc >> zc9);
    const InverseResult e = exact.Inverse(q[0], q[1], q[2], nullptr), e9 = eq9.Inverse(q[0], q[1], q[2], nullptr);
    ASSERT_EQ(e.status, Status::kOk);
    ASSERT_EQ(e9.status, Status::kOk);
    EXPECT_NEAR(dz, e9.dz_mm, 1e-9);
    EXPECT_NEAR(zc, e.z_cmd_mm, 1e-9);
    EXPECT_NEAR(zc9, e9.z_cmd_mm, 1e-9);
    worst = std::max({worst, std::abs(zc - e.z_cmd_mm), std::abs(zc9 - e9.z_cmd_mm), std::abs(dz - e9.dz_mm)});
    ++n;
  }
  EXPECT_EQ(n, 300);
  std::printf("C header vs runtime over %d poses: max difference %.3g mm\n", n, worst);
}

TEST_F(Cli, ExportLegacyTable) {
  CompFile f;
  ASSERT_EQ(LoadCompFilePath(comp_, &f, nullptr), LoadStatus::kOk);
  ASSERT_EQ(Run("export comp.json --format legacy-csv --out legacy.csv"), 0);
  EXPECT_EQ(ReadAll(dir_ + "/legacy.csv"), LegacyCsv(f));
  ASSERT_EQ(Run("export comp.json --format c-header > legacy.h"), 0);
  EXPECT_EQ(ReadAll(dir_ + "/legacy.h"), LegacyCHeader(f));
  // The header is valid C: compile it and print one delta back.
  WriteAll(dir_ + "/use.c",
           "#include <stdio.h>\n#include \"legacy.h\"\nint main(void) { printf(\"%.17g %.17g\\n\", deflect_delta_mm[2][3], "
           "DEFLECT_X_MAX_MM); return 0; }\n");
  ASSERT_EQ(std::system(("cd '" + dir_ + "' && cc -std=c99 -Wall -Werror -o use use.c -lm && ./use > use.txt").c_str()), 0);
  double d = 0.0, xm = 0.0;
  ASSERT_EQ(std::sscanf(ReadAll(dir_ + "/use.txt").c_str(), "%lf %lf", &d, &xm), 2);
  EXPECT_EQ(d, f.legacy.delta_mm[2][3]);
  EXPECT_EQ(xm, 1500.0);
  std::string err;
  EXPECT_EQ(Run("export comp.json --format xml", &err), 2);
}

// The header's own evaluation (corrected a1) and exact inverse equal the
// library's paper model built from the same table, at poses all round theta.
TEST_F(Cli, ExportedHeaderEvaluatesCorrectedSag) {
  CompFile f;
  ASSERT_EQ(LoadCompFilePath(comp_, &f, nullptr), LoadStatus::kOk);
  ASSERT_EQ(Run("export comp.json --format c-header --out legacy.h"), 0);
  const std::string h = ReadAll(dir_ + "/legacy.h");
  EXPECT_NE(h.find("a1 = 4(8 d1 - 9 d2 + 8 d3 - 7 d4) / (9 pi^6)"), std::string::npos);
  EXPECT_NE(h.find("The a1 printed in the paper"), std::string::npos);
  const double poses[][3] = {{0, 1500, -90}, {700, 1200, 0}, {1400, 900, 45}, {300, 1500, 135}, {1000, 600, 180},
                             {200, 1400, -135}, {1200, 1500, 270}, {600, 1000, -200}};
  std::string prog = "#include <stdio.h>\n#include \"legacy.h\"\nint main(void) {\n";
  for (const auto& p : poses)
    prog += "  printf(\"%.17g %.17g\\n\", deflect_dz_mm(" + std::to_string(p[0]) + ", " + std::to_string(p[1]) + ", " +
            std::to_string(p[2]) + "), deflect_z_cmd_mm(" + std::to_string(p[0]) + ", " + std::to_string(p[1]) +
            ", " + std::to_string(p[2]) + "));\n";
  prog += "  return 0;\n}\n";
  WriteAll(dir_ + "/sag.c", prog);
  ASSERT_EQ(std::system(("cd '" + dir_ + "' && cc -std=c99 -Wall -Wextra -Werror -o sag sag.c -lm && ./sag > sag.txt").c_str()),
            0);
  const model::Model paper = model::PaperModel(f.x_max_mm, f.z_max_mm, f.legacy.delta_mm);
  std::istringstream out(ReadAll(dir_ + "/sag.txt"));
  for (const auto& p : poses) {
    double sag = 0.0, zcmd = 0.0;
    ASSERT_TRUE(out >> sag >> zcmd);
    const double in[3] = {p[0], p[1], p[2]};
    EXPECT_NEAR(sag, paper.Evaluate(in), 1e-9) << p[0] << " " << p[1] << " " << p[2];
    const model::ForwardResult r = paper.SolveMotorZ(in);
    ASSERT_EQ(r.status, model::ForwardStatus::kOk);
    EXPECT_NEAR(zcmd, r.z_r_mm, 1e-9);
    const double at[3] = {zcmd, p[1], p[2]};
    EXPECT_NEAR(zcmd - paper.Evaluate(at), p[0], 1e-9);  // the fork lands at z_r
  }
}

}  // namespace
}  // namespace libfit::runtime
