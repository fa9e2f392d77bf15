#include "libfit/fit/identify.hpp"

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <set>
#include <sstream>

#include "libfit/fit/fit.hpp"
#include "libfit/model/paper.hpp"

namespace libfit::fit {
namespace {

bool Used(const std::vector<char>* mask, int g) { return !mask || (*mask)[static_cast<std::size_t>(g)] != 0; }

// Lower-order version of a basis with at most n functions; false if none.
bool Reduce(const model::Basis& b, int n, model::Basis* out) {
  using model::BasisKind;
  switch (b.kind()) {
    case BasisKind::kPower: {
      if (n < 1) return false;
      std::vector<int> p;
      for (double v : b.params()) p.push_back(static_cast<int>(v));
      std::sort(p.begin(), p.end());
      p.resize(static_cast<std::size_t>(n));
      *out = model::Basis::Power(p, b.scale());
      return true;
    }
    case BasisKind::kChebyshev:
      if (n < 1) return false;
      *out = model::Basis::Chebyshev(n, b.lo(), b.hi());
      return true;
    case BasisKind::kFourier:
      if (n < 1) return false;
      *out = model::Basis::Fourier((n - 1) / 2);
      return true;
    case BasisKind::kFourierAc:
      if (n < 2) return false;
      *out = model::Basis::FourierAc(n / 2);
      return true;
    case BasisKind::kPeriodicSpline:
      if (n < 3) return false;
      *out = model::Basis::PeriodicSpline(n);
      return true;
    default: return false;
  }
}

}  // namespace

int DistinctLevels(const FitProblem& problem, int channel, double tol, const std::vector<char>* mask) {
  const bool theta = problem.channel_names[static_cast<std::size_t>(channel)] == "theta_deg";
  std::set<long> levels;
  for (int g = 0; g < problem.num_groups(); ++g) {
    if (!Used(mask, g)) continue;
    double v = problem.channel(g, channel);
    if (!std::isfinite(v)) continue;
    if (theta) v = model::WrapDeg(v);
    long key = std::lround(v / tol);
    if (theta && key == std::lround(180.0 / tol)) key = std::lround(-180.0 / tol);
    levels.insert(key);
  }
  return static_cast<int>(levels.size());
}

ModelCheck CheckIdentifiable(const FitProblem& problem, const model::Model& spec, const std::vector<char>* mask,
                             double rank_tol) {
  ModelCheck out;
  out.model = model::Model(spec.variables());
  const std::vector<int> chmap = ModelChannelMap(problem, spec);
  const int nv = spec.num_variables();
  std::vector<int> rows;
  for (int g = 0; g < problem.num_groups(); ++g) {
    if (!Used(mask, g)) continue;
    bool finite = true;
    for (int k = 0; k < nv; ++k) finite = finite && std::isfinite(problem.channel(g, chmap[static_cast<std::size_t>(k)]));
    if (finite) rows.push_back(g);
  }
  // Accepted design columns so far, per axis (model::Block::axis: X, Y, the
  // sag); the first of each is the constant (the stations' offsets).
  std::array<Eigen::MatrixXd, 3> accepted_of;
  for (auto& a : accepted_of) {
    a = Eigen::MatrixXd::Ones(static_cast<Eigen::Index>(rows.size()), 1);
    a.col(0).normalize();
  }
  std::vector<double> in(static_cast<std::size_t>(nv));
  std::vector<int> new_index;  // spec block -> out.model block (-1: refused)
  for (const auto& block0 : spec.blocks()) {
    model::Block block = block0;
    Eigen::MatrixXd& accepted = accepted_of[static_cast<std::size_t>(block0.axis)];
    bool refuse = false;
    std::string reason;
    const bool tied = block0.scales >= 0;
    if (tied) {
      // A scaling block: its factors after the first are its base's, as checked.
      const int nb = new_index[static_cast<std::size_t>(block0.scales)];
      if (nb < 0) {
        refuse = true;
        reason = "block '" + block.name + "': the block it scales was refused; refused";
      } else {
        block.scales = nb;
        const auto& bf = out.model.blocks()[static_cast<std::size_t>(nb)].factors;
        block.factors.resize(1);
        block.factors.insert(block.factors.end(), bf.begin(), bf.end());
      }
    }
    // Links (model::Block::links) need their blocks as given: not refused, not reduced.
    for (auto& l : block.links) {
      if (l.block < 0 || refuse) continue;
      const int nb = new_index[static_cast<std::size_t>(l.block)];
      if (nb < 0 || out.model.blocks()[static_cast<std::size_t>(nb)].size != spec.blocks()[static_cast<std::size_t>(l.block)].size) {
        refuse = true;
        reason = "block '" + block.name + "': the block it is linked to was refused or reduced; refused";
      }
      l.block = nb;
    }
    for (std::size_t fi = 0; !refuse && fi < (tied ? 1 : block.factors.size()); ++fi) {
      auto& f = block.factors[fi];
      const std::string& var = spec.variables()[static_cast<std::size_t>(f.variable)];
      const double tol = var == "theta_deg" ? kDirectionTolDeg : 0.5;
      const int levels = DistinctLevels(problem, chmap[static_cast<std::size_t>(f.variable)], tol, mask);
      if (f.basis.size() <= levels) continue;
      model::Basis reduced;
      std::ostringstream os;
      os << "block '" << block.name << "': " << model::ToString(f.basis.kind()) << " basis in " << var << " has "
         << f.basis.size() << " functions but the data have " << levels << " distinct " << var << " levels";
      if (!block.links.empty()) {
        refuse = true;
        reason = os.str() + "; refused (its coefficients are linked)";
        break;
      }
      if (Reduce(f.basis, levels, &reduced)) {
        os << "; reduced to " << reduced.size() << " functions";
        f.basis = reduced;
        out.notes.push_back(os.str());
        out.changed = true;
      } else {
        refuse = true;
        reason = os.str() + "; refused (this basis has no lower order)";
        break;
      }
    }
    if (!refuse) {
      // Design columns of the block on the data; a scaling block's are its
      // scale functions times its base block's sag (the tied coefficients),
      // a linked coefficient's are folded into its source in this block (a
      // link to an earlier block adds no column: the check is conservative
      // for a family such as the rigid tilt, whose lateral part also carries
      // the earlier block's tilt functions).
      model::Model one(spec.variables());
      model::Block ob = block;
      ob.offset = 0;
      ob.scales = -1;
      ob.links.clear();
      one.AddBlock(ob);
      const int size = one.num_coefficients();
      const int base_size = tied ? spec.blocks()[static_cast<std::size_t>(block0.scales)].size : 1;
      std::vector<char> linked(static_cast<std::size_t>(size), 0);
      for (const auto& l : block.links) linked[static_cast<std::size_t>(l.coefficient)] = 1;
      std::vector<int> col_of;  // column -> coefficient of the block (untied blocks)
      for (int k = 0; k < size; ++k)
        if (!linked[static_cast<std::size_t>(k)]) col_of.push_back(k);
      const int m = tied ? size / base_size : static_cast<int>(col_of.size());
      const double* cb = tied ? spec.coefficients().data() + spec.blocks()[static_cast<std::size_t>(block0.scales)].offset : nullptr;
      Eigen::MatrixXd D(static_cast<Eigen::Index>(rows.size()), m);
      std::vector<double> row(static_cast<std::size_t>(size));
      for (std::size_t r = 0; r < rows.size(); ++r) {
        for (int k = 0; k < nv; ++k) in[static_cast<std::size_t>(k)] = problem.channel(rows[r], chmap[static_cast<std::size_t>(k)]);
        one.DesignRow(in.data(), row.data(), nullptr, ob.axis);
        for (const auto& l : block.links)
          if (l.block < 0) row[static_cast<std::size_t>(l.source)] += l.weight * row[static_cast<std::size_t>(l.coefficient)];
        for (int k = 0; k < m; ++k) {
          double v = 0.0;
          if (tied)
            for (int i = 0; i < base_size; ++i) v += row[static_cast<std::size_t>(k * base_size + i)] * cb[i];
          else
            v = row[static_cast<std::size_t>(col_of[static_cast<std::size_t>(k)])];
          D(static_cast<Eigen::Index>(r), k) = v;
        }
      }
      for (int k = 0; k < m; ++k) {
        const double n = D.col(k).norm();
        if (n > 0) D.col(k) /= n;
      }
      // Rank of the block alone with the constant, then with everything before.
      Eigen::MatrixXd withc(D.rows(), m + 1);
      withc << accepted.col(0), D;
      Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qc(withc);
      qc.setThreshold(rank_tol);
      Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qb(D);
      qb.setThreshold(rank_tol);
      if (qb.rank() < m) {
        std::ostringstream os;
        os << "block '" << block.name << "': its " << m << " coefficients have design rank " << qb.rank()
           << " on the measured poses (not enough independent poses); refused";
        refuse = true;
        reason = os.str();
      } else if (qc.rank() < m + 1 && block.axis != model::kAxisSag) {
        refuse = true;
        reason = "block '" + block.name + "': it can represent a constant horizontal offset, which is the tracker stations' (gauge); refused";
      } else if (qc.rank() < m + 1) {
        refuse = true;
        reason = "block '" + block.name +
                 "': it can represent a constant sag, which is indistinguishable from the tracker stations' "
                 "vertical offset (gauge); refused (multiply it by a factor that vanishes at x = 0, e.g. (x/x_m)^2)";
      } else {
        Eigen::MatrixXd all(D.rows(), accepted.cols() + m);
        all << accepted, D;
        Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qa(all);
        qa.setThreshold(rank_tol);
        if (qa.rank() < all.cols()) {
          std::ostringstream os;
          os << "block '" << block.name << "': " << (all.cols() - qa.rank())
             << " of its directions are already spanned by earlier blocks on the measured poses; refused";
          refuse = true;
          reason = os.str();
        } else {
          accepted = all;
        }
      }
    }
    if (refuse) {
      out.notes.push_back(reason);
      out.refused.push_back(block.name);
      out.changed = true;
      new_index.push_back(-1);
      continue;
    }
    const int idx = out.model.AddBlock(block);
    new_index.push_back(idx);
    // Keep the given start coefficients when the block was not reduced.
    const auto& nb = out.model.blocks()[static_cast<std::size_t>(idx)];
    if (nb.size == block0.size)
      for (int k = 0; k < nb.size; ++k)
        out.model.coefficients()[static_cast<std::size_t>(nb.offset + k)] =
            spec.coefficients()[static_cast<std::size_t>(block0.offset + k)];
  }
  return out;
}

model::Model PaperSpec(const FitProblem& problem) {
  model::Deltas zero{};
  return model::PaperModel(problem.x_max_mm, problem.z_max_mm, zero);
}

std::vector<model::Model> DirectionSpecs(const FitProblem& problem) {
  std::vector<model::Model> out;
  const int nth = DistinctLevels(problem, problem.FindChannel("theta_deg"), kDirectionTolDeg);
  const model::Model paper = PaperSpec(problem);
  const auto& pf = paper.blocks().front().factors;  // x^2, Lagrange z, sextic theta
  std::vector<std::pair<std::string, model::Basis>> thetas = {{"paper sextic", model::Basis::PaperSextic()}};
  for (int h = 1; h <= 3 && 2 * h + 1 <= nth - 1; ++h) thetas.emplace_back("fourier" + std::to_string(h), model::Basis::Fourier(h));
  for (int n = 4; n <= nth - 1 && n <= 12; ++n) thetas.emplace_back("pspline" + std::to_string(n), model::Basis::PeriodicSpline(n));
  for (const auto& [name, tb] : thetas) {
    model::Model m({"z_mm", "x_mm", "theta_deg"});
    model::Block b;
    b.name = name == "paper sextic" ? "paper" : "x^2 z-quadratic " + name;
    b.factors = {pf[0], pf[1], {model::kSlotTheta, tb}};
    m.AddBlock(b);
    out.push_back(std::move(m));
  }
  return out;
}

std::vector<model::Model> CandidateSpecs(const FitProblem& problem) {
  std::vector<model::Model> out;
  const int ith = problem.FindChannel("theta_deg"), iz = problem.FindChannel("z_mm");
  const int nth = DistinctLevels(problem, ith, kDirectionTolDeg);
  const int nz = std::min(3, DistinctLevels(problem, iz, 0.5));
  const std::vector<std::vector<int>> xpows = {{2}, {2, 3}, {2, 3, 4}};
  std::vector<int> zp;
  for (int k = 0; k < std::max(nz, 1); ++k) zp.push_back(k);
  std::vector<std::pair<std::string, model::Basis>> thetas;
  for (int h = 1; h <= 3 && 2 * h + 1 <= nth; ++h) thetas.emplace_back("fourier" + std::to_string(h), model::Basis::Fourier(h));
  if (nth >= 3 && nth <= model::kMaxBasisSize) thetas.emplace_back("pspline" + std::to_string(nth), model::Basis::PeriodicSpline(nth));
  if (thetas.empty()) thetas.emplace_back("fourier0", model::Basis::Fourier(0));
  for (const auto& xp : xpows) {
    for (const auto& [tname, tb] : thetas) {
      model::Model m({"z_mm", "x_mm", "theta_deg"});
      model::Block b;
      std::ostringstream name;
      name << "x^{";
      for (std::size_t i = 0; i < xp.size(); ++i) name << (i ? "," : "") << xp[i];
      name << "} z^0.." << (zp.size() - 1) << " " << tname;
      b.name = name.str();
      b.factors.push_back({model::kSlotX, model::Basis::Power(xp, problem.x_max_mm)});
      b.factors.push_back({model::kSlotZ, model::Basis::Power(zp, problem.z_max_mm)});
      b.factors.push_back({model::kSlotTheta, tb});
      m.AddBlock(b);
      out.push_back(std::move(m));
    }
  }
  return out;
}

}  // namespace libfit::fit
