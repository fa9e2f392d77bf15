#include "libfit/fit/ties.hpp"

#include <Eigen/Cholesky>
#include <stdexcept>

namespace libfit::fit {
namespace {

class TiedManifold final : public ceres::Manifold {
 public:
  explicit TiedManifold(CoefficientTies t) : t_(std::move(t)) {}
  int AmbientSize() const override { return t_.ambient_size(); }
  int TangentSize() const override { return t_.tangent_size(); }
  bool Plus(const double* x, const double* delta, double* out) const override {
    const int n = t_.ambient_size(), m = t_.tangent_size();
    Eigen::VectorXd k = t_.Scales(x);
    for (int a = 0; a < n; ++a) out[a] = x[a];
    for (int j = 0; j < m; ++j) {
      const int a = t_.AmbientOf(j);
      if (a >= 0) out[a] += delta[j];
    }
    const int nfree = m - static_cast<int>(k.size());
    for (Eigen::Index s = 0; s < k.size(); ++s) k[s] += delta[nfree + s];
    t_.Apply(k, out);
    return true;
  }
  bool PlusJacobian(const double* x, double* jac) const override {
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(jac, t_.ambient_size(),
                                                                                      t_.tangent_size()) =
        t_.PlusJacobian(x);
    return true;
  }
  bool Minus(const double* y, const double* x, double* out) const override {
    const int m = t_.tangent_size();
    const Eigen::VectorXd ky = t_.Scales(y), kx = t_.Scales(x);
    const int nfree = m - static_cast<int>(kx.size());
    for (int j = 0; j < nfree; ++j) out[j] = y[t_.AmbientOf(j)] - x[t_.AmbientOf(j)];
    for (Eigen::Index s = 0; s < kx.size(); ++s) out[nfree + s] = ky[s] - kx[s];
    return true;
  }
  bool MinusJacobian(const double* x, double* jac) const override {
    // The left inverse of PlusJacobian (least squares): (P^T P)^-1 P^T.
    const Eigen::MatrixXd P = t_.PlusJacobian(x);
    const Eigen::MatrixXd L = (P.transpose() * P).ldlt().solve(P.transpose());
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(jac, t_.tangent_size(),
                                                                                      t_.ambient_size()) = L;
    return true;
  }

 private:
  CoefficientTies t_;
};

}  // namespace

CoefficientTies::CoefficientTies(const model::Model& m) {
  ambient_ = m.num_coefficients();
  tangent_of_.assign(static_cast<std::size_t>(ambient_), -1);
  std::vector<char> tied(static_cast<std::size_t>(ambient_), 0);
  for (const auto& b : m.blocks()) {
    if (b.scales < 0) continue;
    const auto& base = m.blocks()[static_cast<std::size_t>(b.scales)];
    Tie t;
    t.offset = b.offset;
    t.size = b.size;
    t.base_offset = base.offset;
    t.base_size = base.size;
    t.q = base.size > 0 ? b.size / base.size : 0;
    if (t.q * base.size != b.size) throw std::invalid_argument("scaling block '" + b.name + "': size is not a multiple of its base");
    t.scale_offset = num_scales_;
    t.name = b.name;
    num_scales_ += t.q;
    for (int k = 0; k < b.size; ++k) tied[static_cast<std::size_t>(b.offset + k)] = 1;
    tied_.push_back(t);
  }
  for (const auto& b : m.blocks()) {
    for (const auto& l : b.links) {
      const int a = b.offset + l.coefficient;
      const int src = (l.block < 0 ? b.offset : m.blocks()[static_cast<std::size_t>(l.block)].offset) + l.source;
      Linked* e = nullptr;
      for (auto& q : linked_)
        if (q.ambient == a) e = &q;
      if (!e) {
        linked_.push_back({a, {}});
        e = &linked_.back();
      }
      e->terms.emplace_back(src, l.weight);
      tied[static_cast<std::size_t>(a)] = 1;
    }
  }
  for (int a = 0; a < ambient_; ++a)
    if (!tied[static_cast<std::size_t>(a)]) {
      tangent_of_[static_cast<std::size_t>(a)] = static_cast<int>(free_.size());
      free_.push_back(a);
    }
}

int CoefficientTies::AmbientOf(int tangent) const noexcept {
  return tangent >= 0 && tangent < static_cast<int>(free_.size()) ? free_[static_cast<std::size_t>(tangent)] : -1;
}

std::vector<std::string> CoefficientTies::TangentNames(const model::Model&, const std::vector<std::string>& coef_names) const {
  std::vector<std::string> out;
  for (int a : free_) out.push_back(coef_names[static_cast<std::size_t>(a)]);
  for (const auto& t : tied_)
    for (int j = 0; j < t.q; ++j) out.push_back(t.name + ".scale[" + std::to_string(j) + "]");
  return out;
}

Eigen::VectorXd CoefficientTies::Scales(const double* c) const {
  Eigen::VectorXd k = Eigen::VectorXd::Zero(num_scales_);
  for (const auto& t : tied_) {
    const Eigen::Map<const Eigen::VectorXd> base(c + t.base_offset, t.base_size);
    const double bb = base.squaredNorm();
    for (int j = 0; j < t.q; ++j) {
      const Eigen::Map<const Eigen::VectorXd> tj(c + t.offset + j * t.base_size, t.base_size);
      k[t.scale_offset + j] = bb > 0 ? tj.dot(base) / bb : 0.0;
    }
  }
  return k;
}

void CoefficientTies::Apply(const Eigen::VectorXd& k, double* c) const {
  for (const auto& l : linked_) {
    double v = 0.0;
    for (const auto& [b, w] : l.terms) v += w * c[b];
    c[l.ambient] = v;
  }
  for (const auto& t : tied_)
    for (int j = 0; j < t.q; ++j)
      for (int i = 0; i < t.base_size; ++i) c[t.offset + j * t.base_size + i] = k[t.scale_offset + j] * c[t.base_offset + i];
}

Eigen::MatrixXd CoefficientTies::PlusJacobian(const double* c) const {
  const int nfree = static_cast<int>(free_.size());
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(ambient_, tangent_size());
  for (int j = 0; j < nfree; ++j) P(free_[static_cast<std::size_t>(j)], j) = 1.0;
  for (const auto& l : linked_)
    for (const auto& [b, w] : l.terms) P(l.ambient, tangent_of_[static_cast<std::size_t>(b)]) += w;
  const Eigen::VectorXd k = Scales(c);
  for (const auto& t : tied_)
    for (int j = 0; j < t.q; ++j)
      for (int i = 0; i < t.base_size; ++i) {
        const int a = t.offset + j * t.base_size + i;
        P(a, tangent_of_[static_cast<std::size_t>(t.base_offset + i)]) = k[t.scale_offset + j];  // d(k c_i)/d c_i
        P(a, nfree + t.scale_offset + j) = c[t.base_offset + i];                                // d(k c_i)/d k
      }
  return P;
}

void CoefficientTies::FoldTiedRow(const Eigen::VectorXd& k, double* row) const {
  for (const auto& t : tied_)
    for (int j = 0; j < t.q; ++j)
      for (int i = 0; i < t.base_size; ++i) {
        double& r = row[t.offset + j * t.base_size + i];
        row[t.base_offset + i] += k[t.scale_offset + j] * r;
        r = 0.0;
      }
  for (const auto& l : linked_) {
    for (const auto& [b, w] : l.terms) row[b] += w * row[l.ambient];
    row[l.ambient] = 0.0;
  }
}

ceres::Manifold* CoefficientTies::NewManifold() const { return new TiedManifold(*this); }

}  // namespace libfit::fit
