// Fit() stage 1: start values (no manual values): the model and warm start,
// a closed-form registration per station, a linear solve with the rotations
// fixed, and the gravity direction of leveled stations.
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "fit_state.hpp"

namespace libfit::fit::internal {
namespace {

// Model, poses, warm-start values, ties, inputs and the active groups.
void SetUp(const model::Model& spec, FitState& st) {
  const FitProblem& problem = st.problem;
  FitResult& res = st.res;
  const FitResult* warm_start = st.warm_start;
  const std::vector<int> chmap = ModelChannelMap(problem, spec);
  st.G = problem.num_groups();
  st.nv = spec.num_variables();
  st.nc = spec.num_coefficients();
  st.S = static_cast<int>(problem.stations.size());
  const int G = st.G, nv = st.nv, S = st.S;

  res.model = spec;
  res.poses.assign(static_cast<std::size_t>(S), StationPose{});
  st.coef = &res.model.coefficients();
  std::vector<double>& coef = *st.coef;
  if (warm_start) {
    if (warm_start->poses.size() == res.poses.size()) {
      res.poses = warm_start->poses;
      st.have_start = true;
    }
    res.r0_mm = warm_start->r0_mm;
    res.e_mm = warm_start->e_mm;
    // Coefficients of blocks with the same name and size.
    for (const auto& b : res.model.blocks())
      for (const auto& wb : warm_start->model.blocks())
        if (wb.name == b.name && wb.size == b.size)
          for (int k = 0; k < b.size; ++k)
            coef[static_cast<std::size_t>(b.offset + k)] =
                warm_start->model.coefficients()[static_cast<std::size_t>(wb.offset + k)];
  }
  if (st.options.fit_model && !warm_start) std::fill(coef.begin(), coef.end(), 0.0);
  // Scaling blocks: their coefficients are k (x) their base block's (ties.hpp).
  st.ties.emplace(res.model);
  st.start_scales = st.ties->Scales(coef.data());
  if (st.ties->any()) st.ties->Apply(st.start_scales, coef.data());

  st.inputs.resize(static_cast<std::size_t>(G) * static_cast<std::size_t>(nv));
  for (int g = 0; g < G; ++g)
    for (int k = 0; k < nv; ++k)
      st.inputs[static_cast<std::size_t>(g * nv + k)] = problem.channel(g, chmap[static_cast<std::size_t>(k)]);
  st.per_station.assign(static_cast<std::size_t>(S), 0);
  for (int g = 0; g < G; ++g) {
    if (st.mask && !(*st.mask)[static_cast<std::size_t>(g)]) continue;
    bool finite = true;
    for (int k = 0; k < nv; ++k) finite = finite && std::isfinite(st.in_of(g)[k]);
    if (!finite) continue;  // a channel the model needs is missing in this group's log
    st.active.push_back(g);
    st.per_station[static_cast<std::size_t>(problem.groups[static_cast<std::size_t>(g)].station)]++;
  }
  res.summary.groups = static_cast<int>(st.active.size());
}

// Closed-form registration per station on the current kinematics (nominal:
// sag from the start coefficients, r0 = e = 0 unless warm). False when a
// station's registration is not determined or no group is active.
bool RegisterStations(FitState& st) {
  FitResult& res = st.res;
  for (int s = 0; s < st.S; ++s) {
    auto& pose = res.poses[static_cast<std::size_t>(s)];
    pose.observed = st.per_station[static_cast<std::size_t>(s)] > 0;
    if (!pose.observed || (st.have_start && st.warm_start->poses[static_cast<std::size_t>(s)].observed)) continue;
    std::vector<Eigen::Vector3d> src, dst;
    for (int g : st.active) {
      const auto& gr = st.problem.groups[static_cast<std::size_t>(g)];
      if (gr.station != s) continue;
      src.push_back(st.P_of(g, res.r0_mm, res.e_mm, st.coef->data(), st.sag_of(g, st.coef->data())));
      dst.push_back(gr.mean_mm);
    }
    if (!Kabsch(src, dst, &pose.q, &pose.t_mm)) {
      res.summary.termination = "FAILURE";
      res.summary.message = "station " + st.problem.stations[static_cast<std::size_t>(s)].label +
                            ": fewer than 3 non-collinear poses, its registration is not determined";
      return false;
    }
  }
  if (st.active.empty()) {
    res.summary.termination = "FAILURE";
    res.summary.message = "no groups to fit";
    return false;
  }
  return true;
}

// Linear solve with rotations fixed: t_s, r0, e and the coefficients (sag at
// the motor z: linear; the Ceres solve refines the implicit form).
void LinearStart(FitState& st) {
  const FitOptions& options = st.options;
  FitResult& res = st.res;
  std::vector<double>& coef = *st.coef;
  const CoefficientTies& ties = *st.ties;
  const int S = st.S, nc = st.nc;
  std::vector<int> col_t(static_cast<std::size_t>(S), -1);
  int ncol = 0;
  for (int s = 0; s < S; ++s)
    if (res.poses[static_cast<std::size_t>(s)].observed) {
      col_t[static_cast<std::size_t>(s)] = ncol;
      ncol += 3;
    }
  const int col_off = options.fit_offsets ? ncol : -1;
  if (options.fit_offsets) ncol += 2;
  const int col_c = options.fit_model && nc > 0 ? ncol : -1;
  if (col_c >= 0) ncol += nc;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(ncol, ncol);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(ncol);
  Eigen::MatrixXd Jg(3, ncol);
  std::vector<double> row(static_cast<std::size_t>(std::max(nc, 1)));
  for (int g : st.active) {
    const auto& gr = st.problem.groups[static_cast<std::size_t>(g)];
    const auto& pose = res.poses[static_cast<std::size_t>(gr.station)];
    const Eigen::Matrix3d R = pose.q.toRotationMatrix();
    const double r0 = options.fit_offsets ? 0.0 : res.r0_mm, e = options.fit_offsets ? 0.0 : res.e_mm;
    // Coefficients fitted here start from zero: the sag and displacement they give are in Jg.
    const Eigen::Vector3d y = gr.mean_mm - R * (col_c >= 0 ? NominalP(gr, r0, e, 0.0) : st.P_of(g, r0, e, coef.data(), st.sag_of(g, coef.data())));
    Jg.setZero();
    Jg.block<3, 3>(0, col_t[static_cast<std::size_t>(gr.station)]) = Eigen::Matrix3d::Identity();
    const double th = gr.theta_deg * M_PI / 180.0;
    if (col_off >= 0) {
      Jg.col(col_off) = R * Eigen::Vector3d(std::cos(th), std::sin(th), 0.0);
      Jg.col(col_off + 1) = R * Eigen::Vector3d(-std::sin(th), std::cos(th), 0.0);
    }
    if (col_c >= 0) {
      // d P_tracker / d c: -R e_z times the sag's row, R e_X, R e_Y times the horizontal blocks'.
      res.model.DesignRow(st.in_of(g), row.data());
      for (int k = 0; k < nc; ++k) Jg.col(col_c + k) = -R.col(2) * row[static_cast<std::size_t>(k)];
      for (int a : {model::kAxisX, model::kAxisY}) {
        if (!res.model.HasHorizontal()) break;
        res.model.DesignRow(st.in_of(g), row.data(), nullptr, a);
        for (int k = 0; k < nc; ++k) Jg.col(col_c + k) += R.col(a) * row[static_cast<std::size_t>(k)];
      }
      if (ties.any())  // scales held; tied and linked columns folded into their sources, then zero
        for (int i = 0; i < 3; ++i) {
          for (int k = 0; k < nc; ++k) row[static_cast<std::size_t>(k)] = Jg(i, col_c + k);
          ties.FoldTiedRow(st.start_scales, row.data());
          for (int k = 0; k < nc; ++k) Jg(i, col_c + k) = row[static_cast<std::size_t>(k)];
        }
    }
    const Eigen::Vector3d w = gr.sigma_mm.cwiseInverse();
    const Eigen::MatrixXd Jw = w.asDiagonal() * Jg;
    A.selfadjointView<Eigen::Lower>().rankUpdate(Jw.transpose());
    b += Jw.transpose() * w.cwiseProduct(y);
  }
  A.triangularView<Eigen::Upper>() = A.transpose();
  // Pseudo-inverse on the column-scaled normal equations (rank-deficient
  // models stay finite; Ceres and the observability report then tell).
  // Columns no data touch (d = 0) stay at zero.
  Eigen::VectorXd d(ncol);
  for (int k = 0; k < ncol; ++k) d[k] = A(k, k) > 0.0 ? 1.0 / std::sqrt(A(k, k)) : 0.0;
  const Eigen::MatrixXd As = d.asDiagonal() * A * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(As);
  const double lmax = es.eigenvalues().cwiseAbs().maxCoeff();
  Eigen::VectorXd inv = es.eigenvalues();
  for (int k = 0; k < inv.size(); ++k) inv[k] = inv[k] > 1e-12 * lmax ? 1.0 / inv[k] : 0.0;
  const Eigen::VectorXd x = d.asDiagonal() * (es.eigenvectors() * (inv.asDiagonal() * (es.eigenvectors().transpose() * (d.asDiagonal() * b))));
  for (int s = 0; s < S; ++s)
    if (col_t[static_cast<std::size_t>(s)] >= 0)
      res.poses[static_cast<std::size_t>(s)].t_mm += x.segment<3>(col_t[static_cast<std::size_t>(s)]);
  if (col_off >= 0) {
    res.r0_mm = x[col_off];
    res.e_mm = x[col_off + 1];
  }
  if (col_c >= 0) {
    for (int k = 0; k < nc; ++k) coef[static_cast<std::size_t>(k)] = x[col_c + k];
    if (ties.any()) ties.Apply(st.start_scales, coef.data());
  }
}

// Leveled stations: the gravity up direction in the robot frame (g_x, g_y),
// started at the mean of their registrations' view of the tracker's Z.
void GravityStart(FitState& st) {
  const FitResult& res = st.res;
  if (st.options.level_sigma_arcsec > 0.0)
    for (int s = 0; s < st.S; ++s)
      if (st.problem.stations[static_cast<std::size_t>(s)].leveled && res.poses[static_cast<std::size_t>(s)].observed)
        st.leveled.push_back(s);
  if (!st.leveled.empty()) {
    if (st.warm_start && st.warm_start->robot_tilt.estimated) {
      st.grav = {st.warm_start->robot_tilt.slope_x_mm_per_m * 1e-3, st.warm_start->robot_tilt.slope_y_mm_per_m * 1e-3};
    } else {
      Eigen::Vector3d up = Eigen::Vector3d::Zero();
      for (int s : st.leveled) up += res.poses[static_cast<std::size_t>(s)].q.conjugate() * Eigen::Vector3d::UnitZ();
      up.normalize();
      st.grav = {up.x(), up.y()};
    }
  }
  st.level_sigma_rad = st.options.level_sigma_arcsec / 3600.0 / kRadToDeg;
}

}  // namespace

bool StartValues(const model::Model& spec, FitState& st) {
  SetUp(spec, st);
  if (!RegisterStations(st)) return false;
  const bool warm_full = st.have_start && st.options.fit_model == false;
  if (!st.warm_start || !warm_full) LinearStart(st);
  GravityStart(st);
  return true;
}

}  // namespace libfit::fit::internal
