#include "libfit/runtime/legacy.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "comp_file_internal.hpp"
#include "libfit/model/paper.hpp"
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
  internal::ForEachGridPoint(LegacyGrid(paper, f.envelope), [&](const double* in) {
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
