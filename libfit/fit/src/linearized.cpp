#include "libfit/fit/linearized.hpp"

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "libfit/fit/cost.hpp"
#include "libfit/fit/ties.hpp"
#include "libfit/model/kinematics.hpp"

namespace libfit::fit {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d m;
  m << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return m;
}

// Model inputs of group g (z slot: the motor z).
void Inputs(const FitProblem& p, const std::vector<int>& chmap, int g, std::vector<double>* in) {
  in->resize(chmap.size());
  for (std::size_t k = 0; k < chmap.size(); ++k) (*in)[k] = p.channel(g, chmap[k]);
}

}  // namespace

Linearization Linearize(const FitProblem& p, const FitResult& fit, const FitOptions& options, WeightMode weights) {
  if (fit.residuals.size() != p.groups.size()) throw std::invalid_argument("Linearize: the fit has no residuals");
  Linearization lin;
  lin.parameter_names = fit.parameter_names;
  const int np = static_cast<int>(fit.parameter_names.size());
  const model::Model& m = fit.model;
  const int nc = options.fit_model ? m.num_coefficients() : 0;
  const CoefficientTies ties(m);
  const int nt = options.fit_model ? ties.tangent_size() : 0;  // free coefficient parameters
  const Eigen::MatrixXd dc_dt = ties.PlusJacobian(m.coefficients().data());  // d c / d tangent
  const int S = static_cast<int>(p.stations.size());
  // Column layout (as Fit's tangent order).
  std::vector<int> col_station(static_cast<std::size_t>(S), -1);
  int col = 0;
  for (int s = 0; s < S; ++s)
    if (fit.poses[static_cast<std::size_t>(s)].observed) {
      col_station[static_cast<std::size_t>(s)] = col;
      for (int k = 0; k < 6; ++k) lin.param_station.push_back(s);
      col += 6;
    }
  // Leveled stations: the gravity direction (g_x, g_y) and one level prior
  // (2 rows) per leveled station, appended after the groups' rows.
  const bool leveled = fit.robot_tilt.estimated;
  const int col_grav = leveled ? col : -1;
  if (leveled) {
    lin.param_station.push_back(-1);
    lin.param_station.push_back(-1);
    col += 2;
  }
  const int col_off = options.fit_offsets ? col : -1;
  if (options.fit_offsets) {
    lin.param_station.push_back(-1);
    lin.param_station.push_back(-1);
    col += 2;
  }
  lin.coef_offset = col;
  lin.coefficients = Eigen::Map<const Eigen::VectorXd>(m.coefficients().data(), nc);
  for (int k = 0; k < nc; ++k) lin.tangent_of_coefficient.push_back(ties.TangentOf(k));
  for (int k = 0; k < nt; ++k) lin.param_station.push_back(-1);
  col += nt;
  if (col != np) throw std::invalid_argument("Linearize: parameter layout differs from the fit's");

  for (int g = 0; g < p.num_groups(); ++g)
    if (fit.residuals[static_cast<std::size_t>(g)].active) lin.groups.push_back(g);
  const int n = lin.num_groups();
  const int prior_rows = leveled ? 2 * static_cast<int>(fit.robot_tilt.stations.size()) : 0;
  lin.J = Eigen::MatrixXd::Zero(3 * n + prior_rows, np);
  lin.r = Eigen::VectorXd::Zero(3 * n + prior_rows);
  lin.sqrt_weight.resize(n);
  lin.to_vertical.resize(static_cast<std::size_t>(n));
  const std::vector<int> chmap = ModelChannelMap(p, m);
  std::vector<double> in, scratch, ds_dc(static_cast<std::size_t>(std::max(nc, 1)));
  const bool horizontal = m.HasHorizontal();
  std::vector<double> dh_dc(horizontal ? 2 * static_cast<std::size_t>(m.num_coefficients()) : 0);
  for (int i = 0; i < n; ++i) {
    const int g = lin.groups[static_cast<std::size_t>(i)];
    const DwellGroup& gr = p.groups[static_cast<std::size_t>(g)];
    const GroupResidual& res = fit.residuals[static_cast<std::size_t>(g)];
    const StationPose& pose = fit.poses[static_cast<std::size_t>(gr.station)];
    const Eigen::Matrix3d R = pose.q.toRotationMatrix();
    Inputs(p, chmap, g, &in);
    const double sag = m.num_coefficients() > 0
                           ? SagOf(m, in.data(), m.coefficients().data(), ds_dc.data(), &scratch, options.implicit_sag)
                           : 0.0;
    const double th = gr.theta_deg * M_PI / 180.0;
    const double c = std::cos(th), s = std::sin(th);
    Eigen::Vector3d P;
    model::ReflectorPosition(gr.T_mm, gr.x_mm, c, s, gr.z_mm, fit.r0_mm, fit.e_mm, sag, P.data());
    if (horizontal) {
      const auto h = HorizontalOf(m, in.data(), m.coefficients().data(), dh_dc.data(), &scratch);
      P.x() += h[0];
      P.y() += h[1];
    }
    const Eigen::Vector3d w = gr.sigma_mm.cwiseInverse();
    const double sw = weights == WeightMode::kUnit ? 1.0 : std::sqrt(std::max(res.weight, 1e-12));
    lin.sqrt_weight[i] = sw;
    const Eigen::Vector3d RP = R * P;
    lin.r.segment<3>(3 * i) = sw * w.cwiseProduct(gr.mean_mm - RP - pose.t_mm);
    auto Ji = lin.J.middleRows(3 * i, 3);
    const int cs = col_station[static_cast<std::size_t>(gr.station)];
    Ji.block<3, 3>(0, cs) = sw * w.asDiagonal() * Skew(RP);   // d r / d omega
    Ji.block<3, 3>(0, cs + 3) = -sw * Eigen::Matrix3d(w.asDiagonal());  // d r / d t
    if (col_off >= 0) {
      Ji.col(col_off) = -sw * w.cwiseProduct(R * Eigen::Vector3d(c, s, 0.0));
      Ji.col(col_off + 1) = -sw * w.cwiseProduct(R * Eigen::Vector3d(-s, c, 0.0));
    }
    const Eigen::Vector3d dz = sw * w.cwiseProduct(R.col(2));  // P_z = z - sag: d r / d sag = W R e_z
    if (nt > 0) {
      const Eigen::RowVectorXd dt = Eigen::Map<const Eigen::RowVectorXd>(ds_dc.data(), nc) * dc_dt;
      for (int k = 0; k < nt; ++k) Ji.col(lin.coef_offset + k) = dz * dt[k];
      if (horizontal) {  // P_xy += h: d r / d h = -W R e_x, -W R e_y
        const Eigen::RowVectorXd hx = Eigen::Map<const Eigen::RowVectorXd>(dh_dc.data(), nc) * dc_dt;
        const Eigen::RowVectorXd hy = Eigen::Map<const Eigen::RowVectorXd>(dh_dc.data() + nc, nc) * dc_dt;
        const Eigen::Vector3d dx = sw * w.cwiseProduct(R.col(0)), dy = sw * w.cwiseProduct(R.col(1));
        for (int k = 0; k < nt; ++k) Ji.col(lin.coef_offset + k) -= dx * hx[k] + dy * hy[k];
      }
    }
    lin.to_vertical[static_cast<std::size_t>(i)] = (R.transpose() * gr.sigma_mm.asDiagonal()).row(2);
  }
  if (leveled) {
    // Prior of a leveled station: r = (R g)_xy / sigma (fit/cost.hpp MakeLevelPrior).
    const double gx = fit.robot_tilt.slope_x_mm_per_m * 1e-3, gy = fit.robot_tilt.slope_y_mm_per_m * 1e-3;
    const double gz = std::sqrt(std::max(0.0, 1.0 - gx * gx - gy * gy));
    const Eigen::Vector3d g(gx, gy, gz);
    const double inv = 1.0 / (fit.robot_tilt.level_sigma_arcsec / 3600.0 * M_PI / 180.0);
    int row = 3 * n;
    for (int s : fit.robot_tilt.stations) {
      const Eigen::Matrix3d R = fit.poses[static_cast<std::size_t>(s)].q.toRotationMatrix();
      const Eigen::Vector3d Rg = R * g;
      lin.r.segment<2>(row) = inv * Rg.head<2>();
      const int cs = col_station[static_cast<std::size_t>(s)];
      lin.J.block<2, 3>(row, cs) = -inv * Skew(Rg).topRows<2>();  // d(Rg)/d omega = -[Rg]x
      lin.J.block<2, 1>(row, col_grav) = inv * (R * Eigen::Vector3d(1.0, 0.0, -gx / gz)).head<2>();
      lin.J.block<2, 1>(row, col_grav + 1) = inv * (R * Eigen::Vector3d(0.0, 1.0, -gy / gz)).head<2>();
      row += 2;
    }
  }
  return lin;
}

