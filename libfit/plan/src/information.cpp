#include "libfit/plan/information.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "libfit/model/kinematics.hpp"

namespace libfit::plan {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

InformationModel::InformationModel(model::Model m, const sim::Scenario& s, std::vector<PassSpec> passes,
                                   const Noise& noise)
    : model_(std::move(m)),
      stations_(s.stations),
      passes_(std::move(passes)),
      noise_(noise),
      r0_mm_(s.robot.r0_mm),
      e_mm_(s.robot.e_mm),
      rate_hz_(s.program.sample_rate_hz) {
  for (const std::string& v : model_.variables()) {
    int k = -1;
    if (v == "z_mm") k = 0;
    else if (v == "x_mm") k = 1;
    else if (v == "theta_deg") k = 2;
    else if (v == "T_mm") k = 3;
    else if (v == "payload_kg") k = 4;
    else if (v == "arm_id") k = 5;
    else throw std::invalid_argument("plan: model variable '" + v + "' is not a pose or load-case channel");
    slot_kind_.push_back(k);
  }
  for (int st = 0; st < num_stations(); ++st)
    for (const char* n : {"rot_x", "rot_y", "rot_z", "t_x_mm", "t_y_mm", "t_z_mm"})
      names_.push_back("station[" + std::to_string(st) + "]." + n);
  names_.push_back("r0_mm");
  names_.push_back("e_mm");
  for (const auto& b : model_.blocks())
    for (int k = 0; k < b.size; ++k)
      names_.push_back(b.name == "paper" && b.size == 12
                           ? "delta_" + std::to_string(k / 4 + 1) + std::to_string(k % 4 + 1) + "_mm"
                           : b.name + "[" + std::to_string(k) + "]");
}

void InformationModel::Inputs(const Pose& p, double* in) const {
  const PassSpec& q = passes_[static_cast<std::size_t>(p.pass)];
  for (std::size_t k = 0; k < slot_kind_.size(); ++k) {
    switch (slot_kind_[k]) {
      case 0: in[k] = p.z_mm; break;
      case 1: in[k] = p.x_mm; break;
      case 2: in[k] = p.theta_deg; break;
      case 3: in[k] = p.T_mm; break;
      case 4: in[k] = q.payload_kg; break;
      default: in[k] = q.arm_id; break;
    }
  }
}

int InformationModel::Samples(const Pose& p) const {
  return std::max(0, static_cast<int>(std::floor((p.dwell_s - noise_.settle_s) * rate_hz_ + 1e-9)));
}

double InformationModel::SigmaMm(const Pose& p) const {
  const double th = p.theta_deg * kDeg;
  double P[3];
  model::ReflectorPosition(p.T_mm, p.x_mm, std::cos(th), std::sin(th), p.z_mm, r0_mm_, e_mm_, 0.0, P);
  const auto& c = stations_[static_cast<std::size_t>(p.station)].position_mm;
  const double d_m = std::sqrt((P[0] - c[0]) * (P[0] - c[0]) + (P[1] - c[1]) * (P[1] - c[1]) + (P[2] - c[2]) * (P[2] - c[2])) / 1000.0;
  const double pt_mm = (noise_.point_um + noise_.point_um_per_m * d_m) / 1000.0;
  const int n = std::max(1, Samples(p));
  const double dw_mm = noise_.dwell_um / 1000.0;
  return std::sqrt(pt_mm * pt_mm / n + dw_mm * dw_mm);
}

Eigen::VectorXd InformationModel::DzRow(const Pose& p) const {
  std::vector<double> in(static_cast<std::size_t>(model_.num_variables()));
  Inputs(p, in.data());
  Eigen::VectorXd f(num_coefficients());
  model_.DesignRow(in.data(), f.data());
  return f;
}

Eigen::MatrixXd InformationModel::Block(const Pose& p) const {
  const int np = num_parameters(), base = 6 * p.station, off = num_nuisance() - 2, co = num_nuisance();
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3, np);
  const double th = p.theta_deg * kDeg, c = std::cos(th), s = std::sin(th);
  Eigen::Vector3d P;
  model::ReflectorPosition(p.T_mm, p.x_mm, c, s, p.z_mm, r0_mm_, e_mm_, 0.0, P.data());
  double dP[3][model::kReflectorParams];
  model::ReflectorJacobian(p.x_mm, c, s, r0_mm_, e_mm_, dP);
  // w x P: columns e_k x P.
  J.col(base + 0) << 0.0, -P.z(), P.y();
  J.col(base + 1) << P.z(), 0.0, -P.x();
  J.col(base + 2) << -P.y(), P.x(), 0.0;
  J.block<3, 3>(0, base + 3).setIdentity();
  for (int i = 0; i < 3; ++i) J(i, off) = dP[i][model::kReflectorR0], J(i, off + 1) = dP[i][model::kReflectorE];
  J.block(2, co, 1, num_coefficients()) = -DzRow(p).transpose();
  return J / SigmaMm(p);
}

Eigen::MatrixXd InformationModel::Information(const std::vector<Pose>& poses) const {
  const int np = num_parameters();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(np, np);
  for (const Pose& p : poses) {
    const Eigen::MatrixXd J = Block(p);
    M.selfadjointView<Eigen::Lower>().rankUpdate(J.transpose());
  }
  M.triangularView<Eigen::StrictlyUpper>() = M.transpose();
  return M;
}

