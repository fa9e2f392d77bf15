// Fit() stages 4 and 5: observability (the scaled J^T J's spectrum and null
// directions) and the covariance at the solution, both in the tangent space.
#include <ceres/covariance.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include "fit_state.hpp"

namespace libfit::fit::internal {
namespace {

std::string Fmt(double v) {
  std::ostringstream os;
  os.precision(2);
  os << std::fixed << v;
  return os.str();
}

}  // namespace

// The weighted Jacobian in the tangent space, columns scaled to unit norm.
void Observability(FitState& st) {
  const FitOptions& options = st.options;
  FitResult& res = st.res;
  const int np = st.np;
  if (!options.compute_observability || np <= 0) return;
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = st.blocks;
  eo.apply_loss_function = true;
  eo.num_threads = options.num_threads;
  ceres::CRSMatrix crs;
  double cost = 0.0;
  st.cp->Evaluate(eo, &cost, nullptr, nullptr, &crs);
  Eigen::MatrixXd JtJ = Eigen::MatrixXd::Zero(crs.num_cols, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r) {
    std::vector<std::pair<int, double>> nz;
    for (int k = crs.rows[static_cast<std::size_t>(r)]; k < crs.rows[static_cast<std::size_t>(r) + 1]; ++k)
      nz.emplace_back(crs.cols[static_cast<std::size_t>(k)], crs.values[static_cast<std::size_t>(k)]);
    for (const auto& [i, vi] : nz)
      for (const auto& [j, vj] : nz) JtJ(i, j) += vi * vj;
  }
  if (crs.num_cols != np) return;
  Eigen::VectorXd d(np);
  for (int k = 0; k < np; ++k) d[k] = JtJ(k, k) > 0.0 ? 1.0 / std::sqrt(JtJ(k, k)) : 0.0;
  const Eigen::MatrixXd S2 = d.asDiagonal() * JtJ * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(S2);
  const Eigen::VectorXd ev = es.eigenvalues();  // ascending
  const double lmax = std::max(ev.maxCoeff(), 1e-300);
  auto& ob = res.observability;
  for (int k = np - 1; k >= 0; --k) ob.singular_values.push_back(std::sqrt(std::max(ev[k], 0.0)));
  const double smin = ob.singular_values.back();
  ob.condition_number = smin > 0.0 ? ob.singular_values.front() / smin : std::numeric_limits<double>::infinity();
  ob.rank = 0;
  for (int k = 0; k < np; ++k) {
    if (ev[k] > options.null_space_rel_tol * lmax) {
      ++ob.rank;
      continue;
    }
    std::ostringstream os;
    os << "null direction " << (np - 1 - k) << ":";
    const Eigen::VectorXd v = es.eigenvectors().col(k);
    st.null_directions.push_back(d.asDiagonal() * v);  // unscaled tangent units
    st.null_eigenvalues.push_back(std::max(ev[k], 0.0));
    std::vector<int> idx(static_cast<std::size_t>(np));
    for (int i = 0; i < np; ++i) idx[static_cast<std::size_t>(i)] = i;
    std::sort(idx.begin(), idx.end(), [&](int a, int b) { return std::abs(v[a]) > std::abs(v[b]); });
    for (int i = 0; i < np && i < 4; ++i) {
      const int j = idx[static_cast<std::size_t>(i)];
      if (std::abs(v[j]) < 0.2) break;
      os << " " << (v[j] >= 0 ? "+" : "-") << Fmt(std::abs(v[j])) << " " << res.parameter_names[static_cast<std::size_t>(j)];
    }
    ob.non_identifiable.push_back(os.str());
  }
  for (int k = 0; k < np; ++k)
    if (d[k] == 0.0) {
      ob.non_identifiable.push_back("no data constrains " + res.parameter_names[static_cast<std::size_t>(k)]);
      st.null_directions.push_back(Eigen::VectorXd::Unit(np, k));
      st.null_eigenvalues.push_back(0.0);
    }
}

// Ceres: SPARSE_QR, DENSE_SVD (pseudo-inverse) when rank-deficient.
void Covariance(FitState& st) {
  const FitOptions& options = st.options;
  FitResult& res = st.res;
  const int np = st.np, nt = st.nt;
  if (!(options.compute_covariance && np > 0 && res.summary.dof > 0 && res.summary.usable)) return;
  const std::vector<double*>& blocks = st.blocks;
  std::vector<std::pair<const double*, const double*>> pairs;
  for (std::size_t i = 0; i < blocks.size(); ++i)
    for (std::size_t j = i; j < blocks.size(); ++j) pairs.emplace_back(blocks[i], blocks[j]);
  std::vector<const double*> cblocks(blocks.begin(), blocks.end());
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> C(np, np);
  bool ok = false;
  const bool deficient = res.observability.rank > 0 && res.observability.rank < np;
  if (!deficient) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::SPARSE_QR;
    co.num_threads = options.num_threads;
    ceres::Covariance cov(co);
    ok = cov.Compute(pairs, st.cp.get()) && cov.GetCovarianceMatrixInTangentSpace(cblocks, C.data());
    if (ok) res.summary.covariance_algorithm = "SPARSE_QR";
  }
  if (!ok) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = -1;
    co.min_reciprocal_condition_number = options.null_space_rel_tol;
    co.num_threads = options.num_threads;
    ceres::Covariance cov(co);
    ok = cov.Compute(pairs, st.cp.get()) && cov.GetCovarianceMatrixInTangentSpace(cblocks, C.data());
    if (ok) {
      res.summary.covariance_algorithm = "DENSE_SVD";
      if (deficient) res.summary.covariance_message = "rank-deficient: pseudo-inverse; non-identifiable directions carry no variance";
    }
  }
  if (!ok) {
    res.summary.covariance_message = "covariance could not be computed";
    return;
  }
  const double scale = options.scale_covariance && std::isfinite(res.summary.reduced_chi2) ? res.summary.reduced_chi2 : 1.0;
  res.covariance = C * scale;
  if (options.fit_model && st.nc > 0) {
    // Tangent to model coefficients: C_c = P C_t P^T (P = I without ties).
    const Eigen::MatrixXd P = st.ties->PlusJacobian(st.coef->data());
    res.coefficient_covariance = P * res.covariance.bottomRightCorner(nt, nt) * P.transpose();
    // What the pseudo-inverse drops: along a null direction u (tangent
    // units), one whitened unit of residual needs an amplitude 1/sqrt(ev).
    const auto& nd = st.null_directions;
    if (!nd.empty() && nd.front().size() == np) {
      res.coefficient_null_directions.resize(P.rows(), static_cast<Eigen::Index>(nd.size()));
      for (std::size_t k = 0; k < nd.size(); ++k) {
        const double ev = st.null_eigenvalues[k];
        const double amp = ev > 0.0 ? std::sqrt(scale / ev) : std::numeric_limits<double>::infinity();
        Eigen::VectorXd u = P * nd[k].tail(nt);
        for (Eigen::Index i = 0; i < u.size(); ++i) u[i] = u[i] == 0.0 ? 0.0 : u[i] * amp;  // 0 * inf stays 0
        res.coefficient_null_directions.col(static_cast<Eigen::Index>(k)) = u;
      }
    }
  }
}

}  // namespace libfit::fit::internal
