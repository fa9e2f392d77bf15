#include "libfit/runtime/legacy.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "comp_file_internal.hpp"
#include "envelope_grid.hpp"

namespace libfit::runtime {
namespace {

constexpr int kN = 12;
using Mat = std::array<std::array<double, kN>, kN>;

// Cyclic Jacobi eigen-decomposition of a symmetric matrix: a = V diag(w) V^T.
void SymmetricEigen(Mat a, std::array<double, kN>* w, Mat* v) {
  for (int i = 0; i < kN; ++i)
    for (int j = 0; j < kN; ++j) (*v)[i][j] = i == j ? 1.0 : 0.0;
  for (int sweep = 0; sweep < 100; ++sweep) {
    double off = 0.0, diag = 0.0;
    for (int i = 0; i < kN; ++i) {
      diag += a[i][i] * a[i][i];
      for (int j = i + 1; j < kN; ++j) off += a[i][j] * a[i][j];
    }
    if (off <= 1e-30 * diag || off == 0.0) break;
    for (int p = 0; p < kN; ++p) {
      for (int q = p + 1; q < kN; ++q) {
        if (a[p][q] == 0.0) continue;
        const double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < kN; ++k) {  // columns p, q
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < kN; ++k) {  // rows p, q
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
        for (int k = 0; k < kN; ++k) {
          const double vkp = (*v)[k][p], vkq = (*v)[k][q];
          (*v)[k][p] = c * vkp - s * vkq;
          (*v)[k][q] = s * vkp + c * vkq;
        }
      }
    }
  }
  for (int i = 0; i < kN; ++i) (*w)[i] = a[i][i];
}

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

namespace {
// The projection grid over the envelope (fewer channel levels when large).
std::vector<internal::GridAxis> LegacyGrid(const model::Model& m, const std::vector<ChannelRange>& envelope) {
  internal::GridSizes sizes;
  sizes.z = kLegacyGridZ;
  sizes.x = kLegacyGridX;
  sizes.theta_full = kLegacyGridThetaFull;
  sizes.channel = kLegacyGridChannel;
  std::vector<internal::GridAxis> axes;
  std::string err;
  for (;;) {
    if (!internal::BuildGrid(m, envelope, sizes, &axes, &err)) throw std::invalid_argument(err);
    if (internal::GridPoints(axes) <= kLegacyMaxGridPoints || sizes.channel <= 2) break;
    --sizes.channel;
  }
  return axes;
}
}  // namespace

LegacyTable ProjectToPaper(const model::Model& m, const std::vector<ChannelRange>& envelope, double x_max_mm,
                           double z_max_mm) {
  const model::Model paper = model::PaperModel(x_max_mm, z_max_mm, model::Deltas{});
  if (paper.num_coefficients() != kN) throw std::logic_error("PaperModel does not have 12 coefficients");
  const std::vector<internal::GridAxis> axes = LegacyGrid(m, envelope);
  // The paper model sees only z, x, theta (slots 0..2 of both models).
  Mat ata{};
  std::array<double, kN> atb{};
  std::array<double, kN> row{};
  long n = 0;
  internal::ForEachGridPoint(axes, [&](const double* in) {
    const double y = m.Evaluate(in);
    paper.DesignRow(in, row.data());
    for (int i = 0; i < kN; ++i) {
      atb[i] += row[i] * y;
      for (int j = i; j < kN; ++j) ata[i][j] += row[i] * row[j];
    }
    ++n;
  });
  for (int i = 0; i < kN; ++i)
    for (int j = 0; j < i; ++j) ata[i][j] = ata[j][i];
  std::array<double, kN> w{};
  Mat v{};
  SymmetricEigen(ata, &w, &v);
  double wmax = 0.0;
  for (double e : w) wmax = std::max(wmax, std::abs(e));
  std::array<double, kN> c{};
  for (int k = 0; k < kN; ++k) {
    if (!(w[k] > 1e-12 * wmax)) continue;  // direction the envelope does not determine: minimum norm
    double proj = 0.0;
    for (int i = 0; i < kN; ++i) proj += v[i][k] * atb[i];
    for (int i = 0; i < kN; ++i) c[i] += v[i][k] * proj / w[k];
  }
  LegacyTable t;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) t.delta_mm[i][j] = c[4 * i + j];
  double ss = 0.0, mx = 0.0;
  internal::ForEachGridPoint(axes, [&](const double* in) {
    paper.DesignRow(in, row.data());
    double yp = 0.0;
    for (int i = 0; i < kN; ++i) yp += row[i] * c[i];
    const double r = m.Evaluate(in) - yp;
    ss += r * r;
    mx = std::max(mx, std::abs(r));
  });
  t.projection_rms_mm = n > 0 ? std::sqrt(ss / n) : 0.0;
  t.projection_max_abs_mm = mx;
  t.grid_points = n;
  return t;
}

std::string LegacyCsv(const CompFile& f) {
  std::string s = Comments(f, "# ");
  s += "i,j,z_mm,theta_deg,delta_mm\n";
  const double zn[3] = {0.0, f.z_max_mm / 2.0, f.z_max_mm};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j)
      s += std::to_string(i + 1) + "," + std::to_string(j + 1) + "," + Fmt(zn[i]) + "," +
           Fmt(model::kPaperThetaNodesDeg[static_cast<std::size_t>(j)]) + "," + Fmt(f.legacy.delta_mm[i][j]) + "\n";
  return s;
}