Eigen::MatrixXd SagColumns(const FitProblem& p, const FitResult& fit, const Linearization& lin,
                           const model::Model& model, int first_block) {
  const int n = lin.num_groups();
  const auto& blocks = model.blocks();
  // Columns: a block's coefficients in order, but a scaling block's scales
  // and no linked coefficient (model::Block::links: folded into its source
  // when that is in these blocks).
  std::vector<int> col_of(static_cast<std::size_t>(model.num_coefficients()), -1);
  int m = 0;
  for (std::size_t b = static_cast<std::size_t>(first_block); b < blocks.size(); ++b) {
    if (blocks[b].scales >= 0) {
      m += blocks[b].size / blocks[static_cast<std::size_t>(blocks[b].scales)].size;
      continue;
    }
    std::vector<char> linked(static_cast<std::size_t>(blocks[b].size), 0);
    for (const auto& l : blocks[b].links) linked[static_cast<std::size_t>(l.coefficient)] = 1;
    for (int k = 0; k < blocks[b].size; ++k)
      if (!linked[static_cast<std::size_t>(k)]) col_of[static_cast<std::size_t>(blocks[b].offset + k)] = m++;
  }
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(lin.J.rows(), m);  // prior rows: 0
  const std::vector<int> chmap = ModelChannelMap(p, model);
  const double* c = model.coefficients().data();
  std::vector<double> in, row(static_cast<std::size_t>(std::max(model.num_coefficients(), 1)));
  std::array<std::vector<double>, 2> hrow{row, row};  // X and Y rows of horizontal blocks
  for (int i = 0; i < n; ++i) {
    const int g = lin.groups[static_cast<std::size_t>(i)];
    const DwellGroup& gr = p.groups[static_cast<std::size_t>(g)];
    Inputs(p, chmap, g, &in);
    bool finite = true;
    for (double v : in) finite = finite && std::isfinite(v);
    if (!finite) {
      K.middleRows(3 * i, 3).setConstant(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    model.DesignRow(in.data(), row.data());
    if (model.HasHorizontal()) {
      model.DesignRow(in.data(), hrow[0].data(), nullptr, model::kAxisX);
      model.DesignRow(in.data(), hrow[1].data(), nullptr, model::kAxisY);
    }
    const Eigen::Matrix3d R = fit.poses[static_cast<std::size_t>(gr.station)].q.toRotationMatrix();
    const Eigen::Vector3d w = lin.sqrt_weight[i] * gr.sigma_mm.cwiseInverse();
    const Eigen::Vector3d dz = w.cwiseProduct(R.col(2));
    int col = 0;
    for (std::size_t b = static_cast<std::size_t>(first_block); b < blocks.size(); ++b) {
      const model::Block& blk = blocks[b];
      if (blk.scales < 0) {
        // Sag: dz per unit coefficient; P_xy += h: -W R e_axis.
        const bool sag = blk.axis == model::kAxisSag;
        const Eigen::Vector3d d = sag ? dz : Eigen::Vector3d(-w.cwiseProduct(R.col(blk.axis)));
        const std::vector<double>& r = sag ? row : hrow[static_cast<std::size_t>(blk.axis)];
        for (int k = 0; k < blk.size; ++k) {
          const int a = col_of[static_cast<std::size_t>(blk.offset + k)];
          if (a < 0) continue;
          K.block<3, 1>(3 * i, a) = d * r[static_cast<std::size_t>(blk.offset + k)];
          ++col;
        }
        for (const auto& l : blk.links) {
          const int src = (l.block < 0 ? blk.offset : blocks[static_cast<std::size_t>(l.block)].offset) + l.source;
          const int a = col_of[static_cast<std::size_t>(src)];
          if (a >= 0) K.block<3, 1>(3 * i, a) += l.weight * d * r[static_cast<std::size_t>(blk.offset + l.coefficient)];
        }
        continue;
      }
      const model::Block& base = blocks[static_cast<std::size_t>(blk.scales)];
      for (int j = 0; j < blk.size / base.size; ++j) {
        double v = 0.0;
        for (int k = 0; k < base.size; ++k) v += row[static_cast<std::size_t>(blk.offset + j * base.size + k)] * c[base.offset + k];
        K.block<3, 1>(3 * i, col++) = dz * v;
      }
    }
  }
  return K;
}

Eigen::MatrixXd DisplacementColumns(const FitProblem& p, const FitResult& fit, const Linearization& lin,
                                    const std::vector<Eigen::Matrix<double, 3, Eigen::Dynamic>>& dP_dc) {
  const int n = lin.num_groups();
  if (static_cast<int>(dP_dc.size()) != n) throw std::invalid_argument("DisplacementColumns: one matrix per group");
  const int m = n > 0 ? static_cast<int>(dP_dc.front().cols()) : 0;
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(lin.J.rows(), m);  // prior rows: 0
  for (int i = 0; i < n; ++i) {
    const DwellGroup& gr = p.groups[static_cast<std::size_t>(lin.groups[static_cast<std::size_t>(i)])];
    if (dP_dc[static_cast<std::size_t>(i)].cols() != m)
      throw std::invalid_argument("DisplacementColumns: every group needs the same number of columns");
    const Eigen::Matrix3d R = fit.poses[static_cast<std::size_t>(gr.station)].q.toRotationMatrix();
    K.middleRows(3 * i, 3) = -lin.sqrt_weight[i] * gr.sigma_mm.cwiseInverse().asDiagonal() * R * dP_dc[static_cast<std::size_t>(i)];
  }
  return K;
}

}  // namespace libfit::fit