EnvelopeGrid MakeEnvelope(const GridSpec& g, const InformationModel& im) {
  bool with_T = false, with_pass = false;
  for (const std::string& v : im.model().variables()) {
    with_T = with_T || v == "T_mm";
    with_pass = with_pass || v == "payload_kg" || v == "arm_id";
  }
  EnvelopeGrid e;
  e.axes = {{"z_mm", g.z_mm}, {"x_mm", g.x_mm}, {"theta_deg", g.theta_deg}};
  if (with_T) e.axes.push_back({"T_mm", g.T_mm});
  if (with_pass) {
    std::vector<double> q;
    for (std::size_t i = 0; i < im.passes().size(); ++i) q.push_back(static_cast<double>(i));
    e.axes.push_back({"pass", q});
  }
  std::size_t n = 1;
  for (const auto& a : e.axes) n *= a.second.size();
  std::vector<std::size_t> idx(e.axes.size());
  for (std::size_t k = 0; k < n; ++k) {
    std::size_t r = k;
    for (std::size_t j = e.axes.size(); j-- > 0;) {
      idx[j] = r % e.axes[j].second.size();
      r /= e.axes[j].second.size();
    }
    Pose p;
    p.z_mm = e.axes[0].second[idx[0]];
    p.x_mm = e.axes[1].second[idx[1]];
    p.theta_deg = e.axes[2].second[idx[2]];
    p.T_mm = with_T ? e.axes[3].second[idx[3]] : (g.T_mm.empty() ? 0.0 : g.T_mm.front());
    p.pass = with_pass ? static_cast<int>(e.axes.back().second[idx.back()]) : 0;
    e.points.push_back(p);
  }
  return e;
}

Eigen::MatrixXd EnvelopeMoment(const InformationModel& im, const EnvelopeGrid& env) {
  const int nc = im.num_coefficients();
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(nc, nc);
  for (const Pose& p : env.points) {
    const Eigen::VectorXd f = im.DzRow(p);
    W.selfadjointView<Eigen::Lower>().rankUpdate(f);
  }
  W.triangularView<Eigen::StrictlyUpper>() = W.transpose();
  return env.points.empty() ? W : W / static_cast<double>(env.points.size());
}

Prediction Predict(const InformationModel& im, const std::vector<Pose>& poses, const EnvelopeGrid& env) {
  Prediction out;
  const Eigen::MatrixXd M = im.Information(poses);
  // Parameters of stations without dwells are not part of the fit.
  std::vector<char> seen(static_cast<std::size_t>(im.num_stations()), 0);
  for (const Pose& p : poses) seen[static_cast<std::size_t>(p.station)] = 1;
  std::vector<int> keep;
  for (int k = 0; k < im.num_parameters(); ++k)
    if (k >= 6 * im.num_stations() || seen[static_cast<std::size_t>(k / 6)]) keep.push_back(k);
  const int n = static_cast<int>(keep.size()), nc = im.num_coefficients();
  out.parameters = n;
  Eigen::MatrixXd Mk(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) Mk(i, j) = M(keep[static_cast<std::size_t>(i)], keep[static_cast<std::size_t>(j)]);
  Eigen::VectorXd d(n);
  for (int k = 0; k < n; ++k) d[k] = Mk(k, k) > 0.0 ? 1.0 / std::sqrt(Mk(k, k)) : 0.0;
  const Eigen::MatrixXd S = d.asDiagonal() * Mk * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(S);
  const Eigen::VectorXd ev = es.eigenvalues();  // ascending
  const double lmax = std::max(ev.maxCoeff(), 1e-300);
  constexpr double kRelTol = 1e-10;  // as the fit's FitOptions::null_space_rel_tol
  for (int k = 0; k < n; ++k) {
    if (ev[k] > kRelTol * lmax) {
      ++out.rank;
      continue;
    }
    std::ostringstream os;
    const Eigen::VectorXd v = es.eigenvectors().col(k);
    os << "null direction:";
    std::vector<int> idx(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) idx[static_cast<std::size_t>(i)] = i;
    std::sort(idx.begin(), idx.end(), [&](int a, int b) { return std::abs(v[a]) > std::abs(v[b]); });
    for (int i = 0; i < n && i < 4; ++i) {
      const int j = idx[static_cast<std::size_t>(i)];
      if (std::abs(v[j]) < 0.2) break;
      os << " " << (v[j] >= 0 ? "+" : "-") << std::round(std::abs(v[j]) * 100.0) / 100.0 << " "
         << im.parameter_names()[static_cast<std::size_t>(keep[static_cast<std::size_t>(j)])];
    }
    out.null_directions.push_back(os.str());
  }
  for (int k = 0; k < n; ++k)
    if (d[k] == 0.0)
      out.null_directions.push_back("no dwell constrains " + im.parameter_names()[static_cast<std::size_t>(keep[static_cast<std::size_t>(k)])]);
  out.identifiable = out.rank == n;
  out.sigma_mm.assign(env.points.size(), kNaN);
  if (!out.identifiable) return out;
  Eigen::VectorXd inv = ev.cwiseInverse();
  const Eigen::MatrixXd Sinv = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
  const Eigen::MatrixXd C = d.asDiagonal() * Sinv * d.asDiagonal();
  out.coefficient_covariance = C.bottomRightCorner(nc, nc);
  double ss = 0.0, mx = 0.0;
  for (std::size_t i = 0; i < env.points.size(); ++i) {
    const Eigen::VectorXd f = im.DzRow(env.points[i]);
    const double v = std::max(0.0, f.dot(out.coefficient_covariance * f));
    out.sigma_mm[i] = std::sqrt(v);
    ss += v;
    mx = std::max(mx, out.sigma_mm[i]);
  }
  out.max_sigma_mm = mx;
  out.rms_sigma_mm = env.points.empty() ? 0.0 : std::sqrt(ss / static_cast<double>(env.points.size()));
  return out;
}

}  // namespace libfit::plan