std::string LegacyCHeader(const CompFile& f) {
  std::string s = "/* Generated by deflect export. Do not edit.\n";
  s += Comments(f, " * ");
  s += " * deflect_delta_mm[i][j]: sag in mm at z = z_i (0, z_max/2, z_max), x = x_max,\n";
  s += " * theta = theta_j (-90, 0, 90, 180 deg), i.e. delta_(i+1)(j+1) of paper Eq. 5-8.\n */\n";
  s += "#ifndef DEFLECT_LEGACY_TABLE_H\n#define DEFLECT_LEGACY_TABLE_H\n\n";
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
  // The evaluation itself, so that no controller re-derives the sextic from
  // the paper's print (its a1 is wrong: docs/model.md).
  s +=
      "/* deflect_sag_mm: the sag of paper Eq. 5-8 with the table above, in mm,\n"
      " * positive = fork low, at the motor z (z_mm as commanded, x_mm from 0 =\n"
      " * fully retracted, theta_deg counter-clockwise about +Z from +X).\n"
      " * f_i(theta) = a1 t^6 + a2 t^5 + ... + a7, t = theta in rad in [-pi, pi),\n"
      " * d1..d4 = deflect_delta_mm[i][0..3] (theta = -90, 0, 90, 180 deg):\n"
      " *   a1 = 4(8 d1 - 9 d2 + 8 d3 - 7 d4) / (9 pi^6)\n"
      " *   a2 = 16(d3 - d1) / (9 pi^5)      a3 = (47 d4 - 64 d3 + 81 d2 - 64 d1) / (9 pi^4)\n"
      " *   a4 = 32(d1 - d3) / (9 pi^3)      a5 = 2(-5 d4 + 16 d3 - 27 d2 + 16 d1) / (9 pi^2)\n"
      " *   a6 = 16(d3 - d1) / (9 pi)        a7 = d2\n"
      " * WARNING: the paper prints a1 wrongly (Eq. 6: 4(-7 d1 + 8 d2 - 9 d3 + 8 d4) /\n"
      " * (9 pi^5); Eq. 17: the same over 9 pi^6). A controller built to the printed\n"
      " * a1 computes the wrong sag: use these functions or the a1 above.\n"
      " * No envelope clamp here: keep the pose inside the calibrated envelope.\n"
      " * Needs <math.h> (link with -lm). */\n"
      "#include <math.h>\n\n"
      "static inline double deflect_sextic_mm(const double d[4], double theta_deg) {\n"
      "    const double pi = 3.14159265358979323846;\n"
      "    double t = fmod(theta_deg + 180.0, 360.0);\n"
      "    if (t < 0.0) t += 360.0;\n"
      "    t = (t - 180.0) * (pi / 180.0);\n"
      "    {\n"
      "        const double p2 = pi * pi, p3 = p2 * pi, p4 = p3 * pi, p5 = p4 * pi, p6 = p5 * pi;\n"
      "        const double a1 = 4.0 * (8.0 * d[0] - 9.0 * d[1] + 8.0 * d[2] - 7.0 * d[3]) / (9.0 * p6);\n"
      "        const double a2 = 16.0 * (d[2] - d[0]) / (9.0 * p5);\n"
      "        const double a3 = (47.0 * d[3] - 64.0 * d[2] + 81.0 * d[1] - 64.0 * d[0]) / (9.0 * p4);\n"
      "        const double a4 = 32.0 * (d[0] - d[2]) / (9.0 * p3);\n"
      "        const double a5 = 2.0 * (-5.0 * d[3] + 16.0 * d[2] - 27.0 * d[1] + 16.0 * d[0]) / (9.0 * p2);\n"
      "        const double a6 = 16.0 * (d[2] - d[0]) / (9.0 * pi);\n"
      "        const double a7 = d[1];\n"
      "        return (((((a1 * t + a2) * t + a3) * t + a4) * t + a5) * t + a6) * t + a7;\n"
      "    }\n"
      "}\n\n"
      "/* p, q, r of Eq. 8 times (x / x_max)^2: sag = A z^2 + B z + C. */\n"
      "static inline void deflect_sag_poly(double x_mm, double theta_deg, double* A, double* B, double* C) {\n"
      "    const double zm = DEFLECT_Z_MAX_MM, k = (x_mm / DEFLECT_X_MAX_MM) * (x_mm / DEFLECT_X_MAX_MM);\n"
      "    const double f1 = deflect_sextic_mm(deflect_delta_mm[0], theta_deg);\n"
      "    const double f2 = deflect_sextic_mm(deflect_delta_mm[1], theta_deg);\n"
      "    const double f3 = deflect_sextic_mm(deflect_delta_mm[2], theta_deg);\n"
      "    *A = k * (2.0 * f1 - 4.0 * f2 + 2.0 * f3) / (zm * zm);\n"
      "    *B = k * (-3.0 * f1 + 4.0 * f2 - f3) / zm;\n"
      "    *C = k * f1;\n"
      "}\n\n"
      "static inline double deflect_sag_mm(double z_mm, double x_mm, double theta_deg) {\n"
      "    double A, B, C;\n"
      "    deflect_sag_poly(x_mm, theta_deg, &A, &B, &C);\n"
      "    return (A * z_mm + B) * z_mm + C;\n"
      "}\n\n"
      "/* deflect_command_z_mm: the motor command z' for the wanted fork height z_r,\n"
      " * exact (the default of deflect compensate and the runtime): z' - sag(z') = z_r,\n"
      " * the stable root of a quadratic. The paper's Eq. 9 is z_r + deflect_sag_mm(z_r, ...),\n"
      " * off by about sag * d(sag)/dz (the fit report's final.eq9_second_order). */\n"
      "static inline double deflect_command_z_mm(double z_r_mm, double x_mm, double theta_deg) {\n"
      "    double A, B, C, a, b, c;\n"
      "    deflect_sag_poly(x_mm, theta_deg, &A, &B, &C);\n"
      "    a = -A;\n"
      "    b = 1.0 - B;\n"
      "    c = -(C + z_r_mm);\n"
      "    return -2.0 * c / (b + sqrt(b * b - 4.0 * a * c));\n"
      "}\n\n";
  s += "#endif /* DEFLECT_LEGACY_TABLE_H */\n";
  return s;
}

