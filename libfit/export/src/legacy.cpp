#include "libfit/export/legacy.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "libfit/model/paper.hpp"
#include "libfit/runtime/envelope_grid.hpp"

namespace libfit::exporter {

using runtime::CompFile;
using runtime::LegacyTable;

namespace {

constexpr int kN = 12;

std::string Fmt(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string Comments(const CompFile& f, const char* prefix) {
  std::string s;
  s += std::string(prefix) + "deflect legacy table: paper Eq. 5-8 (12 delta_ij, mm), projected from the fitted model\n";
  s += std::string(prefix) + "x_max_mm: " + Fmt(f.x_max_mm) + "\n";
  s += std::string(prefix) + "z_max_mm: " + Fmt(f.z_max_mm) + "\n";
  s += std::string(prefix) + "projection_rms_mm: " + Fmt(f.legacy.projection_rms_mm) + "\n";
  s += std::string(prefix) + "projection_max_abs_mm: " + Fmt(f.legacy.projection_max_abs_mm) + "\n";
  s += std::string(prefix) + "projection_grid_points: " + std::to_string(f.legacy.grid_points) + "\n";
  if (!f.provenance.robot_id.empty()) s += std::string(prefix) + "robot_id: " + f.provenance.robot_id + "\n";
  return s;
}

// A C double literal (always with '.' or an exponent).
std::string FmtC(double v) {
  std::string s = Fmt(v);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

}  // namespace

LegacyTable ProjectToPaper(const model::Model& m, const std::vector<runtime::ChannelRange>& envelope, double x_max_mm,
                           double z_max_mm) {
  const model::Model paper = model::PaperModel(x_max_mm, z_max_mm, model::Deltas{});
  if (paper.num_coefficients() != kN) throw std::logic_error("PaperModel does not have 12 coefficients");
  // Normal equations over the grid; the paper model sees only z, x, theta
  // (slots 0..2 of both models).
  Eigen::Matrix<double, kN, kN> ata = Eigen::Matrix<double, kN, kN>::Zero();
  Eigen::Matrix<double, kN, 1> atb = Eigen::Matrix<double, kN, 1>::Zero();
  Eigen::Matrix<double, kN, 1> row;
  runtime::ForEachGridPoint(runtime::LegacyGrid(m, envelope), [&](const double* in) {
    const double y = m.Evaluate(in);
    paper.DesignRow(in, row.data());
    atb += row * y;
    ata.noalias() += row * row.transpose();
  });
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, kN, kN>> eig(ata);
  if (eig.info() != Eigen::Success) throw std::runtime_error("legacy projection: eigen-decomposition failed");
  const auto& w = eig.eigenvalues();
  const auto& v = eig.eigenvectors();
  const double wmax = w.cwiseAbs().maxCoeff();
  Eigen::Matrix<double, kN, 1> c = Eigen::Matrix<double, kN, 1>::Zero();
  for (int k = 0; k < kN; ++k) {
    if (!(w[k] > 1e-12 * wmax)) continue;  // direction the envelope does not determine: minimum norm
    c += v.col(k) * (v.col(k).dot(atb) / w[k]);
  }
  LegacyTable t;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) t.delta_mm[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] = c[4 * i + j];
  // The figures the loader recomputes from the stored table (one evaluation).
  const runtime::LegacyResidual r = runtime::EvaluateLegacyTable(m, envelope, x_max_mm, z_max_mm, t.delta_mm);
  t.projection_rms_mm = r.rms_mm;
  t.projection_max_abs_mm = r.max_abs_mm;
  t.grid_points = r.grid_points;
  return t;
}

namespace {
// What each inverse leaves with the table's own model, over the projection
// grid: Eq. 9 evaluates dz at z_r, the fork sags dz(z'), so it misses by
// dz(z_r) - dz(z_r + dz(z_r)); the exact root leaves rounding only.
struct InverseLanding {
  double exact_max_mm = 0.0, eq9_max_mm = 0.0;
};
InverseLanding Landing(const CompFile& f) {
  const model::Model paper = model::PaperModel(f.x_max_mm, f.z_max_mm, f.legacy.delta_mm);
  InverseLanding r;
  runtime::ForEachGridPoint(runtime::LegacyGrid(paper, f.envelope), [&](const double* in) {
    double v[model::kMaxVariables];
    for (int k = 0; k < paper.num_variables(); ++k) v[k] = in[k];
    const double z_r = v[0];
    const double dz_r = paper.Evaluate(v);
    v[0] = z_r + dz_r;
    r.eq9_max_mm = std::max(r.eq9_max_mm, std::abs(dz_r - paper.Evaluate(v)));
    v[0] = z_r;
    const model::ForwardResult e = paper.SolveMotorZ(v);
    if (e.status == model::ForwardStatus::kOk) {
      v[0] = e.z_r_mm;
      r.exact_max_mm = std::max(r.exact_max_mm, std::abs(e.z_r_mm - paper.Evaluate(v) - z_r));
    }
  });
  return r;
}
}  // namespace

std::string LegacyCsv(const CompFile& f) {
  std::string s = Comments(f, "# ");
  const InverseLanding land = Landing(f);
  char figures[240];
  std::snprintf(figures, sizeof figures,
                "# dz is the sag at the motor z. Recommended command: z' with z' - dz(z') = z_r (the quadratic's "
                "root); paper Eq. 9 z' = z_r + dz(z_r) lands off by up to %.4f mm (exact: %.2g mm)\n",
                land.eq9_max_mm, land.exact_max_mm);
  s += figures;
  s += "i,j,z_mm,theta_deg,delta_mm\n";
  const double zn[3] = {0.0, f.z_max_mm / 2.0, f.z_max_mm};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j)
      s += std::to_string(i + 1) + "," + std::to_string(j + 1) + "," + Fmt(zn[i]) + "," +
           Fmt(model::kPaperThetaNodesDeg[static_cast<std::size_t>(j)]) + "," + Fmt(f.legacy.delta_mm[i][j]) + "\n";
  return s;
}

std::string LegacyCHeader(const CompFile& f) {
  const InverseLanding land = Landing(f);
  char figures[160];
  std::snprintf(figures, sizeof figures, " *   exact (recommended): %.2g mm; Eq. 9: %.4f mm (max over the %ld-point grid).\n",
                land.exact_max_mm, land.eq9_max_mm, f.legacy.grid_points);
  std::string s = "/* Generated by deflect export. Do not edit.\n";
  s += Comments(f, " * ");
  s += " * deflect_delta_mm[i][j]: sag in mm at z = z_i (0, z_max/2, z_max), x = x_max,\n";
  s += " * theta = theta_j (-90, 0, 90, 180 deg), i.e. delta_(i+1)(j+1) of paper Eq. 5-8.\n *\n";
  s += " * deflect_sextic[i][k]: a_1..a_7 of f_i(theta) = sum a_k theta^(7-k), theta in rad\n";
  s += " * wrapped to [-pi, pi), from the CORRECTED closed form. The a1 printed in the paper\n";
  s += " * (Eq. 6 and 17) is wrong: a controller built to the printed formula computes another\n";
  s += " * sag. Use these coefficients or deflect_dz_mm() below, not the printed a1:\n";
  s += " *   a1 = 4(8 d1 - 9 d2 + 8 d3 - 7 d4) / (9 pi^6), d1..d4 = deflect_delta_mm[i][0..3];\n";
  s += " *   printed: 4(-7 d1 + 8 d2 - 9 d3 + 8 d4) / (9 pi^5) (Eq. 6), the same over 9 pi^6 (Eq. 17).\n *\n";
  s += " * dz is the sag at the motor z. Commands for a target z_r, and where the fork lands:\n";
  s += " *   deflect_z_cmd_mm()     z' with z' - dz(z') = z_r (closed-form root; the default of\n";
  s += " *                          deflect compensate and the runtime);\n";
  s += " *   deflect_z_cmd_eq9_mm() the paper's Eq. 9, z' = z_r + dz(z_r).\n";
  s += " * Landing error |z' - dz(z') - z_r| with this table's model:\n";
  s += figures;
  s += " * Outside 0 <= z <= z_max, 0 <= x <= x_max the formulas extrapolate: clamp first.\n */\n";
  s += "#ifndef DEFLECT_LEGACY_TABLE_H\n#define DEFLECT_LEGACY_TABLE_H\n\n#include <math.h>\n\n";
  s += "#define DEFLECT_X_MAX_MM " + FmtC(f.x_max_mm) + "\n";
  s += "#define DEFLECT_Z_MAX_MM " + FmtC(f.z_max_mm) + "\n";
  s += "#define DEFLECT_PROJECTION_RMS_MM " + FmtC(f.legacy.projection_rms_mm) + "\n";
  s += "#define DEFLECT_PROJECTION_MAX_ABS_MM " + FmtC(f.legacy.projection_max_abs_mm) + "\n\n";
  s += "static const double deflect_theta_nodes_deg[4] = {-90.0, 0.0, 90.0, 180.0};\n\n";
  s += "static const double deflect_delta_mm[3][4] = {\n";
  for (int i = 0; i < 3; ++i) {
    s += "    {";
    for (int j = 0; j < 4; ++j) s += (j ? ", " : "") + FmtC(f.legacy.delta_mm[i][j]);
    s += i < 2 ? "},\n" : "}\n";
  }
  s += "};\n\n";
  s += "static const double deflect_sextic[3][7] = {\n";
  for (int i = 0; i < 3; ++i) {
    const model::SexticCoeffs a = model::PaperSexticCoefficients(f.legacy.delta_mm[static_cast<std::size_t>(i)]);
    s += "    {";
    for (int k = 0; k < 7; ++k) s += (k ? ", " : "") + FmtC(a[static_cast<std::size_t>(k)]);
    s += i < 2 ? "},\n" : "}\n";
  }
  s += "};\n\n";
  s += R"(/* dz(z) = a z^2 + b z + c at (x, theta): Lagrange in z over the nodes 0, z_max/2, z_max (Eq. 5-8). */
static inline void deflect_dz_poly(double x_mm, double theta_deg, double* a, double* b, double* c) {
  const double pi = 3.14159265358979323846;
  double th = theta_deg - 360.0 * floor((theta_deg + 180.0) / 360.0); /* [-180, 180) deg */
  double f[3];
  int i, k;
  th *= pi / 180.0;
  for (i = 0; i < 3; ++i) {
    f[i] = deflect_sextic[i][0];
    for (k = 1; k < 7; ++k) f[i] = f[i] * th + deflect_sextic[i][k];
  }
  {
    const double u = x_mm / DEFLECT_X_MAX_MM, g = u * u, h = DEFLECT_Z_MAX_MM;
    *a = g * (2.0 * f[0] - 4.0 * f[1] + 2.0 * f[2]) / (h * h);
    *b = g * (-3.0 * f[0] + 4.0 * f[1] - f[2]) / h;
    *c = g * f[0];
  }
}

/* Sag in mm (positive = fork low) at motor z_mm, stroke x_mm, theta_deg. */
static inline double deflect_dz_mm(double z_mm, double x_mm, double theta_deg) {
  double a, b, c;
  deflect_dz_poly(x_mm, theta_deg, &a, &b, &c);
  return (a * z_mm + b) * z_mm + c;
}

/* Recommended: z' with z' - dz(z') = z_r, the root -2C / (B + sqrt(B^2 - 4AC)) of
 * A z'^2 + B z' + C = 0 with A = -a, B = 1 - b, C = -(c + z_r); exact also as a -> 0. */
static inline double deflect_z_cmd_mm(double z_r_mm, double x_mm, double theta_deg) {
  double a, b, c;
  deflect_dz_poly(x_mm, theta_deg, &a, &b, &c);
  {
    const double A = -a, B = 1.0 - b, C = -(c + z_r_mm);
    return -2.0 * C / (B + sqrt(B * B - 4.0 * A * C));
  }
}

/* The paper's Eq. 9 (first order; see the landing error above). */
static inline double deflect_z_cmd_eq9_mm(double z_r_mm, double x_mm, double theta_deg) {
  return z_r_mm + deflect_dz_mm(z_r_mm, x_mm, theta_deg);
}

)";
  s += "#endif /* DEFLECT_LEGACY_TABLE_H */\n";
  return s;
}

}  // namespace libfit::exporter