bool internal::LegacyAgrees(const model::Model& m, const std::vector<ChannelRange>& envelope, double x_max_mm,
                            double z_max_mm, const LegacyTable& stored, std::string* why) {
  const LegacyTable fresh = ProjectToPaper(m, envelope, x_max_mm, z_max_mm);
  // Compare what the two tables predict over the grid, not the deltas: a
  // direction the envelope leaves undetermined may differ between builds.
  const model::Model paper = model::PaperModel(x_max_mm, z_max_mm, model::Deltas{});
  std::array<double, kN> d{}, row{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) d[4 * i + j] = stored.delta_mm[i][j] - fresh.delta_mm[i][j];
  double worst = 0.0, scale = 0.0;
  std::array<double, model::kMaxVariables> worst_at{};
  internal::ForEachGridPoint(LegacyGrid(m, envelope), [&](const double* in) {
    paper.DesignRow(in, row.data());
    double diff = 0.0;
    for (int i = 0; i < kN; ++i) diff += row[i] * d[i];
    scale = std::max(scale, std::abs(m.Evaluate(in)));
    if (std::abs(diff) > worst) {
      worst = std::abs(diff);
      for (int k = 0; k < m.num_variables() && k < model::kMaxVariables; ++k) worst_at[static_cast<std::size_t>(k)] = in[k];
    }
  });
  const double tol = 1e-6 + 1e-6 * scale;  // mm; far above the rounding of another build
  auto num = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.6g", v);
    return std::string(b);
  };
  if (worst > tol) {
    *why = "\"legacy.delta_mm\" contradicts the model's coefficients: the paper table differs from the "
           "model's projection by " + num(worst) + " mm at z_mm=" + num(worst_at[0]) + ", x_mm=" + num(worst_at[1]) +
           ", theta_deg=" + num(worst_at[2]) + " (edited file?); re-export it with deflect";
    return false;
  }
  auto close = [&](double a, double b) { return std::abs(a - b) <= tol + 1e-6 * std::abs(b); };
  if (!close(stored.projection_rms_mm, fresh.projection_rms_mm) ||
      !close(stored.projection_max_abs_mm, fresh.projection_max_abs_mm) || stored.grid_points != fresh.grid_points) {
    *why = "\"legacy\" projection figures contradict the model: rms " + num(stored.projection_rms_mm) + " / max " +
           num(stored.projection_max_abs_mm) + " mm / " + std::to_string(stored.grid_points) +
           " points stated, the model gives " + num(fresh.projection_rms_mm) + " / " + num(fresh.projection_max_abs_mm) +
           " mm / " + std::to_string(fresh.grid_points) + "; re-export it with deflect";
    return false;
  }
  return true;
}

}  // namespace libfit::runtime
